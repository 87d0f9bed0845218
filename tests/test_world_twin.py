"""The twin world: orbital DEM + orbital texture, from the synthetic world and from real data."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from realdata import PIT_DEM, PIT_ORTHO, REPO, needs_pit

from planet_nn.base.mapgeo import MapGeo
from planet_nn.world import twin

# ----------------------------------------------------------------------------- products


def test_snapped_geo_aligns_to_the_pixel_grid():
    geo = twin.snapped_geo((-10.3, 5.2, 40.9, 60.0), 1.0)
    assert (geo.x_min_m, geo.y_max_m, geo.width_px, geo.height_px) == (-10.0, 60.0, 50, 54)
    assert geo.x_max_m <= 40.9 and geo.y_min_m >= 5.2


def test_dem_on_grid_is_exact_on_a_plane():
    dem_geo = MapGeo(0.0, 100.0, 1.0, 100, 100)
    jj, ii = np.meshgrid(np.arange(100), np.arange(100))
    x, y = dem_geo.ij_to_xy(ii, jj)
    plane = torch.tensor(0.3 * x - 0.1 * y + 2.0, dtype=torch.float32)
    fine = MapGeo(20.0, 80.0, 0.25, 160, 160)
    up = twin.dem_on_grid(plane, dem_geo, fine)
    fj, fi = np.meshgrid(np.arange(160), np.arange(160))
    fx, fy = fine.ij_to_xy(fi, fj)
    np.testing.assert_allclose(up.numpy(), 0.3 * fx - 0.1 * fy + 2.0, atol=1e-4)


def test_dem_on_grid_in_bands_equals_one_pass(monkeypatch):
    g = torch.Generator().manual_seed(5)
    dem = torch.randn(60, 70, generator=g)
    dem_geo = MapGeo(0.0, 60.0, 1.0, 70, 60)
    fine = MapGeo(3.3, 57.1, 0.22, 250, 230)
    one = twin.dem_on_grid(dem, dem_geo, fine)
    monkeypatch.setattr(twin, "_DEM_BAND_ROWS", 7)
    banded = twin.dem_on_grid(dem, dem_geo, fine)
    assert banded.shape == (230, 250) and torch.equal(one, banded)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_sample_grid_matches_the_grid_sample_formula_exactly(dtype):
    """sample_grid builds its normalised grid in place; the numbers are those of the formula."""
    import torch.nn.functional as F

    from planet_nn.base.raster import sample_grid

    g = torch.Generator().manual_seed(0)
    geo = MapGeo(x_min_m=-3.7, y_max_m=11.3, res_m=0.37, width_px=23, height_px=17)
    field = torch.rand(17, 23, generator=g)
    x = (torch.rand(9, 13, generator=g, dtype=torch.float64) * 10 - 4).to(dtype)
    y = (torch.rand(9, 13, generator=g, dtype=torch.float64) * 8 + 4).to(dtype)
    gx = 2.0 * (x - geo.x_min_m) / (geo.width_px * geo.res_m) - 1.0
    gy = 2.0 * (geo.y_max_m - y) / (geo.height_px * geo.res_m) - 1.0
    grid = torch.stack([gx, gy], dim=-1).reshape(1, 1, -1, 2).to(field.dtype)
    want = F.grid_sample(field[None, None], grid, mode="bilinear", padding_mode="border", align_corners=False)
    assert torch.equal(sample_grid(field, geo, x, y), want.reshape(9, 13))
    # broadcast views (dem_on_grid's meshgrid) give the same numbers as materialised grids
    xs, ys = x[0], y[:, 0]
    yy, xx = torch.meshgrid(ys, xs, indexing="ij")
    assert torch.equal(sample_grid(field, geo, xx, yy), sample_grid(field, geo, xx.clone(), yy.clone()))


def test_texture_to_unit_uses_the_dtype_range():
    assert float(twin.texture_to_unit(np.array([[255]], np.uint8))) == 1.0
    assert float(twin.texture_to_unit(np.array([[4095 * 16]], np.uint16))) == pytest.approx(65520 / 65535)


def test_twin_raster_layers_and_baked_shading():
    dem_geo = MapGeo(-50.0, 50.0, 1.0, 100, 100)
    near_geo = MapGeo(-10.0, 10.0, 0.25, 80, 80)
    products = twin.TwinProducts(
        dem_m=np.full((100, 100), 7.0, np.float32),
        dem_geo=dem_geo,
        near_texture=np.full((80, 80), 200, np.uint8),
        near_geo=near_geo,
        far_texture=np.full((100, 100), 100, np.uint8),
        far_geo=dem_geo,
    )
    stack = twin.twin_raster(products)
    assert stack.shading_baked
    x = torch.tensor([0.0, 30.0])
    y = torch.tensor([0.0, -30.0])
    np.testing.assert_allclose(stack.albedo_at(x, y).numpy(), [200 / 255, 100 / 255], rtol=1e-6)
    np.testing.assert_allclose(stack.height_at(x, y).numpy(), [7.0, 7.0])


# ----------------------------------------------------------------------------- real pair


@needs_pit
def test_real_dem_is_filled_and_smoothed():
    height, nodata, res_m = twin.read_real_dem(PIT_DEM, 119.0, smooth_sigma_m=3.0, footprint_m=514.0)
    assert res_m == pytest.approx(2.0, abs=0.01)
    assert height.shape == (257, 257) and nodata.sum() > 2000  # the pit interior was zeroed
    pit = nodata & (np.arange(257)[None, :] < 200)
    # filled: no pixel anywhere near the 0 m no-data value, the pit lies within the rim's range
    assert height.min() > 80.0 and height.max() <= 119.0
    rim = height[~nodata]
    assert np.percentile(rim, 1) - 10 < height[pit].mean() < rim.max()
    # terraces gone: the raw 8-bit DEM has many exactly flat neighbours, the smoothed one none
    import cv2

    raw = cv2.imread(str(PIT_DEM), cv2.IMREAD_UNCHANGED).astype(np.float32) * (119.0 / 255.0)
    away = ~cv2.dilate(nodata.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    pairs = away[:, 1:] & away[:, :-1]

    def flat_fraction(h):
        return float((np.abs(np.diff(h, axis=1))[pairs] < 1e-4).mean())

    assert flat_fraction(raw) > 0.5 and flat_fraction(height) < 0.05


@needs_pit
def test_twin_from_real_pair():
    r = twin.twin_from_real(PIT_DEM, 119.0, PIT_ORTHO, footprint_m=514.0)
    assert r.shading_baked
    assert r.geo.width_px == r.geo.height_px == 1024
    assert r.geo.bounds == pytest.approx((-257.0, -257.0, 257.0, 257.0))
    assert 0.0 <= float(r.albedo.min()) and float(r.albedo.max()) <= 1.0
    # the texture is the orthoimage itself, north up
    import cv2

    ortho = cv2.imread(str(PIT_ORTHO), cv2.IMREAD_UNCHANGED)
    i, j = 300, 700
    x, y = r.geo.ij_to_xy(i, j)
    a = float(r.albedo_at(torch.tensor([x]), torch.tensor([y]))[0])
    assert a == pytest.approx(ortho[i, j] / 255.0, abs=1e-5)
    # the pit is dark in the texture (its shadowed interior), and its DEM was filled
    pit_x, pit_y = -257 + 2 * 133, 257 - 2 * 86  # centre of the zeroed DEM block
    xs = torch.linspace(pit_x - 15, pit_x + 15, 31)
    pit_alb = float(r.albedo_at(xs, torch.full_like(xs, pit_y)).mean())
    assert pit_alb < 0.5 * float(r.albedo.mean())
    assert float(r.height_at(xs, torch.full_like(xs, pit_y)).min()) > 80.0


# ----------------------------------------------------------------------------- synthetic world

TINY_WORLD = REPO / "configs" / "world" / "tiny.yaml"
SPARSE = ["craters.K=0.005", "rocks.k=0.002"]  # fewer features: same code, cheaper to evaluate


@pytest.fixture(scope="module")
def synthetic_twin():
    from planet_nn.config import load_config
    from planet_nn.world.config import WorldConfig
    from planet_nn.world.orbital import render_orbital
    from planet_nn.world.terrain import World

    world = World(load_config(WorldConfig, TINY_WORLD, SPARSE))
    c = world.cfg

    def render_texture(geo):
        return render_orbital(world, geo, c.sun, c.orbital, c.seed, c.photometry, progress=False)

    x0, y0, _, _ = world.zones["val"].bounds
    near_geo = MapGeo(x0, y0 + 40.0, 0.25, 160, 160)  # 40 m square in the val zone
    products = twin.build_twin_products(
        world, near_geo, render_texture(near_geo), render_texture, far_margin_m=60.0, far_res_m=1.0
    )
    return world, products


def test_twin_from_world_products(synthetic_twin):
    world, p = synthetic_twin
    # the DEM covers the orbital map plus the far margin, on a 1 m grid inside the world
    assert p.dem_geo.res_m == 1.0
    x0, y0, x1, y1 = p.dem_geo.bounds
    nx0, ny0, nx1, ny1 = p.near_geo.bounds
    assert x0 <= nx0 - 59 and x1 >= nx1 + 59 and y0 <= ny0 - 59 and y1 >= ny1 + 59
    wx0, wy0, wx1, wy1 = world.bounds
    assert x0 >= wx0 and y0 >= wy0 and x1 <= wx1 and y1 <= wy1
    # it is what an orbital DTM resolves: the world's relief averaged over 1 m pixels
    truth = world.raster(p.dem_geo).height_m.numpy()
    err = np.abs(p.dem_m - truth)
    assert err.mean() < 0.1 and err.max() < 2.0
    assert p.dem_m.dtype == np.float32 and p.far_texture.shape == (p.far_geo.height_px, p.far_geo.width_px)


def test_twin_from_world_renders_views(synthetic_twin):
    from planet_nn.base.camera import load_rig
    from planet_nn.render.config import SurfaceRenderConfig
    from planet_nn.render.surface import render_views

    world, p = synthetic_twin
    stack = twin.twin_raster(p)
    assert stack.shading_baked and len(stack.layers) == 2
    near = stack.layers[0]
    np.testing.assert_allclose(near.albedo.numpy(), p.near_texture / 255.0, atol=1e-6)
    cx = p.near_geo.x_min_m + 20.0
    cy = p.near_geo.y_max_m - 20.0
    # the twin's ground under the rover is the DEM's
    z = float(stack.height_at(torch.tensor([cx]), torch.tensor([cy]))[0])
    i, j = p.dem_geo.xy_to_ij(cx, cy)
    assert abs(z - float(p.dem_m[int(round(i)), int(round(j))])) < 0.5
    rig = load_rig(REPO / "configs" / "rig" / "tiny.yaml")
    out = render_views(
        stack, torch.tensor([[cx, cy]]), rig, world.cfg.sun, SurfaceRenderConfig(samples=128, far_m=300.0)
    )
    img = out["image"][0]  # (4, H, W)
    assert img.shape[0] == 4 and torch.isfinite(img).all()
    assert float(img[:, 0].max()) == 0.0  # black sky above the horizon
    ground = img[:, -10:]
    assert float(ground.mean()) > 0.1 and float(ground.std()) > 0.005  # textured ground below


@needs_pit
def test_real_pair_renders_views():
    from planet_nn.base.camera import load_rig
    from planet_nn.base.sun import SunConfig
    from planet_nn.render.config import SurfaceRenderConfig
    from planet_nn.render.surface import render_views

    r = twin.twin_from_real(PIT_DEM, 119.0, PIT_ORTHO, footprint_m=514.0)
    rig = load_rig(REPO / "configs" / "rig" / "tiny.yaml")
    pos = torch.tensor([[10.0, -30.0], [-120.0, -150.0]])  # south of the pit, and far off
    out = render_views(r, pos, rig, SunConfig(), SurfaceRenderConfig(samples=128, far_m=400.0))
    img = out["image"]  # (2, 4, H, W)
    assert torch.isfinite(img).all()
    seen = ~out["sky"]
    assert float(seen[:, :, -20:].float().mean()) > 0.95  # the ground fills the bottom rows
    assert float(img[seen].mean()) > 0.2  # the ortho's brightness, shading baked in


def test_twin_from_world_defaults_to_the_worlds_orbital_camera(synthetic_twin):
    world, _ = synthetic_twin
    x0, y0, _, _ = world.zones["test"].bounds
    near_geo = MapGeo(x0, y0 + 20.0, 0.5, 40, 40)
    stack = twin.twin_from_world(world, near_geo, far_margin_m=20.0)
    assert stack.shading_baked and [layer.geo for layer in stack.layers][0] == near_geo
    far = stack.layers[1]
    assert far.geo.res_m == 1.0 and far.geo.width_px == 60
    for layer in stack.layers:
        assert 0.05 < float(layer.albedo.mean()) < 0.95  # exposed like the orbital map (mid grey)
