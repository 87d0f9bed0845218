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
# A few locations in the two small zones, 2 per shard, on a sparse world with small rover
# layers and 64 px squares: the machinery under test is the same, the rendering much cheaper.
FAST_WORLD = (
    "world_overrides=[craters.K=0.005, rocks.k=0.002, zones.val_m=80.0, zones.test_m=80.0, "
    "rover.near_half_m=8.0, rover.near_res_m=0.1, rover.far_half_m=120.0, rover.far_res_m=1.0]"
)
SMALL = [
    "zones={val: 6, test: 2}",
    "shard_size=2",
    FAST_WORLD,
    "render={samples: 96, far_m: 200.0}",
    "reproject={work_res_m: 0.2}",
    "image_px=64",
    "twin_supersample=1",
    "twin_far_margin_m=60.0",
]


def generate(out, *extra, timeout=300):
    cmd = [sys.executable, "-m", "planet_nn.cli", "generate", "--config", TINY, "--out", str(out), "--quiet"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run([*cmd, *extra], capture_output=True, text=True, timeout=timeout, env=env, cwd=REPO)


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("part, word", [("0/0", "at least 1"), ("2/2", "K must be in 0..1"), ("a/b", "K/N")])
def test_bad_shard_spec(tmp_path, part, word, one_line_error):
    one_line_error(generate(tmp_path / "d", "--shard", part), word)
    assert not (tmp_path / "d").exists()


def test_zone_that_does_not_exist(tmp_path, one_line_error):
    one_line_error(generate(tmp_path / "d", "--zone", "moon"), "zone 'moon'")
    one_line_error(generate(tmp_path / "e", "zones={moon: 3}"), "zone 'moon' does not exist")


def test_bad_override_names_the_key(tmp_path, one_line_error):
    one_line_error(generate(tmp_path / "d", "shard_sise=3"), "shard_size")


# ----------------------------------------------------------------------------- datasets

VAL_IDS, TEST_IDS = np.arange(0, 6), np.arange(6, 8)


def _cfg(*extra):
    from planet_nn.config import load_config
    from planet_nn.data.config import DataConfig

    return load_config(DataConfig, TINY, [*SMALL, *extra])


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """One uninterrupted dataset, made as two machines would: --shard 0/2 and --shard 1/2."""
    from planet_nn.data.generate import generate as gen

    out = tmp_path_factory.mktemp("clean")
    for part in ((0, 2), (1, 2)):
        gen(_cfg(), out, part=part, progress=False)
    return out


def test_machines_manifests_merge(clean):
    assert not (clean / "manifest.json").exists()
    m0 = json.loads((clean / "manifest.0-of-2.json").read_text())
    m1 = json.loads((clean / "manifest.1-of-2.json").read_text())
    assert {e["number"] for e in m0["shards"].values()} == {0, 2}
    assert {e["number"] for e in m1["shards"].values()} == {1, 3}
    assert shards.verify_dataset(clean) == []
    np.testing.assert_array_equal(shards.load_zone(clean, "val").index, VAL_IDS)
    np.testing.assert_array_equal(shards.load_zone(clean, "test").index, TEST_IDS)


def test_zone_files_are_in_the_manifest_and_verified(clean, tmp_path):
    """Every zone file is listed with its sha256; a changed one is refused where it is read,
    and a rerun of generate rewrites it (and only it) with the same bytes."""
    import shutil

    from planet_nn.data.generate import generate as gen
    from planet_nn.data.twin_files import load_twin_products
    from planet_nn.errors import DataError
    from planet_nn.fileio import sha256_file

    files = shards.read_manifests(clean)["files"]
    on_disk = sorted(f"zones/{p.name}" for p in (clean / "zones").iterdir())
    assert sorted(files) == on_disk and len(on_disk) == 12  # 6 files of each of the 2 zones
    assert all(sha256_file(clean / rel) == sha for rel, sha in files.items())
    copy = tmp_path / "copy"
    shutil.copytree(clean, copy)
    dem = copy / "zones" / "test_twin_dem.npy"
    dem.write_bytes(dem.read_bytes()[:-8] + bytes(8))  # same size, other heights
    with pytest.raises(DataError, match="zones/test_twin_dem.npy does not match"):
        load_twin_products(copy, "test")
    with pytest.raises(DataError, match="zones/test_twin_dem.npy"):
        shards.load_zone(copy, "test")
    assert any("test_twin_dem.npy" in p for p in shards.verify_dataset(copy))
    summary = gen(_cfg(), copy, part=(0, 2), zones=["test"], progress=False)
    assert summary["rendered_shards"] == 0 and shards.verify_dataset(copy) == []
    assert sha256_file(dem) == files["zones/test_twin_dem.npy"]


def test_zone_arrays_are_consistent(clean):
    import cv2
    import yaml

    za = shards.load_zone(clean, "val")
    L = len(za)
    assert za.views.shape[:2] == (L, 4) and za.views.dtype == np.uint8
    assert za.twin_views.shape == za.views.shape
    assert za.topdown.shape == za.orbital.shape == (L, 64, 64)
    assert za.orbital_geo.res_m == pytest.approx(50.0 / 64)
    # the orbital crop is the zone map around the rover (same 50 m square, same pixel count)
    i, j = za.orbital_geo.xy_to_ij(za.xy_m[0, 0], za.xy_m[0, 1])
    expect = cv2.getRectSubPix(za.orbital_map, (64, 64), (float(j), float(i)))
    np.testing.assert_array_equal(za.orbital[0], expect)
    for name in ("views", "twin_views", "topdown", "orbital"):
        arr = getattr(za, name).reshape(L, -1).astype(np.float32)
        assert arr.std(axis=1).min() > 2, f"{name} holds a blank image"
    assert np.isfinite(za.z_m).all() and (za.yaw_rad >= 0).all() and (za.yaw_rad < 2 * np.pi).all()
    # the twin views are the twin world's renders at the rover's pose: load_twin reproduces them
    import torch

    from planet_nn.base.camera import Rig
    from planet_nn.base.rig_config import RigConfig
    from planet_nn.base.sun import SunConfig
    from planet_nn.config import from_dict
    from planet_nn.data.twin_files import load_twin
    from planet_nn.render.config import SurfaceRenderConfig
    from planet_nn.render.surface import render_views

    cfg = _cfg()
    rig = Rig(from_dict(RigConfig, yaml.safe_load((clean / "rig.yaml").read_text())))
    sun = from_dict(SunConfig, yaml.safe_load((clean / "world.yaml").read_text())["sun"])
    out = render_views(
        load_twin(clean, "val"),
        torch.as_tensor(za.xy_m[:2]),
        rig,
        sun,
        from_dict(SurfaceRenderConfig, cfg.render),
        heading_rad=torch.as_tensor(za.yaw_rad[:2]),
    )
    again = (out["image"].clamp(0, 1) * 255).round().to(torch.uint8).numpy()
    assert np.abs(again.astype(int) - za.twin_views[:2]).max() <= 1


def test_zones_never_leak(clean):
    import yaml

    from planet_nn.config import from_dict
    from planet_nn.world.config import WorldConfig
    from planet_nn.world.terrain import World

    world = World(from_dict(WorldConfig, yaml.safe_load((clean / "world.yaml").read_text())))
    margin = yaml.safe_load((clean / "config.yaml").read_text())["location_margin_m"]
    zones = world.zones
    for a in zones:  # train / val / test never overlap
        for b in zones:
            assert a == b or not zones[a].overlaps(zones[b]), (a, b)
    for name in ("val", "test"):
        xy = shards.load_zone(clean, name).xy_m
        x0, y0, x1, y1 = zones[name].bounds
        assert (xy[:, 0] >= x0 + margin).all() and (xy[:, 0] <= x1 - margin).all()
        assert (xy[:, 1] >= y0 + margin).all() and (xy[:, 1] <= y1 - margin).all()


def test_another_config_is_refused(clean, one_line_error):
    one_line_error(generate(clean, *SMALL, "seed=5"), "another configuration")


def test_resume_after_sigkill(clean, tmp_path):
    """Kill a 2-worker run mid-way with SIGKILL, rerun: the clean run's shards, none lost or doubled."""
    from planet_nn.data.generate import generate as gen

    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "planet_nn.cli", "generate", "--config", TINY, "--out", str(out), "--quiet"]
    # its own process group, so SIGKILL takes the workers too (as a machine crash would)
    proc = subprocess.Popen(
        [*cmd, "--workers", "2", *SMALL], cwd=REPO, stderr=subprocess.PIPE, start_new_session=True
    )
    manifest = out / "manifest.json"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if manifest.is_file() and len(json.loads(manifest.read_text())["shards"]) >= 1:
            break
        time.sleep(0.02)
    assert proc.poll() is None, f"the run ended before it could be killed: {proc.stderr.read()}"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.stderr.read() == b"", "--quiet prints nothing, the workers' terrain-tile bars included"
    proc.stderr.close()
    before = json.loads(manifest.read_text())["shards"]
    assert 1 <= len(before) < 4  # really stopped mid-run
    summary = gen(_cfg(), out, workers=1, progress=False)
    assert summary["skipped_shards"] == len(before)
    assert summary["rendered_shards"] == 4 - len(before)
    assert shards.verify_dataset(out) == []
    np.testing.assert_array_equal(shards.load_zone(out, "val").index, VAL_IDS)  # none lost or doubled
    np.testing.assert_array_equal(shards.load_zone(out, "test").index, TEST_IDS)
    after = json.loads(manifest.read_text())["shards"]
    merged = shards.read_manifests(clean)["shards"]
    # same bytes as the clean run, whatever the workers, machines and interruptions
    assert {k: e["sha256"] for k, e in after.items()} == {k: e["sha256"] for k, e in merged.items()}
