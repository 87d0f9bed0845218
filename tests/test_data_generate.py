"""``planet-nn generate``: bad input, zones, resume after SIGKILL, workers, --shard K/N."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planet_nn.data import shards

REPO = Path(__file__).resolve().parents[1]
TINY = str(REPO / "configs" / "data" / "luna_tiny.yaml")
# A few locations in the two small zones, 2 per shard: seconds, not minutes.
SMALL = ["zones={val: 8, test: 4}", "shard_size=2", "twin_far_margin_m=100.0"]


def generate(out, *extra, timeout=300):
    cmd = [sys.executable, "-m", "planet_nn.cli", "generate", "--config", TINY, "--out", str(out), "--quiet"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run([*cmd, *extra], capture_output=True, text=True, timeout=timeout, env=env, cwd=REPO)


def assert_one_line_error(proc, *words):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    for w in words:
        assert w in lines[0], lines[0]


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("part, word", [("0/0", "at least 1"), ("2/2", "K must be in 0..1"), ("a/b", "K/N")])
def test_bad_shard_spec(tmp_path, part, word):
    assert_one_line_error(generate(tmp_path / "d", "--shard", part), word)
    assert not (tmp_path / "d").exists()


def test_zone_that_does_not_exist(tmp_path):
    assert_one_line_error(generate(tmp_path / "d", "--zone", "moon"), "zone 'moon'")
    assert_one_line_error(generate(tmp_path / "e", "zones={moon: 3}"), "zone 'moon' does not exist")


def test_bad_override_names_the_key(tmp_path):
    assert_one_line_error(generate(tmp_path / "d", "shard_sise=3"), "shard_size")


# ----------------------------------------------------------------------------- datasets


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """One uninterrupted dataset, made as two machines would: --shard 0/2 and --shard 1/2."""
    out = tmp_path_factory.mktemp("clean")
    for part in ("0/2", "1/2"):
        proc = generate(out, "--shard", part, *SMALL)
        assert proc.returncode == 0, proc.stderr
    return out


def test_machines_manifests_merge(clean):
    assert not (clean / "manifest.json").exists()
    assert (clean / "manifest.0-of-2.json").is_file() and (clean / "manifest.1-of-2.json").is_file()
    m0 = json.loads((clean / "manifest.0-of-2.json").read_text())
    assert all(e["number"] % 2 == 0 for e in m0["shards"].values())
    assert shards.verify_dataset(clean) == []
    val = shards.load_zone(clean, "val")
    np.testing.assert_array_equal(val.index, np.arange(0, 8))
    test = shards.load_zone(clean, "test")
    np.testing.assert_array_equal(test.index, np.arange(8, 12))


def test_zone_arrays_are_consistent(clean):
    za = shards.load_zone(clean, "val")
    L = len(za)
    assert za.views.shape[:2] == (L, 4) and za.views.dtype == np.uint8
    assert za.twin_views.shape == za.views.shape
    assert za.topdown.shape == za.orbital.shape == (L, 224, 224)
    # the orbital crop is the zone map around the rover (same 50 m square, 224 px)
    import cv2

    i, j = za.orbital_geo.xy_to_ij(za.xy_m[0, 0], za.xy_m[0, 1])
    expect = cv2.getRectSubPix(za.orbital_map, (224, 224), (float(j), float(i)))
    np.testing.assert_array_equal(za.orbital[0], expect)
    for name in ("views", "twin_views", "topdown", "orbital"):
        arr = getattr(za, name)
        assert arr.reshape(L, -1).std(axis=1).min() > 2, f"{name} has a blank image"
    assert np.isfinite(za.z_m).all() and (za.yaw_rad >= 0).all() and (za.yaw_rad < 2 * np.pi).all()


def test_zones_never_leak(clean):
    import yaml

    from planet_nn.config import load_config
    from planet_nn.world.config import WorldConfig
    from planet_nn.world.terrain import World

    world = World(load_config(WorldConfig, clean / "world.yaml"))
    margin = yaml.safe_load((clean / "config.yaml").read_text())["location_margin_m"]
    names = sorted(world.zones)
    boxes = {}
    for name in names:
        z = world.zones[name]
        x0, y0 = z.x_min_m, z.y_min_m
        boxes[name] = (x0, y0, x0 + z.size_m, y0 + z.size_m)
    for a in names:  # train / val / test are disjoint rectangles
        for b in names:
            if a < b:
                ax0, ay0, ax1, ay1 = boxes[a]
                bx0, by0, bx1, by1 = boxes[b]
                assert ax1 <= bx0 or bx1 <= ax0 or ay1 <= by0 or by1 <= ay0, (a, b)
    for name in ("val", "test"):
        xy = shards.load_zone(clean, name).xy_m
        x0, y0, x1, y1 = boxes[name]
        assert (xy[:, 0] >= x0 + margin).all() and (xy[:, 0] <= x1 - margin).all()
        assert (xy[:, 1] >= y0 + margin).all() and (xy[:, 1] <= y1 - margin).all()


def test_another_config_is_refused(clean):
    assert_one_line_error(generate(clean, *SMALL, "seed=5"), "another configuration")


def test_resume_after_sigkill(clean, tmp_path):
    """Kill a 2-worker run mid-way, rerun: same shards as the clean run, none lost or doubled."""
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "planet_nn.cli", "generate", "--config", TINY, "--out", str(out), "--quiet"]
    # its own process group, so SIGKILL takes the workers too (as a machine crash would)
    proc = subprocess.Popen(
        [*cmd, "--workers", "2", *SMALL], cwd=REPO, stderr=subprocess.PIPE, start_new_session=True
    )
    manifest = out / "manifest.json"
    deadline = time.time() + 240
    listed = 0
    while time.time() < deadline and proc.poll() is None:
        if manifest.is_file():
            try:
                listed = len(json.loads(manifest.read_text())["shards"])
            except (json.JSONDecodeError, KeyError):
                listed = 0
            if listed >= 2:
                break
        time.sleep(0.05)
    assert proc.poll() is None, f"run finished before it could be killed: {proc.stderr.read()}"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    proc.stderr.close()
    before = json.loads(manifest.read_text())["shards"]
    assert 2 <= len(before) < 6  # really stopped mid-run
    assert not list(out.glob("*/shard_*.npz.tmp"))  # no half shard under a real name either way
    rerun = generate(out, "--workers", "2", *SMALL)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{len(before)} already complete" in rerun.stdout
    assert shards.verify_dataset(out) == []
    for zone, ids in (("val", np.arange(0, 8)), ("test", np.arange(8, 12))):
        za = shards.load_zone(out, zone)
        np.testing.assert_array_equal(za.index, ids)  # no duplicate, no lost location
    after = json.loads(manifest.read_text())["shards"]
    merged = shards.read_manifests(clean)["shards"]
    assert {k: e["sha256"] for k, e in after.items()} == {k: e["sha256"] for k, e in merged.items()}
