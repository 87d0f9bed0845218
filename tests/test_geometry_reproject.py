"""Reprojection of the rover views onto the ground: match with the nadir view, markers, masks."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch
import torch.nn.functional as F

from planet_nn.base.camera import load_rig
from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.photometry import PhotometryConfig
from planet_nn.base.raster import Raster
from planet_nn.base.sun import SunConfig
from planet_nn.errors import InputError
from planet_nn.geometry.config import ReprojectConfig
from planet_nn.geometry.reproject import _blend_cpu, _blend_torch, reproject_to_ground
from planet_nn.render.config import SurfaceRenderConfig
from planet_nn.render.surface import render_views

ROOT = Path(__file__).resolve().parents[1]
RIG = load_rig(ROOT / "configs" / "rig" / "tiny.yaml")
SUN = SunConfig()
# Lambert on a flat plane: brightness = albedo x constant, so the views image the albedo.
CFG = SurfaceRenderConfig(
    planet_radius_m=0.0, shadows=False, photometry=PhotometryConfig(law="lambert"), exposure=2.0
)


def pattern_raster(feature_m=2.0, res_m=0.1, size_m=120.0, seed=0) -> Raster:
    n = int(size_m / res_m)
    g = torch.Generator().manual_seed(seed)
    coarse = torch.rand(1, 1, int(size_m / feature_m), int(size_m / feature_m), generator=g)
    alb = 0.1 + 0.5 * F.interpolate(coarse, size=(n, n), mode="bicubic", align_corners=False)[0, 0].clamp(
        0, 1
    )
    return Raster(torch.zeros(n, n), alb, MapGeo(-size_m / 2, size_m / 2, res_m, n, n))


def nadir(ras: Raster, x: float, y: float, cfg: ReprojectConfig) -> torch.Tensor:
    """The orbital-like view of the same square: albedo on the work grid, area-resized."""
    S = cfg.work_px
    c = (torch.arange(S, dtype=torch.float64) + 0.5) * cfg.work_res_m - cfg.square_m / 2
    X = (x + c[None, :]).expand(S, S).float()
    Y = (y - c[:, None]).expand(S, S).float()
    img = ras.albedo_at(X, Y)
    return F.interpolate(img[None, None], size=(cfg.out_px, cfg.out_px), mode="area")[0, 0]


def ncc(a: torch.Tensor, b: torch.Tensor) -> float:
    a = (a - a.mean()) / a.std()
    b = (b - b.mean()) / b.std()
    return float((a * b).mean())


@pytest.mark.parametrize("heading", [0.0, 0.7])
def test_reprojection_matches_the_nadir_view(heading):
    ras = pattern_raster()
    x, y = 3.3, -2.1
    views = render_views(ras, torch.tensor([[x, y]]), RIG, SUN, CFG, heading_rad=heading)["image"]
    cfg = ReprojectConfig()
    top, cov = reproject_to_ground(views, RIG, cfg, heading_rad=heading, return_weight=True)
    assert top.shape == (1, 224, 224) and cov.shape == (1, 224, 224)
    seen = cov[0] > 0.99
    assert float(seen.float().mean()) > 0.7
    assert ncc(top[0][seen], nadir(ras, x, y, cfg)[seen]) > 0.9
    # The unseen square around the rover stays black.
    c = cfg.out_px // 2
    assert float(top[0, c - 3 : c + 3, c - 3 : c + 3].abs().max()) == 0.0


@pytest.mark.parametrize("heading,out_px", [(0.0, 1000), (0.4, 224)])
def test_marker_lands_where_it_should(heading, out_px):
    n, res = 1000, 0.05
    geo = MapGeo(-25.0, 25.0, res, n, n)
    mx, my = -6.3, 9.1  # marker centre, world metres; the rover stands at (1, -1)
    xs, ys = geo.ij_to_xy(torch.arange(n)[:, None].float(), torch.arange(n)[None, :].float())
    marker = ((xs - mx).abs() <= 0.3) & ((ys - my).abs() <= 0.3)
    ras = Raster(torch.zeros(n, n), torch.where(marker, 0.9, 0.05), geo)
    x, y = 1.0, -1.0
    views = render_views(ras, torch.tensor([[x, y]]), RIG, SUN, CFG, heading_rad=heading)["image"]
    cfg = ReprojectConfig(out_px=out_px)
    top = reproject_to_ground(views, RIG, cfg, heading_rad=heading)[0]
    w = (top - 0.2).clamp_min(0)
    i = torch.arange(out_px, dtype=torch.float64)
    ci = float((w.sum(1) * i).sum() / w.sum())
    cj = float((w.sum(0) * i).sum() / w.sum())
    res_out = cfg.square_m / out_px
    expect_j = (mx - (x - cfg.square_m / 2)) / res_out - 0.5
    expect_i = ((y + cfg.square_m / 2) - my) / res_out - 0.5
    assert abs(ci - expect_i) < 1.0 and abs(cj - expect_j) < 1.0


def test_ground_beyond_the_cut_is_removed():
    ras = pattern_raster(size_m=200.0, res_m=0.25)
    views = render_views(ras, torch.tensor([[0.0, 0.0]]), RIG, SUN, CFG)["image"]
    cfg = ReprojectConfig(square_m=80.0, work_res_m=0.2, out_px=400)
    top = reproject_to_ground(views, RIG, cfg)[0]
    res = cfg.square_m / cfg.out_px
    c = (torch.arange(cfg.out_px) + 0.5) * res - cfg.square_m / 2
    east, north = c[None, :].expand_as(top), -c[:, None].expand_as(top)
    beyond = torch.maximum(east.abs(), north.abs()) > cfg.max_ahead_m + 3.0  # + one view row at 25 m
    near = torch.maximum(east.abs(), north.abs()) < cfg.max_ahead_m - 3.0
    assert float(top[beyond].abs().max()) == 0.0
    assert float((top[near & (torch.hypot(east, north) > 4.0)] > 0).float().mean()) > 0.99


def test_opencv_and_kornia_paths_agree():
    g = torch.Generator().manual_seed(0)
    views = F.avg_pool2d(torch.rand(2, 4, 144, 256, generator=g), 3, 1, 1)
    cfg = ReprojectConfig(work_res_m=0.1, out_px=100)
    from planet_nn.geometry.reproject import _cached_view_weights, ground_homographies

    heading = torch.tensor([0.0, 0.3], dtype=torch.float64)
    wk = _cached_view_weights(RIG, cfg)
    src = torch.stack(
        [wk[None, :, 0] * views, wk[None, :, 0].expand_as(views), wk[None, :, 1].expand_as(views)], 2
    )
    M = torch.linalg.inv(ground_homographies(RIG, cfg, heading))
    a, ca = _blend_cpu(src, M, cfg.work_px, cfg.out_px)
    b, cb = _blend_torch(src, M, cfg.work_px, cfg.out_px)
    assert float((ca - cb).abs().max()) < 0.02
    both = (ca > 0.99) & (cb > 0.99)
    assert float((a - b)[both].abs().max()) < 0.02


def test_distorted_rig_is_undistorted_before_reprojection(tmp_path):
    import yaml

    data = yaml.safe_load((ROOT / "configs" / "rig" / "tiny.yaml").read_text())
    for v in data["views"]:
        v["distortion"]["k1"] = -0.15
        v["distortion"]["k2"] = 0.02
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    rig = load_rig(path)
    ras = pattern_raster()
    pinhole = render_views(ras, torch.tensor([[0.0, 0.0]]), RIG, SUN, CFG)["image"]
    distorted = render_views(ras, torch.tensor([[0.0, 0.0]]), rig, SUN, CFG)["image"]
    assert float((pinhole - distorted).abs().mean()) > 0.01  # the lens changes the views
    cfg = ReprojectConfig()
    a, ca = reproject_to_ground(pinhole, RIG, cfg, return_weight=True)
    b, cb = reproject_to_ground(distorted, rig, cfg, return_weight=True)
    both = (ca > 0.99) & (cb > 0.99)
    assert ncc(a[both], b[both]) > 0.95


def test_views_of_the_wrong_shape_are_input_errors():
    with pytest.raises(InputError, match="views must be"):
        reproject_to_ground(torch.zeros(1, 3, 144, 256), RIG, ReprojectConfig())
    with pytest.raises(InputError, match="views must be"):
        reproject_to_ground(torch.zeros(1, 4, 100, 256), RIG, ReprojectConfig())
    with pytest.raises(InputError, match="heading_rad"):
        reproject_to_ground(torch.zeros(2, 4, 144, 256), RIG, ReprojectConfig(), heading_rad=torch.zeros(3))
    assert math.isfinite(ReprojectConfig().work_px)
