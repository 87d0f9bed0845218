"""`planet-nn demo`: a tiny Moon, a rover in its test zone, localised by the shipped model."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
# the demo's default first
SHIPPED_NAMES = (
    "v0_tiny_finetune_anyheading16",
    "v0_tiny_finetune_anyheading",
    "v0_tiny_distil48_mirror",
    "v0_tiny",
    "v0_tiny_worlds",
    "v0_tiny_worlds24",
    "v0_tiny_distil24",
    "v0_tiny_finetune48_rot12_s1",
    "v0_cpu",
)
SHIPPED = [REPO / "models" / name for name in SHIPPED_NAMES]


def run_cli(*args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "planet_nn.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
    )


@pytest.mark.parametrize("shipped", SHIPPED, ids=lambda p: p.name)
def test_shipped_model_is_small_and_documented(shipped):
    from planet_nn.demo import DEFAULT_MODEL

    assert DEFAULT_MODEL == SHIPPED[0]
    for name in ("query_tower.onnx", "map_tower.onnx", "head.onnx", "model_card.md", "model_card.json"):
        assert (shipped / name).is_file(), name
    total = sum(p.stat().st_size for p in shipped.iterdir())
    assert total < 16 * 2**20, f"shipped model is {total / 2**20:.1f} MiB; keep models/ to a few MB"
    card = (shipped / "model_card.md").read_text()
    assert "luna_tiny" in card and "lroc_nac_crops" in card  # what it was (and was not) trained on
    # sun alignment and the test-time mirror read it: within 15 deg of the mirror line at 90 deg
    sun = json.loads((shipped / "model_card.json").read_text())["training_sun"]
    assert abs(sun["azimuth_deg"] - 90.0) <= 15


@pytest.fixture(scope="module")
def default_demo(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    """One run of the demo on its own world and sun (rover seed 2), and its output folder."""
    out = tmp_path_factory.mktemp("demo_default")
    return run_cli("demo", "--out", str(out), "--top", "3", "--seed", "2"), out


def test_demo_localises_a_rover_with_the_shipped_model(default_demo):
    proc, tmp_path = default_demo
    assert proc.returncode == 0, proc.stderr
    assert "closest of the top 3" in proc.stdout
    result = json.loads((tmp_path / "localise.json").read_text())
    assert [r["rank"] for r in result["top"]] == [1, 2, 3]
    # the default model is searched as its card's held-out results were measured: mirrored, refined
    assert result["mirror"]["chosen_by"] == "the model card"
    refine = {"chosen_by": "the model card", "top_k": 5, "divisions": 3, "fine_step_m": 5 / 3}
    assert result["refine"] == refine
    assert "sub-cell refinement: the top 5 cells" in proc.stdout
    # and with the turned looks its card was measured with
    looks = result["rotation_looks"]
    assert looks["chosen_by"] == "the model card" and looks["angles_deg"] == [12.0] and looks["looks"] == 3
    assert "rotation looks: each pair also turned +12, -12 deg, chosen by the model card" in proc.stdout
    assert all(max(abs(r["refined_x_m"] - r["x_m"]), abs(r["refined_y_m"] - r["y_m"])) <= 5 / 3 + 1e-6
               for r in result["top"])  # fmt: skip
    xy = np.array([[r["x_m"], r["y_m"]] for r in result["top"]])
    gaps = [np.hypot(*(xy[i] - xy[j])) for i in range(3) for j in range(i + 1, 3)]
    assert min(gaps) >= 10.0  # --nms-m 10 by default: three distinct places
    geo = json.loads((tmp_path / "orbital_test.json").read_text())
    x0, y1 = geo["x_min_m"], geo["y_max_m"]
    x1, y0 = x0 + geo["width_px"] * geo["res_m"], y1 - geo["height_px"] * geo["res_m"]
    assert ((xy[:, 0] > x0) & (xy[:, 0] < x1) & (xy[:, 1] > y0) & (xy[:, 1] < y1)).all()
    for name in ("front", "right", "rear", "left"):
        view = cv2.imread(str(tmp_path / f"view_{name}.png"), cv2.IMREAD_UNCHANGED)
        assert view.shape == (144, 256) and view.std() > 5  # the tiny rig, and not blank
    assert cv2.imread(str(tmp_path / "localised.png")) is not None


def test_demo_without_a_model_is_one_line_exit_2(tmp_path):
    proc = run_cli("demo", "--out", str(tmp_path), "--model", str(tmp_path / "nothing"))
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "planet-nn export" in lines[0]


def test_demo_world_and_sun_options_are_checked_before_any_work(tmp_path):
    for bad, words in (
        (["--sun-elevation", "0"], "--sun-elevation"),
        (["--orbital-sun-elevation", "95"], "--orbital-sun-elevation"),
        (["--crater-density", "-1"], "--crater-density"),
        (["--world-seed", "-3"], "--world-seed"),
        (["--sun-azimuth", "nan"], "--sun-azimuth"),
        (["--refine-top", "-1"], "--refine-top must be >= 0"),
        (["--yaw-deg", "nan"], "--yaw-deg"),
    ):
        out = tmp_path / "out"
        proc = run_cli("demo", "--out", str(out), *bad)
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert proc.returncode == 2 and len(lines) == 1 and words in lines[0], proc.stderr
        assert not out.exists()  # nothing rendered, nothing written


def test_demo_on_a_world_and_sun_of_the_users_choosing_with_its_search_flags(tmp_path, default_demo):
    args = ["--world-seed", "7", "--crater-density", "2", "--sun-elevation", "20", "--sun-azimuth", "200"]
    flags = ("--mirror", "--refine-top", "0")  # the card's search options set by hand instead
    proc = run_cli(
        "demo", "--out", str(tmp_path), "--top", "3", "--seed", "2", "--yaw-deg", "37", *args, *flags
    )
    assert proc.returncode == 0, proc.stderr
    assert "seed 7" in proc.stdout and "rover sun 20/200 deg" in proc.stdout
    # a rover facing 37 deg: localised from its views, turned so its cameras lie on the image axes
    assert "heading 37 deg" in proc.stdout and "heading alignment: query and windows turned" in proc.stdout
    heading = json.loads((tmp_path / "localise.json").read_text())["heading_align"]
    assert heading["applied"] and heading["yaw_deg"] == 37.0 and heading["axis_turn_deg"] == 37.0
    assert (heading["turn_deg"] - 37.0) % 90.0 == 0.0
    assert "test-time mirror across the line to 90 deg" in proc.stdout
    result = json.loads((tmp_path / "localise.json").read_text())
    from planet_nn.demo import DEFAULT_MODEL

    sun = json.loads((DEFAULT_MODEL / "model_card.json").read_text())["training_sun"]["azimuth_deg"]
    assert result["mirror"] == {"across_deg": 90.0, "model_sun_azimuth_deg": sun, "chosen_by": "--mirror"}
    assert result["refine"] is None and "refined_x_m" not in result["top"][0]
    assert len(result["top"]) == 3
    default, default_out = default_demo
    assert default.returncode == 0, default.stderr
    assert "seed 7" not in default.stdout
    # the same rover seed on another world under another light: other pixels in its views and on the map
    for name in ("view_front.png", "orbital_test.png"):
        a = cv2.imread(str(tmp_path / name), cv2.IMREAD_UNCHANGED)
        b = cv2.imread(str(default_out / name), cv2.IMREAD_UNCHANGED)
        assert a.shape == b.shape and np.abs(a.astype(int) - b.astype(int)).mean() > 5, name


SHIPPED_V1 = REPO / "models" / "v1_tiny"


@pytest.fixture(scope="module")
def v1_model(tmp_path_factory):
    """The shipped v1 export, or until one is shipped a v1_tiny export with random weights."""
    if (SHIPPED_V1 / "model_card.json").is_file():
        return SHIPPED_V1
    import torch

    from planet_nn.export.onnx import export_onnx
    from planet_nn.models.config import preset
    from planet_nn.models.registry import build_model

    torch.manual_seed(0)
    out = tmp_path_factory.mktemp("v1") / "model"
    export_onnx(build_model(preset("v1_tiny")), out)
    return out


def test_shipped_v1_model_card_says_what_runs_on_the_rover():
    if not (SHIPPED_V1 / "model_card.json").is_file():
        pytest.skip("models/v1_tiny is not exported yet")
    card = json.loads((SHIPPED_V1 / "model_card.json").read_text())
    assert card["has_offset"] and card["views"]["order"] == ["front", "right", "rear", "left"]
    md = (SHIPPED_V1 / "model_card.md").read_text()
    assert "luna_tiny" in md and "match ROC AUC" in md and "stays on the ground side" in md
    assert sum(p.stat().st_size for p in SHIPPED_V1.iterdir()) < 16 * 2**20


@pytest.mark.slow
def test_demo_runs_v1_end_to_end_and_caches_its_candidates(tmp_path, v1_model):
    args = ["demo", "--model", str(v1_model), "--out", str(tmp_path), "--top", "3", "--step-m", "20"]
    first = run_cli(*args)
    assert first.returncode == 0, first.stderr
    assert "rendered in" in first.stdout and "built in" in first.stdout
    assert "before the offset correction" in first.stdout and "twin-world candidates" in first.stderr  # a bar
    result = json.loads((tmp_path / "localise.json").read_text())
    cand = next(tmp_path.glob("candidates_*.npz"))
    with np.load(cand) as z:
        xy, views, meta = z["xy_m"], z["views"], json.loads(str(z["meta"]))
    assert result["candidates"] == len(xy) == 9  # 70 m at 20 m: 3 x 3
    assert meta["grid"] == {"rows": 3, "cols": 3} and meta["yaw_deg"] == 0.0 and meta["zone"] == "test"
    assert meta["format"] == "planet_nn.candidates/1" and meta["input_hw"] == list(views.shape[2:])
    inp = json.loads((v1_model / "model_card.json").read_text())["input"]
    assert views.shape[1:] == (4, inp["height"], inp["width"])
    for row in result["top"]:
        assert row["est_x_m"] == pytest.approx(row["x_m"] + row["dx_m"])
    demo = json.loads((tmp_path / "demo.json").read_text())
    tx, ty = demo["truth_xy_m"]
    best = result["top"][0]
    before = float(np.hypot(best["x_m"] - tx, best["y_m"] - ty))
    after = float(np.hypot(best["est_x_m"] - tx, best["est_y_m"] - ty))
    said = f"best candidate: {before:.1f} m from the truth before the offset correction, {after:.1f} m after"
    assert said in first.stdout
    assert cv2.imread(str(tmp_path / "localised.png")) is not None
    for name in ("front", "right", "rear", "left"):
        view = cv2.imread(str(tmp_path / f"view_{name}.png"), cv2.IMREAD_UNCHANGED)
        assert view.shape == (144, 256) and view.std() > 5  # the camera's size: the runtime shrinks it
    second = run_cli(*args)
    assert second.returncode == 0, second.stderr
    assert "cached ->" in second.stdout and "found in" in second.stdout and "index cached" in second.stdout
    assert json.loads((tmp_path / "localise.json").read_text())["top"] == result["top"]
    assert said in second.stdout
    # an interrupted pre-render resumes from its parts: a kept part is used, not rendered again
    cand.unlink()
    parts = cand.with_suffix(".parts")
    parts.mkdir()
    np.save(parts / "part_00000.npy", np.zeros_like(views))
    third = run_cli(*args)
    assert third.returncode == 0, third.stderr
    with np.load(cand) as z:
        assert not z["views"].any()  # the part's (zero) views, so nothing was rendered
    assert not parts.exists()
