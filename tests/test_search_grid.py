"""Candidate grid: counts of the thesis, orientation, window crops and bad input."""

import numpy as np
import pytest

from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import InputError
from planet_nn.search.grid import centred_region, crop_windows, make_grid
from planet_nn.search.torch_index import to_model_input


def test_thesis_counts():
    zone = MapGeo(x_min_m=0.0, y_max_m=1050.0, res_m=0.5, width_px=2100, height_px=2100)
    assert len(make_grid(zone, 50.0, 5.0)) == 40_401  # 1.05 km zone at 5 m
    sub = make_grid(zone, 50.0, 5.0, centred_region(zone, 300.0))
    assert sub.shape == (51, 51) and len(sub) == 2_601  # 300 m sub-region
    assert len(make_grid(zone, 50.0, 12.5, centred_region(zone, 300.0))) == 21 * 21


def test_row_major_north_to_south_and_inside_region():
    geo = MapGeo(x_min_m=100.0, y_max_m=500.0, res_m=1.0, width_px=120, height_px=90)
    g = make_grid(geo, 50.0, 10.0)
    xy = g.xy_m
    assert g.shape == (5, 8)
    assert xy[0].tolist() == [125.0, 475.0]  # north-west corner first
    assert xy[1, 0] > xy[0, 0] and xy[g.shape[1], 1] < xy[0, 1]  # east along a row, south down
    x0, y0, x1, y1 = g.region
    assert x0 >= geo.x_min_m and x1 <= geo.x_max_m and y0 >= geo.y_min_m and y1 <= geo.y_max_m


def test_crops_match_mapgeo_crop_and_model_input():
    geo = MapGeo(x_min_m=0.0, y_max_m=80.0, res_m=0.5, width_px=160, height_px=160)
    image = np.random.default_rng(0).integers(0, 255, (160, 160), dtype=np.uint8)
    g = make_grid(geo, 50.0, 7.5)
    idx = np.array([0, 3, len(g) - 1])
    crops = crop_windows(image, g, idx)
    for k, c in zip(idx, crops, strict=True):
        assert np.array_equal(c, geo.crop(image, *g.xy_m[k], 50.0))
    t = to_model_input(crops, 32)
    assert t.shape == (3, 1, 32, 32) and float(t.max()) <= 1.0 and t.dtype.is_floating_point


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"step_m": 0.0}, "step"),
        ({"step_m": -5.0}, "step"),
        ({"window_m": 200.0}, "smaller than one"),
        ({"region": (-500.0, -500.0, -400.0, -400.0)}, "outside the map"),
        ({"region": (10.0, 10.0, 150.0, 60.0)}, "outside the map"),
        ({"region": (10.0, 10.0, 40.0, 40.0)}, "smaller than one"),
    ],
)
def test_bad_input(kwargs, message):
    geo = MapGeo(x_min_m=0.0, y_max_m=100.0, res_m=1.0, width_px=100, height_px=100)
    args = {"window_m": 50.0, "step_m": 5.0, **kwargs}
    with pytest.raises(InputError, match=message):
        make_grid(geo, **args)
