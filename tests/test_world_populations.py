"""Crater and rock populations reproduce their configured laws; crater morphology."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from planet_nn.world.config import CraterConfig, RockConfig
from planet_nn.world.craters import crater_profile, craters_near, generate_craters
from planet_nn.world.rocks import fit_k, fractional_area, generate_rocks, golombek_q


def fit_b(D: np.ndarray, d_min: float) -> float:
    """Maximum-likelihood slope of a power law N(>D) ~ D^-b above d_min."""
    D = D[D >= d_min]
    return len(D) / np.log(D / d_min).sum()


@pytest.mark.parametrize("b", [2.0, 3.0])
def test_crater_sfd_slope(b):
    cfg = CraterConfig(b=b, d_min_m=1.0, d_max_m=200.0)
    c = generate_craters(2.0e5, cfg, np.random.default_rng(1))
    assert len(c) > 5000
    assert abs(fit_b(c.D, 1.0) - b) / b < 0.10
    # the count matches K too: N(>1 m) = K per m^2 (up to Poisson noise and the truncation)
    assert abs(len(c) / 2.0e5 - cfg.K * (1 - 200.0**-b)) / cfg.K < 0.05
    assert np.all((c.freshness >= 0) & (c.freshness <= 1))


def test_world_crater_cells_follow_the_law():
    """The per-cell generator used by the world follows the same law."""
    cfg = CraterConfig(d_max_m=50.0)
    c = craters_near((0.0, 0.0, 400.0, 400.0), cfg, 5, 1.0, reach_radii=0.0)
    inside = (c.x >= 0) & (c.x < 400) & (c.y >= 0) & (c.y < 400)
    assert abs(fit_b(c.D[inside], 1.0) - cfg.b) / cfg.b < 0.10


def test_fresh_crater_shape():
    cfg = CraterConfig()
    D = torch.tensor(20.0)
    x = torch.tensor([0.0, 1.0, 2.0, 3.5])
    h, a = crater_profile(x, D, torch.tensor(1.0), cfg)
    assert float(h[1] - h[0]) == pytest.approx(cfg.depth_ratio_fresh * 20.0)  # rim-to-floor depth 0.2 D
    assert float(h[1]) == pytest.approx(cfg.rim_ratio * 20.0)  # raised rim 0.04 D
    assert 0 < float(h[2]) < float(h[1]) / 7  # ejecta thins ~ (r/R)^-3
    assert float(h[3]) == 0.0 and float(a[3]) == 0.0  # nothing beyond the reach
    assert float(a[1]) > 0  # fresh ejecta is bright
    hd, ad = crater_profile(x, D, torch.tensor(0.0), cfg)
    assert float(hd[1] - hd[0]) < 0.5 * float(h[1] - h[0])  # degraded craters are shallower
    assert float(ad.abs().max()) == 0.0


@pytest.mark.parametrize("k", [0.01, 0.05])
def test_rock_k_fit(k):
    cfg = RockConfig(k=k, d_min_m=0.1, d_max_m=3.0)
    rocks = generate_rocks(4.0e4, cfg, np.random.default_rng(2))
    assert len(rocks) > 1000
    assert abs(fit_k(rocks.D, 4.0e4, cfg.d_min_m, cfg.d_max_m) - k) / k < 0.10


def test_golombek_rapp_model():
    assert golombek_q(0.02) == pytest.approx(1.79 + 0.152 / 0.02)
    assert fractional_area(0.0, 0.05) == pytest.approx(0.05)
