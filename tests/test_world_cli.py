"""`planet-nn world`: outputs, rerun, determinism and one-line errors (real subprocesses)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

SMALL = [
    "size_m=280",
    "zones.train_m=60",
    "zones.val_m=40",
    "zones.test_m=40",
    "craters.d_max_m=30",
    "orbital.res_m=0.5",
    "preview_res_m=2.0",
    "dem_res_m=2.0",
]


def world(out: Path, *extra: str, config: str = "configs/world/tiny.yaml"):
    cmd = [sys.executable, "-m", "planet_nn.cli", "world", "--config", config, "--out", str(out), "--quiet"]
    return subprocess.run(cmd + SMALL + list(extra), capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    out = tmp_path_factory.mktemp("w") / "world"
    r = world(out)
    assert r.returncode == 0, r.stderr
    return out


def test_outputs(made):
    for name in ["config.yaml", "dem.npy", "dem.json", "preview.png", "world.json"]:
        assert (made / name).is_file(), name
    for zone in ["train", "val", "test"]:
        img = cv2.imread(str(made / f"orbital_{zone}.png"), cv2.IMREAD_UNCHANGED)
        side = json.loads((made / f"orbital_{zone}.json").read_text())
        assert img.shape == (side["height_px"], side["width_px"]) and side["res_m"] == 0.5
        assert side["sun"]["elevation_deg"] == 30.0 and "config" in side and "seed" in side
        # the map holds the zone plus a margin of at least 50 m
        assert side["width_px"] * side["res_m"] >= side["config"]["zones"][f"{zone}_m"] + 100
    dem = np.load(made / "dem.npy")
    assert dem.dtype == np.float32 and dem.shape == (140, 140) and np.isfinite(dem).all()
    assert not (made / "tiles").exists()


def test_rerun_skips_and_same_seed_same_bytes(made, tmp_path):
    before = json.loads((made / "world.json").read_text())["files"]
    r = world(made)
    assert r.returncode == 0, r.stderr
    assert json.loads((made / "world.json").read_text())["files"] == before
    other = tmp_path / "again"
    assert world(other).returncode == 0
    assert json.loads((other / "world.json").read_text())["files"] == before
    seed1 = tmp_path / "seed1"
    assert world(seed1, "seed=1").returncode == 0
    files1 = json.loads((seed1 / "world.json").read_text())["files"]
    assert files1["dem.npy"] != before["dem.npy"] and files1["orbital_val.png"] != before["orbital_val.png"]


def test_refuses_another_config(made):
    r = world(made, "seed=7")
    assert r.returncode == 2
    assert r.stderr.strip().startswith("error:") and "another config" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "args, needle",
    [
        (["size_m=-5"], "size_m"),
        (["sun.elevation_deg=-10"], "elevation_deg"),
        (["orbital.res_m=0"], "res_m"),
        (["dem_res_m=0"], "dem_res_m"),
        (["craters.bee=2"], "craters.b"),
    ],
)
def test_bad_input_one_line_exit_2(tmp_path, args, needle):
    out = tmp_path / "o"
    r = world(out, *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0]
    assert not out.exists()  # nothing half-written


def test_malformed_and_unknown_key_yaml(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("seed: [1, 2\nsize_m: 640\n")
    r = world(tmp_path / "o1", config=str(bad))
    assert r.returncode == 2 and "malformed YAML" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("seed: 1\nsize_mm: 640\n")
    r = world(tmp_path / "o2", config=str(unknown))
    assert r.returncode == 2 and "size_mm" in r.stderr and "size_m" in r.stderr
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o2").exists()
