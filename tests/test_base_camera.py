"""Cameras: intrinsics from field of view, rotations, rig YAML, distortion."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml

from planet_nn.base.camera import Rig, distortion_grids, intrinsics, load_rig, world_to_camera
from planet_nn.base.rig_config import DistortionConfig, RigConfig, ViewConfig
from planet_nn.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def test_intrinsics_reproduce_the_field_of_view():
    view = ViewConfig(width_px=256, height_px=144, hfov_deg=90.0, vfov_deg=50.6)
    K = intrinsics(view)
    assert K[0, 0] == pytest.approx(128.0)
    # A ray at half the field of view lands on the outer edge of the image (-0.5 / W - 0.5).
    edge = K @ torch.tensor(
        [math.tan(math.radians(45.0)), math.tan(math.radians(25.3)), 1.0], dtype=torch.float64
    )
    assert float(edge[0]) == pytest.approx(255.5)
    assert float(edge[1]) == pytest.approx(143.5)


def test_world_to_camera_axes():
    R = world_to_camera(
        torch.tensor([0.0, math.pi / 2], dtype=torch.float64),
        torch.tensor([0.0, math.radians(15)], dtype=torch.float64),
    )
    for r in R:
        assert torch.allclose(r @ r.T, torch.eye(3, dtype=torch.float64), atol=1e-12)
        assert float(torch.linalg.det(r)) == pytest.approx(1.0)
    # Level camera facing north: optical axis = north, x = east, y = down.
    assert torch.allclose(R[0, 2], torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64), atol=1e-12)
    assert torch.allclose(R[0, 0], torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64), atol=1e-12)
    assert torch.allclose(R[0, 1], torch.tensor([0.0, 0.0, -1.0], dtype=torch.float64), atol=1e-12)
    # Facing east (yaw 90, clockwise from north), tilted 15 deg down.
    t = math.radians(15)
    assert torch.allclose(
        R[1, 2], torch.tensor([math.cos(t), 0.0, -math.sin(t)], dtype=torch.float64), atol=1e-12
    )


def test_rig_files_hold_the_thesis_rig():
    for name, size in (("thesis", (1080, 1920)), ("tiny", (144, 256))):
        rig = load_rig(ROOT / "configs" / "rig" / f"{name}.yaml")
        assert len(rig) == 4 and rig.size == size
        assert [c.cfg.yaw_deg for c in rig.cameras] == [0.0, 90.0, 180.0, 270.0]
        assert [c.name for c in rig.cameras] == ["front", "right", "rear", "left"]
        assert rig.mast_height_m == 2.0
        assert all(
            c.cfg.tilt_deg == 15.0 and c.cfg.hfov_deg == 90.0 and c.cfg.vfov_deg == 50.6 for c in rig.cameras
        )


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "rig.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def _tiny() -> dict:
    return yaml.safe_load((ROOT / "configs" / "rig" / "tiny.yaml").read_text())


def test_rig_missing_field_is_a_config_error(tmp_path):
    data = _tiny()
    del data["views"][2]["tilt_deg"]
    with pytest.raises(ConfigError, match=r"views\[2\]\.tilt_deg"):
        load_rig(_write(tmp_path, data))
    data = _tiny()
    del data["mast_height_m"]
    with pytest.raises(ConfigError, match="mast_height_m"):
        load_rig(_write(tmp_path, data))
    data = _tiny()
    del data["views"][0]["distortion"]["k2"]
    with pytest.raises(ConfigError, match="distortion.k2"):
        load_rig(_write(tmp_path, data))


def test_rig_unknown_field_and_bad_values(tmp_path):
    data = _tiny()
    data["views"][0]["tilt"] = 3.0
    with pytest.raises(ConfigError, match="tilt"):
        load_rig(_write(tmp_path, data))
    data = _tiny()
    data["views"][1]["width_px"] = 300
    with pytest.raises(ConfigError, match="one image size"):
        load_rig(_write(tmp_path, data))


def test_tilt_that_sees_no_ground_is_a_config_error(tmp_path):
    data = _tiny()
    data["views"][0]["tilt_deg"] = -30.0  # looking up: the lowest ray is 4.7 deg above the horizon
    with pytest.raises(ConfigError, match="sees no ground"):
        load_rig(_write(tmp_path, data))
    with pytest.raises(ConfigError, match="sees no ground"):
        ViewConfig(tilt_deg=-25.3)


def test_overrides_reach_the_rig(tmp_path):
    rig = load_rig(ROOT / "configs" / "rig" / "tiny.yaml", ["mast_height_m=1.5"])
    assert rig.mast_height_m == 1.5
    assert float(rig.centres(torch.zeros(1))[0, 0, 2]) == 1.5


def test_distortion_matches_opencv_and_round_trips():
    view = ViewConfig(distortion=DistortionConfig(k1=-0.12, k2=0.02, p1=0.001, p2=-0.002, k3=0.0))
    K = intrinsics(view)
    dist = torch.tensor(view.distortion.opencv(), dtype=torch.float64)
    H, W = view.height_px, view.width_px
    to_distorted, to_pinhole = distortion_grids(K, dist, H, W)
    # to_pinhole at pixel p holds where p's ray lands through the lens: OpenCV's projectPoints.
    pts = np.array([[10.0, 20.0], [200.0, 100.0], [127.5, 71.5]])
    rays = np.concatenate(
        [cv2.undistortPoints(pts[:, None], K.numpy(), None).reshape(-1, 2), np.ones((3, 1))], 1
    )
    proj, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), K.numpy(), dist.numpy())
    grid_px = (to_pinhole[0] + 1) / 2 * torch.tensor([W - 1.0, H - 1.0])
    got = grid_px[pts[:, 1].astype(int), pts[:, 0].astype(int)].numpy()
    exact = pts.astype(int)
    rays = np.concatenate(
        [cv2.undistortPoints(exact[:, None].astype(float), K.numpy(), None).reshape(-1, 2), np.ones((3, 1))],
        1,
    )
    proj, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), K.numpy(), dist.numpy())
    np.testing.assert_allclose(got, proj.reshape(-1, 2), atol=1e-3)
    # Distorting a pinhole image and undistorting it again gives it back (inside the image).
    img = torch.rand(1, 1, H, W, generator=torch.Generator().manual_seed(0))
    img = torch.nn.functional.avg_pool2d(img, 5, 1, 2)
    from planet_nn.base.camera import Camera

    cam = Camera(view)
    back = cam.undistort_images(cam.distort_images(img))
    inner = (slice(None), slice(None), slice(20, -20), slice(30, -30))
    assert float((back - img)[inner].abs().mean()) < 0.01
    assert float((cam.distort_images(img) - img)[inner].abs().mean()) > 0.02


def test_rig_default_config_is_the_thesis_geometry():
    rig = Rig(RigConfig())
    assert len(rig) == 4 and rig.mast_height_m == 2.0
    az = rig.azimuths(torch.tensor([0.5]))[0]
    assert torch.allclose(
        az - 0.5, torch.tensor([0.0, math.pi / 2, math.pi, 3 * math.pi / 2], dtype=torch.float64)
    )
