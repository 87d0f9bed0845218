"""Zones: disjoint, inside the margin, sampling stays inside; thesis defaults."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planet_nn.config import load_config
from planet_nn.errors import ConfigError, InputError
from planet_nn.world.config import WorldConfig
from planet_nn.world.zones import make_zones


@pytest.mark.parametrize("path", ["configs/world/tiny.yaml", "configs/world/thesis.yaml"])
def test_zones_disjoint_inside_margin(path):
    cfg = load_config(WorldConfig, path)
    zones = make_zones(cfg.zones)
    assert set(zones) == {"train", "val", "test"}
    for a, b in itertools.combinations(zones.values(), 2):
        assert not a.overlaps(b)
    m = cfg.zones.margin_m
    for z in zones.values():
        x0, y0, x1, y1 = z.bounds
        assert x0 >= m and y0 >= m and x1 <= cfg.size_m - m and y1 <= cfg.size_m - m


def test_thesis_zone_sizes():
    cfg = load_config(WorldConfig, "configs/world/thesis.yaml")
    z = make_zones(cfg.zones)
    assert cfg.size_m == 8000.0
    assert (z["train"].size_m, z["val"].size_m, z["test"].size_m) == (2050.0, 1050.0, 1050.0)


def test_sample_positions_stay_inside():
    z = make_zones(WorldConfig().zones)["val"]
    p = z.sample_positions(500, np.random.default_rng(0), margin_m=25.0)
    assert np.all(z.contains(p[:, 0], p[:, 1]))
    x0, y0, x1, y1 = z.bounds
    assert p[:, 0].min() >= x0 + 25 and p[:, 1].max() <= y1 - 25
    with pytest.raises(InputError):
        z.sample_positions(1, np.random.default_rng(0), margin_m=z.size_m)


def test_zones_that_do_not_fit_are_refused():
    with pytest.raises(ConfigError, match="zones need a world"):
        load_config(WorldConfig, "configs/world/tiny.yaml", ["size_m=300"])
