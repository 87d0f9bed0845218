"""Orbital rendering: determinism, seamless tiles, bit depths, sidecars."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.sun import SunConfig
from planet_nn.config import load_config
from planet_nn.errors import InputError
from planet_nn.world.config import WorldConfig
from planet_nn.world.orbital import read_orbital, render_orbital, write_orbital
from planet_nn.world.terrain import World

GEO = MapGeo(x_min_m=200.0, y_max_m=300.0, res_m=0.5, width_px=140, height_px=120)


@pytest.fixture(scope="module")
def world():
    return World(load_config(WorldConfig, "configs/world/tiny.yaml", ["craters.d_max_m=40"]))


def render(world, seed=0, **sensor):
    s = dataclasses.replace(world.cfg.orbital, res_m=GEO.res_m, **sensor)
    return render_orbital(world, GEO, world.cfg.sun, s, seed, world.cfg.photometry, progress=False)


def test_deterministic_and_seeded(world):
    a, b, c = render(world), render(world), render(world, seed=1)
    assert a.dtype == np.uint8 and a.shape == (120, 140)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, c)
    assert 60 < a.mean() < 160 and a.std() > 10


@pytest.mark.parametrize("azimuth_deg", [90.0, 135.0, 200.0])
def test_tiles_agree_with_the_whole_map(world, azimuth_deg, tmp_path):
    """A map rendered in 64 px tiles (6 tiles, each with its halo), or tile by tile as the
    world build does (one call per tile, ``frame`` the whole map), equals the map rendered in
    one piece to one grey level on at most 0.1% of the pixels, for suns on and off the grid
    axes: every tile samples its cast shadows on the whole map's lattice. Written into a
    memory-mapped ``out``, the bytes are those of the in-memory render."""
    sun = SunConfig(25.0, azimuth_deg)
    s = dataclasses.replace(world.cfg.orbital, res_m=GEO.res_m, noise_sigma=0.0)
    one = render_orbital(world, GEO, sun, s, 0, world.cfg.photometry, progress=False)
    small = dataclasses.replace(s, tile_px=64)
    tiled = render_orbital(world, GEO, sun, small, 0, world.cfg.photometry, progress=False)
    by_call = np.zeros_like(one)
    for i in range(0, GEO.height_px, 64):
        for j in range(0, GEO.width_px, 64):
            sub = GEO.sub(i, j, min(64, GEO.height_px - i), min(64, GEO.width_px - j))
            part = render_orbital(world, sub, sun, s, 0, world.cfg.photometry, progress=False, frame=GEO)
            by_call[i : i + sub.height_px, j : j + sub.width_px] = part
    for other in (tiled, by_call):
        diff = np.abs(one.astype(int) - other.astype(int))
        assert diff.max() <= 1 and (diff > 0).mean() <= 1e-3
    mm = np.lib.format.open_memmap(tmp_path / "map.npy", mode="w+", dtype=np.uint8, shape=one.shape)
    got = render_orbital(world, GEO, sun, small, 0, world.cfg.photometry, progress=False, out=mm)
    assert got is mm and np.asarray(mm).tobytes() == tiled.tobytes()


def test_twelve_bits(world):
    img = render(world, bits=12)
    assert img.dtype == np.uint16 and img.max() <= 4095 and img.max() > 255


def test_shadows_face_the_sun(world):
    """Lower sun: more dark pixels; craters' sunward walls go black."""
    s = dataclasses.replace(world.cfg.orbital, res_m=GEO.res_m, noise_sigma=0.0)
    high = render_orbital(world, GEO, SunConfig(60.0, 90.0), s, 0, world.cfg.photometry, progress=False)
    low = render_orbital(world, GEO, SunConfig(10.0, 90.0), s, 0, world.cfg.photometry, progress=False)
    assert (low < 10).mean() > (high < 10).mean() + 0.02


def test_write_read_sidecar(world, tmp_path):
    img = render(world)
    path = write_orbital(tmp_path / "map.png", img, GEO, {"seed": 0, "sun": {"elevation_deg": 30.0}})
    back, geo = read_orbital(path)
    assert np.array_equal(back, img) and geo == GEO


def test_outside_world(world):
    bad = MapGeo(x_min_m=-10.0, y_max_m=300.0, res_m=0.5, width_px=50, height_px=50)
    with pytest.raises(InputError):
        render_orbital(world, bad, world.cfg.sun, world.cfg.orbital, 0, world.cfg.photometry)
