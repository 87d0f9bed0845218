"""Crater and rock stamping: the fast paths give the bytes of the plain formulas."""

from __future__ import annotations

import numpy as np
import torch

from planet_nn.base.mapgeo import MapGeo
from planet_nn.world.config import CraterConfig
from planet_nn.world.craters import ProfileTable
from planet_nn.world.terrain import _stamp


def _table_reference(table: ProfileTable, xn, D, f):
    """The lookup as first written: two indexings of the (n + 3, 3) table and one lerp."""
    t = (xn * table.scale).clamp(max=table.n + 0.5)
    i = t.to(torch.int64)
    v = torch.lerp(table.table[i], table.table[i + 1], (t - i)[..., None])
    return D * (v[..., 0] + f * v[..., 1]), (table.cfg.ejecta_albedo * f**3) * v[..., 2]


def test_profile_table_equals_two_lookups_exactly():
    table = ProfileTable(CraterConfig())
    g = torch.Generator().manual_seed(0)
    # odd sizes (vector tails), radii past the reach, and exact table nodes
    xn = torch.cat([torch.rand(37, 13, 11, generator=g).reshape(-1) * 3.5, torch.linspace(0, 2.5, 4097)])
    xn = xn[: 37 * 13 * 11].reshape(37, 13, 11)
    D = torch.rand(37, 1, 1, generator=g) * 20
    f = torch.rand(37, 1, 1, generator=g)
    h, a = table(xn, D, f)
    h_ref, a_ref = _table_reference(table, xn, D, f)
    assert h.shape == xn.shape and a.shape == xn.shape
    assert torch.equal(h, h_ref) and torch.equal(a, a_ref)
    assert float(h.abs().max()) > 0  # craters do something


def _stamp_reference(height, bright, geo, cx, cy, reach_m, profile, radius_m):
    """Every feature one by one on its clipped patch: the plain meaning of ``_stamp``."""
    res, H, W = geo.res_m, geo.height_px, geo.width_px
    for k in range(len(cx)):
        hp = int(np.ceil(reach_m[k] / res)) + 1
        ic = int(np.floor((geo.y_max_m - cy[k]) / res))
        jc = int(np.floor((cx[k] - geo.x_min_m) / res))
        ii = torch.arange(ic - hp, ic + hp + 1)[:, None]
        jj = torch.arange(jc - hp, jc + hp + 1)[None, :]
        dx = ((geo.x_min_m + (jj.double() + 0.5) * res - cx[k]).float()) / float(radius_m[k])
        dy = ((geo.y_max_m - (ii.double() + 0.5) * res - cy[k]).float()) / float(radius_m[k])
        xn = torch.sqrt(dx * dx + dy * dy)[None]
        dh, da = profile(xn, torch.tensor([k]))
        valid = (ii >= 0) & (ii < H) & (jj >= 0) & (jj < W)
        height[ii.expand_as(valid)[valid], jj.expand_as(valid)[valid]] += dh[0][valid]
        bright[ii.expand_as(valid)[valid], jj.expand_as(valid)[valid]] += da[0][valid]


def test_stamp_out_of_window_pixels_are_dropped_and_the_rest_added():
    """Small features, many across the window's edges: each pixel gets its features' sum."""
    geo = MapGeo(x_min_m=0.0, y_max_m=20.0, res_m=0.25, width_px=80, height_px=72)
    rng = np.random.default_rng(3)
    n = 300
    cx, cy = rng.uniform(-3, 23, n), rng.uniform(-3, 23, n)  # many straddle the edges
    radius = rng.uniform(0.3, 2.0, n)
    table = ProfileTable(CraterConfig())
    reach = radius * table.cfg.ejecta_extent  # the profile is zero beyond it
    D = torch.from_numpy(2 * radius).float()
    fresh = torch.from_numpy(rng.uniform(0, 1, n)).float()

    def profile(xn, idx):
        return table(xn, D[idx][:, None, None], fresh[idx][:, None, None])

    base = torch.from_numpy(rng.normal(size=(72, 80))).float()
    h, b = base.clone(), torch.zeros(72, 80)
    _stamp(h, b, geo, cx, cy, reach, profile, radius)
    h_ref, b_ref = base.clone(), torch.zeros(72, 80)
    _stamp_reference(h_ref, b_ref, geo, cx, cy, reach, profile, radius)
    # the batched path adds in another order and casts offsets before dividing: float rounding
    assert torch.allclose(h, h_ref, atol=1e-5) and torch.allclose(b, b_ref, atol=1e-5)
    assert float((h - base).abs().max()) > 0.05 and float(b.abs().max()) > 0
    # the spare element never leaks into the window: a feature wholly outside changes nothing
    h2, b2 = base.clone(), torch.zeros(72, 80)
    _stamp(h2, b2, geo, np.array([-10.0]), np.array([5.0]), np.array([1.0]), profile, np.array([0.8]))
    assert torch.equal(h2, base) and torch.equal(b2, torch.zeros(72, 80))
