"""Co-registration: masked NCC by FFT and directly, a known sub-pixel shift, the real pair."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from planet_nn.analysis.coreg import register
from planet_nn.search.masked_ncc import masked_ncc_at, masked_ncc_surface

REPO = Path(__file__).resolve().parents[1]
PAIR = REPO.parent / "shared" / "realdata" / "kaguya_vs_lola_hillshade"
needs_pair = pytest.mark.skipif(
    not (PAIR / "kaguya_intensity.pgm").is_file(),
    reason=f"the real Kaguya / LOLA pair is not at {PAIR} (../shared/realdata absent in this checkout)",
)
TRUE_DX, TRUE_DY = 13.37, -6.62  # moving -> fixed, pixels (right, down)


def _smooth(n: int, seed: int, sigma: float = 2.5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.random((n, n)).astype(np.float32), (0, 0), sigma)
    return (img - img.min()) / (img.max() - img.min())


def synthetic_pair(n: int = 256):
    """moving, and fixed = moving moved (TRUE_DX, TRUE_DY) by bicubic warp; masks with holes."""
    moving = _smooth(n, 1)
    warp = np.float32([[1, 0, TRUE_DX], [0, 1, TRUE_DY]])
    fixed = cv2.warpAffine(moving, warp, (n, n), flags=cv2.INTER_CUBIC)
    fixed_ok = np.ones((n, n), bool)
    fixed_ok[-10:], fixed_ok[:, :16] = False, False  # where the warp brought nothing in
    moving_ok = np.ones((n, n), bool)
    moving_ok[60:100, 120:200] = False
    moving = np.where(moving_ok, moving, 1.0)  # no-data pixels hold a value that would bias NCC
    return fixed, fixed_ok, moving, moving_ok


def _pearson(a, b):
    a, b = a - a.mean(), b - b.mean()
    return float(a @ b / np.sqrt((a @ a) * (b @ b)))


def test_fft_surface_equals_direct_and_plain_pearson():
    rng = np.random.default_rng(0)
    fixed, moving = rng.random((40, 50)), rng.random((40, 50))
    fixed_ok, moving_ok = rng.random((40, 50)) > 0.3, rng.random((40, 50)) > 0.3
    surface = masked_ncc_surface(fixed, fixed_ok, moving, moving_ok, 6)
    shifts = np.array([[dy, dx] for dy in range(-6, 7) for dx in range(-6, 7)])
    direct = masked_ncc_at(fixed, fixed_ok, moving, moving_ok, shifts).reshape(13, 13)
    np.testing.assert_allclose(surface, direct, atol=1e-9)
    dy, dx = 3, -2  # fixed[i, j] against moving[i - 3, j + 2]
    f, fo = fixed[3:, :48], fixed_ok[3:, :48]
    m, mo = moving[:37, 2:], moving_ok[:37, 2:]
    both = fo & mo
    assert surface[dy + 6, dx + 6] == pytest.approx(_pearson(f[both], m[both]), abs=1e-9)


def test_known_subpixel_shift_is_recovered():
    result = register(*synthetic_pair(), max_shift_px=40)
    ncc = result["offset"]
    assert abs(ncc.dx - TRUE_DX) < 0.1 and abs(ncc.dy - TRUE_DY) < 0.1, ncc
    for name, o in result["methods"].items():
        assert abs(o.dx - TRUE_DX) < 0.25 and abs(o.dy - TRUE_DY) < 0.25, (name, o)
    assert result["pyramid"][0]["level"] >= 1, "coarse to fine: the first search is on a smaller level"
    assert result["confidence"]["peak_ratio"] > 2


def test_command_writes_the_aligned_raster_json_and_figure(tmp_path):
    fixed, fixed_ok, moving, moving_ok = synthetic_pair()
    paths = {}
    for name, img in [
        ("fixed", fixed),
        ("moving", moving),
        ("fixed_mask", ~fixed_ok),
        ("moving_mask", ~moving_ok),
    ]:
        paths[name] = tmp_path / f"{name}.png"
        cv2.imwrite(str(paths[name]), np.round(img.astype(np.float32) * 255).astype(np.uint8))
    out = tmp_path / "out"
    argv = ["coregister", "--moving", paths["moving"], "--fixed", paths["fixed"]]
    argv += ["--moving-mask", paths["moving_mask"], "--fixed-mask", paths["fixed_mask"], "--out", out]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "planet_nn.cli", *map(str, argv)], capture_output=True, text=True, env=env
    )
    assert proc.returncode == 0, proc.stderr
    assert "dx = +13.3" in proc.stdout or "dx = +13.4" in proc.stdout, proc.stdout
    report = json.loads((out / "coregister.json").read_text())
    assert abs(report["offset"]["dx_px"] - TRUE_DX) < 0.1 and abs(report["offset"]["dy_px"] - TRUE_DY) < 0.1
    assert "moves the moving raster" in report["convention"]
    aligned = cv2.imread(str(out / "aligned.png"), cv2.IMREAD_UNCHANGED)
    aligned_ok = cv2.imread(str(out / "aligned_mask.png"), cv2.IMREAD_UNCHANGED) == 0
    assert aligned.dtype == np.uint8 and aligned.shape == fixed.shape
    both = aligned_ok & fixed_ok
    err = np.abs(aligned[both] / 255.0 - fixed[both])
    assert err.mean() < 0.01, err.mean()  # the aligned raster lies on the fixed one
    assert cv2.imread(str(out / "coregister.png")) is not None


@needs_pair
def test_real_pair_methods_agree():
    read = lambda name: cv2.imread(str(PAIR / name), cv2.IMREAD_UNCHANGED)  # noqa: E731
    moving, fixed = read("kaguya_intensity.pgm") / 255.0, read("hillshade_intensity.pgm") / 255.0
    moving_ok, fixed_ok = read("kaguya_mask.pgm") == 0, read("hillshade_mask.pgm") == 0
    result = register(fixed, fixed_ok, moving, moving_ok, max_shift_px=250)
    conf = result["confidence"]
    assert conf["methods_max_disagreement_px"] < 1.0, result["methods"]
    assert set(result["methods"]) == {"ncc", "phase_correlation", "ecc"}
    assert conf["peak_ncc"] > 0.5 and conf["peak_ratio"] > 1.1
    assert conf["tiles_used"] >= 4 and max(conf["tile_bootstrap_std_px"].values()) < 1.0
    o = result["offset"]
    before = masked_ncc_at(fixed, fixed_ok, moving, moving_ok, np.array([[0, 0]]))[0]
    after = masked_ncc_at(fixed, fixed_ok, moving, moving_ok, np.array([[round(o.dy), round(o.dx)]]))[0]
    assert after > before + 0.2, (before, after)
