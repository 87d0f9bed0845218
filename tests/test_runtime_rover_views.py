"""The rover's own reprojection (numpy + cv2) against the training side's (torch), and the
``localise --rig --views`` command end to end.

Parity, grey levels of 255 on the 224 px top-down image (``reproject_to_ground`` on CPU vs
``runtime.rover_views.reproject_rover_views``, both rounded to uint8 as the dataset stores it):

- pinhole rig, rendered views (3 headings) and ``data/luna_tiny`` views: bound max 0.5, i.e.
  every pixel the same; measured max 0, mean 0 (the same numpy maths and OpenCV sampler;
  the float images before rounding are bit for bit the same, asserted too);
- lens distortion (k1 = -0.15, k2 = 0.02): kornia's ``grid_sample`` undistorts on the
  training side, ``cv2.remap`` here; bound max 1, mean 0.05; measured max 0, mean 0 (before
  rounding: 0.0007 grey levels max, 0.0016 on the undistorted view itself);
- the kornia sampler (the training side off CPU) against the runtime, pinhole rig, where both
  cover the pixel: bound max 0.02 x 255 = 5.1 (as between the two training samplers), mean
  0.5; measured max 2, mean 0.22;
- the rover's uint8 image files against the dataset's stored ``topdown`` (made from the float
  render): bound max 3, mean 0.3; measured max 1, mean 0.10-0.11 (10 test locations).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml

from planet_nn.base.camera import Rig, load_rig
from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.photometry import PhotometryConfig
from planet_nn.base.raster import Raster
from planet_nn.base.rig_config import load_rig_config
from planet_nn.base.sun import SunConfig
from planet_nn.errors import InputError
from planet_nn.geometry.config import ReprojectConfig
from planet_nn.geometry.ground import cached_projector
from planet_nn.geometry.reproject import (
    _blend_torch,
    _cached_view_weights,
    ground_homographies,
    reproject_to_ground,
)
from planet_nn.render.config import SurfaceRenderConfig
from planet_nn.render.surface import render_views
from planet_nn.runtime.rover_views import reproject_rover_views, to_uint8

ROOT = Path(__file__).resolve().parents[1]
RIG_PATH = ROOT / "configs" / "rig" / "tiny.yaml"
RIG = load_rig(RIG_PATH)
LUNA_TEST = ROOT / "data" / "luna_tiny" / "test" / "shard_00000.npz"
CFG = SurfaceRenderConfig(
    planet_radius_m=0.0, shadows=False, photometry=PhotometryConfig(law="lambert"), exposure=2.0
)


def albedo_raster(size_m=160.0, res_m=0.1, seed=0) -> Raster:
    """A flat ground whose albedo has features from 0.5 to 8 m (the views image the albedo)."""
    n = int(size_m / res_m)
    rng = np.random.default_rng(seed)
    alb = sum(
        cv2.resize(
            rng.random((int(size_m / f), int(size_m / f)), dtype=np.float32),
            (n, n),
            interpolation=cv2.INTER_CUBIC,
        )
        for f in (0.5, 2.0, 8.0)
    )
    alb = 0.1 + 0.5 * (alb - alb.min()) / (alb.max() - alb.min())
    return Raster(torch.zeros(n, n), torch.from_numpy(alb), MapGeo(-size_m / 2, size_m / 2, res_m, n, n))


def rendered_views(rig: Rig, x: float, y: float, heading: float) -> np.ndarray:
    """(V, H, W) float32 in [0, 1], rounded to uint8 levels like an image file."""
    views = render_views(albedo_raster(), torch.tensor([[x, y]]), rig, SunConfig(), CFG, heading_rad=heading)
    return to_uint8(views["image"][0].numpy()).astype(np.float32) / 255.0


def training_side(views: np.ndarray, rig: Rig, heading: float) -> np.ndarray:
    top = reproject_to_ground(torch.from_numpy(views)[None], rig, ReprojectConfig(), heading_rad=heading)
    return to_uint8(top[0].numpy())


def grey_diff(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    d = np.abs(a.astype(np.float64) - b.astype(np.float64))
    return float(d.max()), float(d.mean())


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.3])
def test_rendered_views_reproject_the_same_both_ways(heading):
    views = rendered_views(RIG, 3.3, -2.1, heading)
    runtime, _ = reproject_rover_views(views, RIG.cfg, heading, window_m=50.0)
    expected = training_side(views, RIG, heading)
    assert runtime.shape == expected.shape == (224, 224) and runtime.dtype == np.uint8
    assert runtime.std() > 10  # a textured image, not an empty one
    worst, mean = grey_diff(runtime, expected)
    assert worst <= 0.5 and mean <= 0.5, (worst, mean)
    # before rounding too: the same floats, bit for bit
    top, _ = cached_projector(RIG.cfg, ReprojectConfig())[0](views, heading)
    np.testing.assert_array_equal(
        top,
        reproject_to_ground(torch.from_numpy(views)[None], RIG, ReprojectConfig(), heading_rad=heading)[
            0
        ].numpy(),
    )


@pytest.mark.skipif(not LUNA_TEST.is_file(), reason="data/luna_tiny is not generated here")
def test_dataset_views_reproject_the_same_both_ways():
    rig = load_rig(ROOT / "data" / "luna_tiny" / "rig.yaml")
    with np.load(LUNA_TEST) as z:
        views, yaw, stored = z["views"][:3], z["yaw_rad"][:3], z["topdown"][:3]
    for k in range(len(views)):
        v = views[k].astype(np.float32) / 255.0
        runtime, _ = reproject_rover_views(v, rig.cfg, float(yaw[k]), window_m=50.0)
        worst, mean = grey_diff(runtime, training_side(v, rig, float(yaw[k])))
        assert worst <= 0.5 and mean <= 0.5, (worst, mean)
        # the dataset reprojected the float render, the rover its uint8 files: rounding only
        worst, mean = grey_diff(runtime, stored[k])
        assert worst <= 3 and mean <= 0.3, (worst, mean)


def test_distorted_lens_reprojects_within_the_bound(tmp_path):
    data = yaml.safe_load(RIG_PATH.read_text())
    for v in data["views"]:
        v["distortion"].update(k1=-0.15, k2=0.02)
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    rig = load_rig(path)
    views = rendered_views(rig, 1.0, 2.0, 0.4)
    runtime, _ = reproject_rover_views(views, rig.cfg, 0.4, window_m=50.0)
    pinhole_rig, _ = reproject_rover_views(views, RIG.cfg, 0.4, window_m=50.0)
    worst, mean = grey_diff(runtime, training_side(views, rig, 0.4))
    assert worst <= 1 and mean <= 0.05, (worst, mean)
    assert grey_diff(runtime, pinhole_rig)[1] > 1.0  # the lens is undistorted, not ignored


def test_kornia_sampler_agrees_with_the_runtime():
    cfg = ReprojectConfig()
    views = rendered_views(RIG, 0.0, 0.0, 0.3)
    x = torch.from_numpy(views)[None]
    wk = _cached_view_weights(RIG, cfg)
    src = torch.stack([wk[None, :, 0] * x, wk[None, :, 0].expand_as(x), wk[None, :, 1].expand_as(x)], 2)
    M = torch.linalg.inv(ground_homographies(RIG, cfg, torch.tensor([0.3], dtype=torch.float64)))
    top, cov = _blend_torch(src, M, cfg.work_px, cfg.out_px)
    runtime, _ = reproject_rover_views(views, RIG.cfg, 0.3, window_m=50.0)
    seen = cov[0].numpy() > 0.99
    worst, mean = grey_diff(runtime[seen], to_uint8(top[0].numpy())[seen])
    assert worst <= 0.02 * 255 and mean <= 0.5, (worst, mean)


def test_maps_are_built_once_per_rig():
    views = np.zeros((4, 144, 256), np.float32)
    rig = load_rig_config(RIG_PATH, ["mast_height_m=1.9"])  # a rig no other test built
    built = [reproject_rover_views(views, rig, h, window_m=50.0)[1] for h in (0.0, 1.0, 1.0)]
    assert [b["rig_maps_built"] for b in built] == [True, False, False]
    assert [b["heading_maps_built"] for b in built] == [True, True, False]


def test_localise_from_rover_images_equals_localise_from_the_reprojection(tmp_path):
    """The command on 4 image files + the rig gives the ranking of --query on the same square."""
    heading_deg = 30.0
    views = rendered_views(RIG, 4.0, -6.0, math.radians(heading_deg))
    names = []
    for name, img in zip(("f", "r", "b", "l"), views, strict=True):
        names.append(str(tmp_path / f"{name}.png"))
        cv2.imwrite(names[-1], np.round(img * 255).astype(np.uint8))
    ras = albedo_raster()
    small = cv2.resize(ras.albedo.numpy(), (400, 400), interpolation=cv2.INTER_AREA)  # 0.4 m/px
    cv2.imwrite(str(tmp_path / "map.png"), to_uint8(small / small.max()))
    MapGeo(-80.0, 80.0, 0.4, 400, 400).save(tmp_path / "map.json")
    code = (
        "import sys; from planet_nn.cli import main; rc = main(sys.argv[1:]); "
        "print('TORCH_IMPORTED', 'torch' in sys.modules); sys.exit(rc)"
    )
    common = ["localise", "--model", str(ROOT / "models" / "v0_tiny"), "--map", str(tmp_path / "map.png")]
    common += ["--step-m", "10", "--top", "3", "--threads", "1"]
    rover = [*common, "--rig", str(RIG_PATH), "--views", *names, "--yaw-deg", str(heading_deg)]
    rover += ["--heading-align", "off"]  # the query as reprojected at the heading (turned: below)
    res = subprocess.run(
        [sys.executable, "-c", code, *rover, "--out", str(tmp_path / "a")], capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr
    assert "TORCH_IMPORTED False" in res.stdout
    a = json.loads((tmp_path / "a" / "localise.json").read_text())
    assert a["views"] == names and a["yaw_deg"] == heading_deg and a["rig"] == str(RIG_PATH)
    query = cv2.imread(a["query"], cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(query, training_side(views, RIG, math.radians(heading_deg)))
    res = subprocess.run(
        [sys.executable, "-m", "planet_nn.cli", *common, "--query", a["query"], "--out", str(tmp_path / "b")],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    b = json.loads((tmp_path / "b" / "localise.json").read_text())
    assert a["top"] == b["top"]


def _rover_at_30_deg(tmp_path):
    """The rig's views of a rover at 30 deg written as PNGs beside a 160 m map, and
    ``run(yaw_deg, mode, out, model="v0_tiny", **kw)``: ``localise`` of them as that heading."""
    from planet_nn.runtime.localise import localise
    from planet_nn.runtime.rover_views import make_rover_query

    views = rendered_views(RIG, 4.0, -6.0, math.radians(30.0))
    names = []
    for name, img in zip(("f", "r", "b", "l"), views, strict=True):
        names.append(str(tmp_path / f"{name}.png"))
        cv2.imwrite(names[-1], np.round(img * 255).astype(np.uint8))
    small = cv2.resize(albedo_raster().albedo.numpy(), (400, 400), interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(tmp_path / "map.png"), to_uint8(small / small.max()))
    MapGeo(-80.0, 80.0, 0.4, 400, 400).save(tmp_path / "map.json")

    def run(yaw_deg, mode, out, model="v0_tiny", **extra):
        query = make_rover_query(names, RIG_PATH, yaw_deg, tmp_path / out)
        kw = {"step_m": 10.0, "top": 3, "threads": 1, "out_dir": tmp_path / out, "mirror": False, **extra}
        return localise(ROOT / "models" / model, tmp_path / "map.png", None, rover_query=query,
                        heading_align=mode, refine_top=0, **kw)  # fmt: skip

    return views, run


def test_localise_turns_a_rover_off_the_axes_onto_them(tmp_path):
    """A rover at 30 deg: its query is reprojected as if it faced north and every window is
    turned by the same 30 deg, under an index of its own; ``auto`` does it for a model whose
    card measured it, and at 90 deg nothing is turned."""
    from planet_nn.runtime.localise import localise

    views, run = _rover_at_30_deg(tmp_path)

    turned, plain = run(30.0, "on", "turned"), run(30.0, "off", "plain")
    assert turned["heading_align"] == {
        "applied": True,
        "yaw_deg": 30.0,
        "axis_turn_deg": 30.0,
        "turn_deg": 30.0,
    }
    assert plain["heading_align"] == {"applied": False, "reason": "--heading-align off"}
    # the turned query is the reprojection of a rover facing north; the index is the turned map's
    query = cv2.imread(turned["query"], cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(query, training_side(views, RIG, 0.0))
    assert turned["index"] != plain["index"] and turned["top"] != plain["top"]
    # auto: v0_tiny's card measured no heading alignment; the default's did
    assert "card has no evaluation measured" in run(30.0, "auto", "auto_tiny")["heading_align"]["reason"]
    default = run(30.0, "auto", "auto_default", model="v0_tiny_distil48_mirror")
    assert default["heading_align"]["applied"] and default["heading_align"]["axis_turn_deg"] == 30.0
    at_90 = run(90.0, "auto", "at_90", model="v0_tiny_distil48_mirror")
    assert at_90["heading_align"] == {"applied": False, "reason": "auto: the heading is a multiple of 90 deg"}
    with pytest.raises(InputError, match="needs the rover's views"):
        localise(ROOT / "models" / "v0_tiny", tmp_path / "map.png", turned["query"], heading_align="on",
                 out_dir=tmp_path / "file")  # fmt: skip


def test_heading_bins_share_one_index_per_bin(tmp_path):
    """With ``heading_step_deg`` 10, rovers at 28 and 33 deg are turned by the bin's 30 deg and
    searched under one index, built once; their queries keep the cameras 2 deg and 3 deg off the
    image axes, and say so. A step that does not divide 90 deg is refused."""
    from planet_nn.runtime.localise import localise

    views, run = _rover_at_30_deg(tmp_path)
    first = run(28.0, "on", "bins", heading_step_deg=10.0)
    second = run(33.0, "on", "bins", heading_step_deg=10.0)
    assert first["heading_align"] == {
        "applied": True,
        "yaw_deg": 28.0,
        "axis_turn_deg": 30.0,
        "turn_deg": 30.0,
        "step_deg": 10.0,
        "cameras_off_axes_deg": pytest.approx(-2.0),
    }
    assert second["heading_align"]["turn_deg"] == 30.0
    assert second["heading_align"]["cameras_off_axes_deg"] == pytest.approx(3.0)
    assert first["index_built"] and not second["index_built"] and first["index"] == second["index"]
    # the query: reprojected at the heading less the bin's turn
    query = cv2.imread(second["query"], cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(query, training_side(views, RIG, math.radians(3.0)))
    # every bin's index built ahead (30 deg bins: -30, 0, 30), then no rover builds one
    ahead = run(31.0, "on", "ahead", heading_step_deg=30.0, prebuild_heading_bins=True)
    assert ahead["heading_bins"]["turns_deg"] == [-30.0, 0.0, 30.0] and ahead["heading_bins"]["built"] == 2
    assert len(list((tmp_path / "ahead").glob("index_*.npz"))) == 3
    for yaw in (2.0, 118.0, -80.0, 200.0):
        later = run(yaw, "on", "ahead", heading_step_deg=30.0)
        assert not later["index_built"], yaw
    edge = run(-45.0, "on", "ahead", heading_step_deg=30.0)  # rounds to -60 deg, i.e. the 30 deg bin
    assert edge["heading_align"]["turn_deg"] == 30.0 and not edge["index_built"]
    assert edge["heading_align"]["cameras_off_axes_deg"] == pytest.approx(15.0)
    with pytest.raises(InputError, match="--heading-step-deg"):
        run(31.0, "on", "no_step", prebuild_heading_bins=True)
    exact = run(33.0, "on", "exact")  # unbinned: a turn, and an index, of its own
    assert exact["heading_align"]["turn_deg"] == 33.0 and "step_deg" not in exact["heading_align"]
    with pytest.raises(InputError, match="divide 90"):
        localise(ROOT / "models" / "v0_tiny", tmp_path / "map.png", second["query"], heading_step_deg=7.0,
                 out_dir=tmp_path / "seven")  # fmt: skip
