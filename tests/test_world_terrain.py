"""The World: determinism, seamless windows, bounds errors, rover layers."""

from __future__ import annotations

import pytest
import torch

from planet_nn.base.mapgeo import MapGeo
from planet_nn.config import load_config
from planet_nn.errors import InputError
from planet_nn.world.config import WorldConfig
from planet_nn.world.noise import value_noise, value_noise_grid
from planet_nn.world.terrain import World


def tiny(*overrides: str) -> WorldConfig:
    return load_config(WorldConfig, "configs/world/tiny.yaml", ["craters.d_max_m=40", *overrides])


GEO = MapGeo(x_min_m=150.0, y_max_m=250.0, res_m=0.25, width_px=160, height_px=120)


def test_same_seed_same_bytes_other_seed_differs():
    a = World(tiny()).raster(GEO)
    b = World(tiny()).raster(GEO)
    c = World(tiny("seed=1")).raster(GEO)
    assert a.height_m.numpy().tobytes() == b.height_m.numpy().tobytes()
    assert a.albedo.numpy().tobytes() == b.albedo.numpy().tobytes()
    assert not torch.equal(a.height_m, c.height_m)


def test_window_does_not_change_values():
    w = World(tiny())
    big = w.raster(GEO)
    sub = w.raster(GEO.sub(17, 33, 50, 70))
    assert torch.allclose(sub.height_m, big.height_m[17:67, 33:103], atol=1e-5)
    assert torch.allclose(sub.albedo, big.albedo[17:67, 33:103], atol=1e-6)


def test_tiled_raster_equals_one_piece():
    one = World(tiny()).raster(GEO)
    tiled = World(tiny("tile_px=64")).raster(GEO)
    assert torch.allclose(one.height_m, tiled.height_m, atol=1e-5)


def test_terrain_has_craters_and_plausible_values():
    r = World(tiny()).raster(MapGeo(100.0, 300.0, 0.5, 200, 200))
    h = r.height_m
    assert torch.isfinite(h).all()
    assert 1.0 < float(h.max() - h.min()) < 60.0
    assert 0.0 < float(r.albedo.min()) and float(r.albedo.max()) <= 1.0


def test_outside_window_is_an_error():
    w = World(tiny())
    with pytest.raises(InputError, match="leaves the world"):
        w.raster(MapGeo(x_min_m=600.0, y_max_m=100.0, res_m=0.5, width_px=200, height_px=10))
    with pytest.raises(InputError, match="outside the world"):
        w.rover_terrain(-1.0, 100.0)


def test_grid_noise_equals_pointwise():
    xs = torch.linspace(3.1, 80.0, 37, dtype=torch.float64)
    ys = torch.linspace(-5.0, 40.0, 23, dtype=torch.float64)
    grid = value_noise_grid(xs, ys, 7.5, 3, 9)
    pts = value_noise(xs[None, :].expand(23, -1), ys[:, None].expand(-1, 37), 7.5, 3, 9)
    assert torch.allclose(grid, pts, atol=1e-6)
    assert grid.abs().max() <= 1.0 and grid.std() > 0.1


def test_rover_terrain_layers():
    w = World(tiny("rover.near_half_m=6", "rover.far_half_m=60", "rover.tile_m=4"))
    stack = w.rover_terrain(200.0, 200.0)
    near, far = stack.layers
    assert near.geo.res_m <= 0.05 and far.geo.res_m == 0.5
    x0, y0, x1, y1 = near.geo.bounds
    assert x0 <= 194 and x1 >= 206 and y0 <= 194 and y1 >= 206
    again = w.rover_terrain(200.0, 200.0)  # from the tile cache
    assert torch.equal(again.layers[0].height_m, near.height_m)
    # the near layer agrees with a raster of the same pixels evaluated directly
    direct = World(w.cfg).raster(near.geo)
    assert torch.allclose(direct.height_m, near.height_m, atol=1e-5)
    # the near field holds detail (micro-relief, small rocks) the orbital grid lacks
    coarse = w.raster(MapGeo(x0, y1, 0.25, 48, 48)).height_m
    up = torch.nn.functional.interpolate(coarse[None, None], scale_factor=5, mode="bilinear")[0, 0]
    fine = near.height_m[:240, :240]
    assert float((fine - up).std()) > 0.005
    # clamped to the world at the edge
    edge = w.rover_terrain(2.0, 638.0)
    assert edge.layers[1].geo.x_min_m == 0.0 and edge.layers[1].geo.y_max_m == 640.0


def test_prefetch_fills_the_cache():
    w = World(tiny("rover.near_half_m=4", "rover.far_half_m=40", "rover.tile_m=4"))
    n = w.prefetch_rover_tiles((300.0, 300.0, 304.0, 304.0), progress=False)
    near_keys = {k for k in w._tiles if k[0] == w.cfg.rover.near_res_m}
    assert n == len(near_keys) >= 4
    w.rover_terrain(302.0, 302.0)
    assert {k for k in w._tiles if k[0] == w.cfg.rover.near_res_m} == near_keys  # no new near tile
