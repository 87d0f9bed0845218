"""A world on a real DTM + orthoimage (planet_nn/world/dtm.py), on a small crop of the real
LROC NAC Tranquillitatis pit pair; skipped when ../shared/realdata is absent."""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml
from realdata import PIT_DEM, PIT_ORTHO, REPO, needs_pit

from planet_nn.base.mapgeo import MapGeo
from planet_nn.config import config_hash, load_config, to_dict
from planet_nn.world.config import WorldConfig

# DTM rows / columns of the crop: 96 px = 192 m west of the pit, its western third in the
# crop's east: the pit (no-data) and the mare, with the centre (the zone) on the mare
ROW0, COL0, SIDE = 40, 30, 96
FOOT_M = 2.0 * SIDE


def test_a_procedural_world_config_has_no_terrain_key():
    # the key was added later: existing worlds keep their config.yaml and hash
    cfg = load_config(WorldConfig, REPO / "configs/world/tiny.yaml")
    assert "terrain" not in to_dict(cfg)
    assert config_hash(cfg) == config_hash(load_config(WorldConfig, REPO / "configs/world/tiny.yaml"))


@pytest.fixture(scope="module")
def crop_world_yaml(tmp_path_factory) -> Path:
    """A world YAML on a 192 m crop of the real DTM and its orthoimage (the same 128 m)."""
    d = tmp_path_factory.mktemp("pit_crop")
    dem = cv2.imread(str(PIT_DEM), cv2.IMREAD_UNCHANGED)[ROW0 : ROW0 + SIDE, COL0 : COL0 + SIDE]
    ortho = cv2.imread(str(PIT_ORTHO), cv2.IMREAD_UNCHANGED)
    ortho = ortho[4 * ROW0 : 4 * (ROW0 + SIDE), 4 * COL0 : 4 * (COL0 + SIDE)]
    cv2.imwrite(str(d / "dem.png"), dem)
    cv2.imwrite(str(d / "ortho.png"), ortho)
    real = yaml.safe_load((REPO / "configs/world/real_tranquillitatis_pit.yaml").read_text())
    real["size_m"] = FOOT_M
    real["terrain"].update(
        dem=str(d / "dem.png"), ortho=str(d / "ortho.png"), footprint_m=FOOT_M, test_zone_m=24.0
    )
    real["rover"] = {"near_half_m": 10.0, "far_half_m": 60.0}
    (d / "world.yaml").write_text(yaml.safe_dump(real))
    return d / "world.yaml"


@pytest.fixture(scope="module")
def crop_world(crop_world_yaml):
    from planet_nn.world.source import make_world

    return make_world(load_config(WorldConfig, crop_world_yaml))


@needs_pit
def test_heights_keep_the_dtm_range_and_the_pit_is_a_masked_hole(crop_world):
    w = crop_world
    raw = cv2.imread(str(PIT_DEM), cv2.IMREAD_UNCHANGED)[ROW0 : ROW0 + SIDE, COL0 : COL0 + SIDE]
    assert w.products.nodata.sum() > 200 and (w.products.nodata == (raw == 0)).all()
    r = w.raster(MapGeo(0.0, FOOT_M, 0.5, 4 * SIDE, 4 * SIDE))
    h = r.height_m.numpy()
    assert np.isfinite(h).all() and np.isfinite(r.albedo.numpy()).all()
    detail = 0.5  # what the sub-DTM detail (micro-relief, craters <= 2 m, rocks <= 1.5 m) can add or cut
    valid = raw[raw > 0] * (119.0 / 255.0)
    hole = np.kron(raw == 0, np.ones((4, 4), bool))  # the DTM's no-data on the 0.5 m grid
    ring = cv2.dilate(hole.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    assert valid.min() - detail <= h[~ring].min() and h[~ring].max() <= valid.max() + detail
    # the pit floor stays at the DTM's no-data height (0 m), 80+ m below the mare, no ringing
    inner = cv2.erode(hole.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    assert np.abs(h[inner]).max() < detail and h.min() > -detail
    # the 8-bit terraces (0.47 m steps) are gone: many distinct heights on the mare
    assert np.unique(np.round(w.products.height_m[raw > 0], 3)).size > 1000
    # no rover in the pit or within keep_out_m of it; the mare far from it is free
    ii, jj = np.nonzero(raw == 0)
    x, y = w.products.dem_geo.ij_to_xy(ii.mean(), jj.mean())
    assert w.keep_out(float(x), float(y))
    far = np.unravel_index(np.argmax(w._keep_out_px), raw.shape)
    assert not w.keep_out(*map(float, w.products.dem_geo.ij_to_xy(*far)))


@needs_pit
def test_sub_dtm_detail_appears_only_on_fine_grids(crop_world):
    w = crop_world
    geo2 = w.products.dem_geo  # the DTM's own 2 m grid: nothing the world config adds is that big
    h2 = w.raster(geo2).height_m.numpy()
    np.testing.assert_allclose(h2, w.products.height_m, atol=1e-3)  # 1 mm: float32 bicubic at 115 m
    fine = MapGeo(60.0, 40.0, 0.05, 200, 200)  # 10 m of mare at the rover's near-field pixel
    hf = w.raster(fine).height_m.numpy()
    jj, ii = np.meshgrid(np.arange(200), np.arange(200))
    xs, ys = fine.ij_to_xy(ii, jj)
    from planet_nn.world.dtm import sample_clamped_bicubic

    base = sample_clamped_bicubic(
        torch.from_numpy(w.products.height_m),
        geo2,
        torch.tensor(xs[0], dtype=torch.float64),
        torch.tensor(ys[:, 0], dtype=torch.float64),
    ).numpy()
    added = hf - base
    assert 0.005 < added.std() < 0.5 and np.abs(added).max() < 1.0  # texture, centimetres to decimetres
    assert not (w.products.nodata.any() and np.isnan(added).any())


@needs_pit
def test_the_orbital_map_is_the_orthoimage(crop_world):
    from planet_nn.base.photometry import PhotometryConfig
    from planet_nn.base.sun import SunConfig
    from planet_nn.world.config import SensorConfig
    from planet_nn.world.orbital import render_orbital

    w = crop_world
    own = w.products.ortho_geo
    img = render_orbital(w, own, SunConfig(), SensorConfig(), 0, PhotometryConfig())
    np.testing.assert_array_equal(img, w.products.ortho)  # on its own grid: the same bytes
    sub = MapGeo(20.0, 100.0, 0.25, 160, 160)  # x 20-60, y 60-100 m upsampled: same brightness
    up = render_orbital(w, sub, SunConfig(), SensorConfig(), 0, PhotometryConfig())
    same_area = w.products.ortho[184:264, 40:120].astype(np.float64)  # rows from y 100 m, cols from x 20 m
    assert up.dtype == np.uint8 and up.shape == (160, 160)
    assert abs(float(up.mean()) - float(same_area.mean())) < 1.0


@needs_pit
@pytest.mark.slow
def test_generate_renders_finite_views_on_the_real_terrain_deterministically(crop_world_yaml, tmp_path):
    data = yaml.safe_load((REPO / "configs/data/real_tranquillitatis_pit.yaml").read_text())
    data.update(world=str(crop_world_yaml), zones={"test": 3}, shard_size=3, location_margin_m=2.0)
    data["image_px"] = 64
    data["rover_blocks"] = {"side_m": 10.0, "shadow_cap_m": 10.0}
    cfg_path = tmp_path / "data.yaml"
    cfg_path.write_text(yaml.safe_dump(data))
    from planet_nn.config import load_config as load
    from planet_nn.data.config import DataConfig
    from planet_nn.data.generate import generate

    cfg = load(DataConfig, cfg_path)
    digests = []
    for name in ("a", "b"):
        generate(cfg, tmp_path / name, workers=1, progress=False)
        shard = tmp_path / name / "test" / "shard_00000.npz"
        digests.append(hashlib.sha256(shard.read_bytes()).hexdigest())
    assert digests[0] == digests[1]  # same config, same bytes
    z = np.load(tmp_path / "a" / "test" / "shard_00000.npz")
    manifest = yaml.safe_load((tmp_path / "a" / "manifest.json").read_text())
    assert manifest["eval_only"] is True
    for key in ("views", "topdown", "orbital", "twin_views"):
        a = z[key].astype(np.float32)
        assert a.std() > 2.0, f"{key} is (nearly) constant"
        assert all(a[i].std() > 1.0 for i in range(len(a))), key
    world = load_config(WorldConfig, crop_world_yaml)
    from planet_nn.world.source import make_world

    w = make_world(world)
    assert not any(w.keep_out(x, y) for x, y in z["xy_m"])  # no rover in or by the pit
    assert (z["z_m"] > 80.0).all() and (z["z_m"] < 120.0).all()  # on the mare, within the DTM's range


@needs_pit
def test_ortho_albedo_carries_the_orthoimage_into_the_rover_world(crop_world_yaml, crop_world):
    """``terrain.albedo: ortho``: the rover world's albedo follows the orthoimage (its
    brightness over the DTM's shading), where the procedural one does not; the heights are
    the same, and the key stays out of a config that leaves it at its default."""
    from planet_nn.world.dtm import ORTHO_ALBEDO_RANGE
    from planet_nn.world.orbital import shade
    from planet_nn.world.source import make_world

    cfg = load_config(WorldConfig, crop_world_yaml, ["terrain.albedo=ortho"])
    textured = make_world(cfg)
    geo = textured.products.ortho_geo  # the orthoimage's own 0.5 m grid
    mine, plain = textured.raster(geo), crop_world.raster(geo)
    np.testing.assert_array_equal(mine.height_m.numpy(), plain.height_m.numpy())  # only the albedo moves
    ortho = textured.products.ortho.astype(np.float64)
    hole = np.kron(textured.products.nodata, np.ones((4, 4), bool))
    away = ~cv2.dilate(hole.astype(np.uint8), np.ones((41, 41), np.uint8)).astype(bool)  # 10 m from the pit

    def seen_from_above(raster):  # the world under the orthoimage's (fitted) sun, nadir
        return shade(raster, cfg.sun, cfg.photometry).numpy().astype(np.float64)[away]

    def corr(a):
        return float(np.corrcoef(a, ortho[away])[0, 1])

    with_texture, without = corr(seen_from_above(mine)), corr(seen_from_above(plain))
    assert with_texture > 0.45 and with_texture > without + 0.5, (with_texture, without)  # 0.57, -0.27
    rel = textured._ortho_albedo.numpy()
    assert ORTHO_ALBEDO_RANGE[0] <= rel.min() and rel.max() <= ORTHO_ALBEDO_RANGE[1]
    assert np.all(rel[hole] == 1.0) and abs(float(np.median(rel[away])) - 1.0) < 0.05
    real = load_config(WorldConfig, REPO / "configs/world/real_tranquillitatis_pit.yaml")
    assert "albedo" not in to_dict(real)["terrain"] and to_dict(cfg)["terrain"]["albedo"] == "ortho"
    assert (
        to_dict(load_config(WorldConfig, REPO / "configs/world/real_tranquillitatis_pit_ortho_albedo.yaml"))[
            "terrain"
        ]["albedo"]
        == "ortho"
    )
