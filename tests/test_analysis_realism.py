"""The realism report: each statistic on images of known properties, the command end to end."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from planet_nn.analysis.crater_density import cumulative_density, read_boxes
from planet_nn.analysis.image_stats import grey_histogram, local_contrast, power_spectrum
from planet_nn.base.mapgeo import MapGeo
from planet_nn.world.orbital import write_orbital

REPO = Path(__file__).resolve().parents[1]
CROPS = REPO.parent / "shared" / "realdata" / "lroc_nac_crops" / "train"
needs_crops = pytest.mark.skipif(
    not CROPS.is_dir(),
    reason=f"the real NAC crops are not at {CROPS} (../shared/realdata absent in this checkout)",
)


def power_law_image(n: int, beta: float, seed: int = 0) -> np.ndarray:
    """(n, n) float in [0.2, 0.8] whose power spectrum falls as f^beta (random phases)."""
    rng = np.random.default_rng(seed)
    f = np.hypot(*np.meshgrid(np.fft.fftfreq(n), np.fft.fftfreq(n), indexing="ij"))
    f[0, 0] = 1.0
    spectrum = f ** (beta / 2) * np.exp(2j * np.pi * rng.random((n, n)))
    spectrum[0, 0] = 0
    img = np.real(np.fft.ifft2(spectrum))
    return 0.2 + 0.6 * (img - img.min()) / (img.max() - img.min())


@pytest.mark.parametrize("beta", [-1.5, -2.5])
def test_spectrum_slope_of_a_power_law_image(beta):
    slope = power_spectrum(power_law_image(256, beta), res_m=0.5)["slope"]
    assert slope == pytest.approx(beta, abs=0.2)


def test_histogram_and_contrast_ignore_exposure_but_see_contrast():
    img = power_law_image(256, -2.0)
    a, b = grey_histogram(img), grey_histogram(0.5 * img)
    assert a["cv"] == pytest.approx(b["cv"], rel=1e-6) and a["density"] == pytest.approx(b["density"])
    flat = grey_histogram(np.full((64, 64), 0.4))
    assert flat["cv"] == 0.0 and flat["dark_fraction"] == 0.0
    stretched = 0.5 + 1.5 * (img - 0.5)  # more contrast about the same mean
    assert grey_histogram(stretched)["cv"] > a["cv"]
    small, wide = local_contrast(img, 0.5), local_contrast(stretched, 0.5)
    assert all(wide[k] > small[k] > 0 for k in small)
    assert small["4"] < small["16"] < small["64"], "a red spectrum varies more over wider windows"


def test_crater_density_of_a_power_law_catalogue(tmp_path):
    u = (np.arange(2000) + 0.5) / 2000
    d = 4.0 * u ** (-1 / 2.0)  # N(>= D) ~ D^-2 from 4 m
    res = cumulative_density(d, area_km2=0.5)
    assert res["count"][0] == 2000 and res["per_km2"][0] == 4000
    assert res["slope_b"] == pytest.approx(2.0, abs=0.1)
    boxes = tmp_path / "c.txt"
    boxes.write_text("ID,X,Y,W,H,C_X,CY\n0,1,1,8,10,5,6\n1,5,5,20,20,15,15\n")
    np.testing.assert_allclose(read_boxes(boxes, 0.5), [4.5, 10.0])


def _fake_inputs(tmp: Path) -> tuple[Path, Path]:
    """A dataset-like folder (world.yaml + one zone map inside the tiny world) and a real folder."""
    data = tmp / "data"
    (data / "zones").mkdir(parents=True)
    shutil.copy(REPO / "configs" / "world" / "tiny.yaml", data / "world.yaml")
    img = (power_law_image(400, -2.0, seed=1) * 255).astype(np.uint8)
    geo = MapGeo(x_min_m=100.0, y_max_m=300.0, res_m=0.25, width_px=400, height_px=400)
    write_orbital(data / "zones" / "test_orbital.png", img, geo, {"zone": "test"})
    real = tmp / "train"
    real.mkdir()
    for k in range(2):
        cv2.imwrite(
            str(real / f"crop{k}.png"), (power_law_image(200, -2.2, seed=5 + k) * 255).astype(np.uint8)
        )
        (real / f"crop{k}.txt").write_text("ID,X,Y,W,H,C_X,CY\n0,1,1,8,8,5,5\n1,5,5,40,40,25,25\n")
    return data, real


def test_command_compares_both_sets(tmp_path):
    data, real = _fake_inputs(tmp_path)
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "planet_nn.cli",
        "realism",
        "--world",
        f"synthetic={data}",
        "--real",
        str(real),
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([*cmd, "--out", str(out)], capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    report = json.loads((out / "realism.json").read_text())
    real_set, synth = report["sets"]["real"], report["sets"]["synthetic"]
    assert real_set["maps"] == 2 and synth["maps"] == 1
    # two craters (D = 4 m and 20 m) on each 100 m x 100 m crop: 200 and 200 per km^2 from 4 m
    assert real_set["craters"]["per_km2"][:3] == pytest.approx([200.0, 100.0, 100.0])
    # the synthetic map (0.25 m/px) was resampled to 0.5 m/px before any statistic
    assert report["per_map"]["synthetic"][0]["shape_px"] == [200, 200]
    assert synth["craters"]["per_km2"][0] > 0, "the world's own crater list is counted"
    assert real_set["mean"]["spectrum_slope"] < synth["mean"]["spectrum_slope"] < -1.5
    assert cv2.imread(str(out / "realism.png")) is not None


@needs_crops
def test_real_crops_have_lunar_statistics(tmp_path):
    from planet_nn.analysis.realism import real_stats, summarise

    s = summarise(real_stats(CROPS, 0.5, 0.5), 0.5)
    assert s["maps"] == len(list(CROPS.glob("*.png")))
    assert -3.0 < s["mean"]["spectrum_slope"] < -1.0  # red, as any cratered surface
    dens = s["craters"]["per_km2"]
    assert all(a >= b for a, b in zip(dens, dens[1:], strict=False)), "a cumulative count never rises"
    assert 1.0 < s["craters"]["slope_b_mean"] < 4.0
