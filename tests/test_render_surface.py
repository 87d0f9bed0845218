"""Rover views: geometric truth on analytic worlds, shading, shadows, batching, bad input."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import torch

from planet_nn.base.camera import load_rig
from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.photometry import PhotometryConfig, reflectance
from planet_nn.base.raster import Raster
from planet_nn.base.sun import SunConfig
from planet_nn.errors import InputError
from planet_nn.render.config import SurfaceRenderConfig
from planet_nn.render.surface import prepare_terrain, render_views

ROOT = Path(__file__).resolve().parents[1]
RIG = load_rig(ROOT / "configs" / "rig" / "tiny.yaml")
SUN = SunConfig(elevation_deg=30.0, azimuth_deg=90.0)


def flat_raster(size_m=200.0, res_m=0.25, albedo=0.3, height=0.0, baked=False, pattern=False) -> Raster:
    n = int(size_m / res_m)
    geo = MapGeo(-size_m / 2, size_m / 2, res_m, n, n)
    a = torch.full((n, n), albedo)
    if pattern:
        g = torch.Generator().manual_seed(1)
        a = 0.1 + 0.5 * torch.rand(n, n, generator=g)
    return Raster(torch.full((n, n), height), a, geo, shading_baked=baked)


def box_raster(res_m=0.02, size_m=24.0) -> Raster:
    """Flat ground with a box x in [-1, 1], y in [7.5, 8.5], 1 m tall."""
    n = int(size_m / res_m)
    geo = MapGeo(-size_m / 2, size_m / 2, res_m, n, n)
    x, y = geo.ij_to_xy(torch.arange(n)[:, None].float(), torch.arange(n)[None, :].float())
    inside = (x.abs() <= 1.0) & (y >= 7.5) & (y <= 8.5)
    return Raster(inside.float(), torch.full((n, n), 0.3), geo)


def analytic_pixels(heading: float, view: int):
    """Each pixel's world ray direction (H, W, 3) for a rover at the origin."""
    K = RIG.cameras[view].K
    R = RIG.rotations(torch.tensor([heading], dtype=torch.float64))[0, view]
    H, W = RIG.size
    v, u = torch.meshgrid(
        torch.arange(H, dtype=torch.float64), torch.arange(W, dtype=torch.float64), indexing="ij"
    )
    d = torch.stack([u, v, torch.ones_like(u)], -1) @ torch.linalg.inv(K).T
    return d @ R  # R^T d for each pixel


def project(point, heading: float = 0.0, view: int = 0, cam_z: float = 2.0):
    """(u, v) pixel of a world point for the rover at the origin on flat ground."""
    K = RIG.cameras[view].K
    R = RIG.rotations(torch.tensor([heading], dtype=torch.float64))[0, view]
    p = (
        K
        @ R
        @ (torch.tensor(point, dtype=torch.float64) - torch.tensor([0.0, 0.0, cam_z], dtype=torch.float64))
    )
    return float(p[0] / p[2]), float(p[1] / p[2])


FLAT_CFG = SurfaceRenderConfig(planet_radius_m=0.0, shadows=False)


@pytest.mark.parametrize("heading", [0.0, 0.6])
def test_flat_world_horizon_and_ground_distance(heading):
    ras = flat_raster(size_m=3200.0, res_m=4.0, height=5.0)  # the horizon needs far terrain
    out = render_views(ras, torch.tensor([[10.0, -20.0]]), RIG, SUN, FLAT_CFG, heading_rad=heading)
    H, W = RIG.size
    assert out["image"].shape == (1, 4, H, W) and out["depth_m"].shape == (1, 4, H, W)
    K = RIG.cameras[0].K
    horizon_row = float(K[1, 2]) - float(K[1, 1]) * math.tan(math.radians(15.0))  # level ray of a 15 deg tilt
    for view in range(4):
        sky = out["sky"][0, view]
        # Rows above the horizon are sky, rows a pixel below it ground, in every column.
        assert bool(sky[: math.floor(horizon_row - 0.5)].all())
        assert not bool(sky[math.ceil(horizon_row + 0.5) :].any())
        d = analytic_pixels(heading, view)
        t = 2.0 / (-d[..., 2]).clamp_min(1e-12)
        gx, gy = 10.0 + t * d[..., 0], -20.0 + t * d[..., 1]
        rows_ok = torch.arange(H)[:, None].expand(H, W) >= horizon_row + 2  # ground > ~1.5 km is cut at far_m
        xyz = out["xyz_m"][0, view].double()
        err = torch.hypot(xyz[0] - gx, xyz[1] - gy)[rows_ok]
        dist = torch.hypot(gx - 10.0, gy + 20.0)[rows_ok]
        assert float((err / dist).max()) < 1e-3, "ground distance of some pixel is off by > 0.1%"
        assert torch.allclose(xyz[2][rows_ok], torch.full_like(xyz[2][rows_ok], 5.0), atol=1e-3)
        # depth_m is the z-depth along the optical axis: range times cos(angle off axis).
        rng = t * d.norm(dim=-1)
        cos_off = 1.0 / d.norm(dim=-1)  # d has unit length along the optical axis (camera z = 1)
        assert torch.allclose(out["depth_m"][0, view].double()[rows_ok], (rng * cos_off)[rows_ok], rtol=1e-3)
        assert bool((out["depth_m"][0, view][sky] == 0).all())
        assert bool((out["image"][0, view][sky] == 0).all()), "the sky is black"


def test_box_lands_where_projection_says():
    ras = box_raster()
    out = render_views(ras, torch.tensor([[0.0, 0.0]]), RIG, SUN, FLAT_CFG)
    z = out["xyz_m"][0, 0, 2]
    on_box = (z > 0.5) & ~out["sky"][0, 0]
    u_c, _ = project((0.0, 8.0, 0.5))
    col = on_box[:, round(u_c)]
    rows = col.nonzero()[:, 0]
    _, v_top = project((0.0, 8.5, 1.0))  # far top edge: the camera looks down on the box
    _, v_bottom = project((0.0, 7.5, 0.5))  # lowest point counted as "on the box" (z > 0.5)
    assert abs(int(rows.min()) - math.ceil(v_top)) <= 1
    assert abs(int(rows.max()) - math.floor(v_bottom)) <= 1
    _, v_mid = project((0.0, 7.5, 0.75))
    cols = on_box[round(v_mid)].nonzero()[:, 0]
    u_left, _ = project((-1.0, 7.5, 0.75))
    u_right, _ = project((1.0, 7.5, 0.75))
    assert abs(int(cols.min()) - math.ceil(u_left)) <= 1
    assert abs(int(cols.max()) - math.floor(u_right)) <= 1
    # Occlusion: no pixel sees the ground right behind the box.
    xyz = out["xyz_m"][0, 0]
    behind = (xyz[0].abs() < 0.8) & (xyz[1] > 8.6) & (xyz[1] < 9.5) & (xyz[2] < 0.01)
    assert not bool(behind.any())
    # The front face is seen at its true distance.
    face = on_box & (xyz[1] < 7.52)
    # within the sweep's sample spacing along the ray (2% of the distance here)
    assert bool(face.any()) and float((xyz[1][face] - 7.5).abs().max()) < 0.1


def test_box_casts_its_shadow():
    ras = box_raster(res_m=0.05)
    cfg = SurfaceRenderConfig(planet_radius_m=0.0, shadows=True, ambient=0.0)
    out = render_views(ras, torch.tensor([[0.0, 0.0]]), RIG, SUN, cfg)
    xyz, img = out["xyz_m"][0, 0], out["image"][0, 0]
    ground = (xyz[2] < 0.01) & ~out["sky"][0, 0]
    # Sun from the east at 30 deg: shadow west of the box over 1 / tan(30 deg) = 1.73 m.
    shadow = ground & (xyz[0] > -2.5) & (xyz[0] < -1.2) & (xyz[1] > 7.6) & (xyz[1] < 8.4)
    lit = ground & (xyz[0] > -4.5) & (xyz[0] < -3.0) & (xyz[1] > 7.6) & (xyz[1] < 8.4)
    assert int(shadow.sum()) > 10 and int(lit.sum()) > 10
    assert float(img[shadow].max()) < 0.02
    assert float(img[lit].min()) > 0.1


@pytest.mark.parametrize("law", ["lambert", "lunar_lambert"])
def test_flat_plane_brightness_follows_the_law(law):
    ras = flat_raster(albedo=0.3)
    cfg = SurfaceRenderConfig(
        planet_radius_m=0.0, shadows=False, exposure=1.5, photometry=PhotometryConfig(law=law)
    )
    out = render_views(ras, torch.tensor([[0.0, 0.0]]), RIG, SUN, cfg)
    ground = ~out["sky"][0]
    xyz = out["xyz_m"][0].double()  # (V, 3, H, W)
    e = out["camera_xyz_m"][0].double()[:, :, None, None] - xyz
    e = e / e.norm(dim=1, keepdim=True)
    s = torch.tensor(SUN.direction(), dtype=torch.float64)[None, :, None, None]
    cos_i = torch.full_like(e[:, 2], math.sin(math.radians(30.0)))
    cos_e = e[:, 2]
    phase = torch.acos((e * s).sum(1).clamp(-1, 1))
    expect = (1.5 * 0.3 * reflectance(cos_i, cos_e, phase, cfg.photometry)).clamp(0, 1)
    assert torch.allclose(out["image"][0].double()[ground], expect[ground], atol=2e-3)
    if law == "lambert":
        assert torch.allclose(out["image"][0][ground], torch.tensor(1.5 * 0.3 * 0.5), atol=1e-4)


def test_twin_world_shows_its_texture_unshaded():
    ras = flat_raster(pattern=True, baked=True, res_m=0.5)
    out = render_views(ras, torch.tensor([[3.0, 4.0]]), RIG, SUN, FLAT_CFG)
    ground = ~out["sky"][0]
    xyz = out["xyz_m"][0]
    expect = ras.albedo_at(xyz[:, 0], xyz[:, 1])
    assert torch.allclose(out["image"][0][ground], expect[ground], atol=1e-5)


def test_batch_equals_single_renders_and_heading():
    ras = flat_raster(pattern=True, res_m=0.5)
    pos = torch.tensor([[0.0, 0.0], [12.0, -7.0]])
    heads = torch.tensor([0.0, 1.0])
    both = render_views(ras, pos, RIG, SUN, FLAT_CFG, heading_rad=heads)
    for b in range(2):
        one = render_views(ras, pos[b : b + 1], RIG, SUN, FLAT_CFG, heading_rad=heads[b : b + 1])
        assert torch.allclose(both["image"][b], one["image"][0], atol=1e-5)
    # A rover turned by 90 degrees sees in its front camera what the other saw in its right one.
    a = render_views(ras, pos[:1], RIG, SUN, FLAT_CFG, heading_rad=0.0)
    b = render_views(ras, pos[:1], RIG, SUN, FLAT_CFG, heading_rad=math.pi / 2)
    assert torch.allclose(a["image"][0, 1], b["image"][0, 0], atol=1e-4)


def test_chunking_does_not_change_a_pixel():
    """Locations rendered together or apart give the same bytes (twin views rely on it)."""

    ras = flat_raster(pattern=True, baked=True, res_m=0.5)
    g = torch.Generator().manual_seed(2)
    ras = Raster(torch.rand(ras.height_m.shape, generator=g) * 0.8, ras.albedo, ras.geo, shading_baked=True)
    pos = torch.tensor([[0.0, 0.0], [12.0, -7.0], [-20.0, 5.0], [3.0, 30.0], [-9.0, -40.0]])
    heads = torch.tensor([0.0, 1.0, 2.0, -1.0, 0.5])
    images = [
        render_views(ras, pos, RIG, SUN, dataclasses.replace(FLAT_CFG, chunk_locations=c), heading_rad=heads)[
            "image"
        ]
        for c in (1, 4, 16)
    ]
    assert torch.equal(images[0], images[1]) and torch.equal(images[0], images[2])
    assert float(images[0].std()) > 0.01  # textured, not blank


def test_prepared_terrain_is_reused():
    ras = flat_raster(pattern=True, res_m=0.5)
    shaded = prepare_terrain(ras, SUN, FLAT_CFG)
    a = render_views(shaded, torch.tensor([[1.0, 2.0]]), RIG, SUN, FLAT_CFG)
    b = render_views(ras, torch.tensor([[1.0, 2.0]]), RIG, SUN, FLAT_CFG)
    assert torch.equal(a["image"], b["image"])


@pytest.mark.parametrize("shadows", [True, False])
def test_prepared_fields_are_albedo_normals_and_light_in_one_tensor(shadows):
    """prepare_terrain writes each channel in place: the numbers of the three functions, and the
    layer's albedo is channel 0 itself (no second copy)."""
    from planet_nn.base.photometry import cast_shadow, surface_normals

    g = torch.Generator().manual_seed(3)
    base = flat_raster(size_m=40.0, res_m=0.5, pattern=True)
    heights = torch.cumsum(torch.randn(80, 80, generator=g), 0) * 0.3
    ras = Raster(heights, base.albedo, base.geo)
    cfg = dataclasses.replace(FLAT_CFG, shadows=shadows)
    shaded = prepare_terrain(ras, SUN, cfg)
    lit = cast_shadow(heights, 0.5, SUN)[None] if shadows else torch.ones(1, 80, 80)
    expected = torch.cat([base.albedo[None], surface_normals(heights, 0.5), lit])
    assert torch.equal(shaded.fields[0], expected)
    assert shaded.layers[0].albedo.data_ptr() == shaded.fields[0].data_ptr()
    assert torch.equal(ras.albedo, base.albedo)  # the caller's raster is left as it was
    if shadows:
        assert 0.05 < float(lit.mean()) < 0.95  # some shadow, some light


def test_bad_positions_are_input_errors():
    ras = flat_raster(size_m=100.0, res_m=1.0)
    with pytest.raises(InputError, match="outside the world"):
        render_views(ras, torch.tensor([[0.0, 0.0], [80.0, 0.0]]), RIG, SUN, FLAT_CFG)
    with pytest.raises(InputError, match=r"\(B, 2\)"):
        render_views(ras, torch.tensor([0.0, 0.0]), RIG, SUN, FLAT_CFG)
    with pytest.raises(InputError, match="NaN"):
        render_views(ras, torch.tensor([[float("nan"), 0.0]]), RIG, SUN, FLAT_CFG)


def test_artefacts_in_the_render_are_seeded():
    from planet_nn.render.config import ArtefactConfig, NoiseArtefact

    ras = flat_raster(pattern=True, res_m=0.5)
    cfg = SurfaceRenderConfig(
        planet_radius_m=0.0, shadows=False, artefacts=ArtefactConfig(noise=NoiseArtefact(probability=1.0))
    )
    pos = torch.tensor([[0.0, 0.0]])
    a = render_views(ras, pos, RIG, SUN, cfg, generator=torch.Generator().manual_seed(5))["image"]
    b = render_views(ras, pos, RIG, SUN, cfg, generator=torch.Generator().manual_seed(5))["image"]
    c = render_views(ras, pos, RIG, SUN, cfg, generator=torch.Generator().manual_seed(6))["image"]
    assert torch.equal(a, b) and not torch.equal(a, c)
