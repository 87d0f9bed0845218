"""Photometry on analytic cases: plane brightness laws, normals, cast-shadow lengths."""

from __future__ import annotations

import math

import pytest
import torch

from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.photometry import (
    PhotometryConfig,
    cast_shadow,
    lunar_lambert,
    mcewen_L,
    reflectance,
    shadow_anchor,
    surface_normals,
)
from planet_nn.base.raster import Raster
from planet_nn.base.sun import SunConfig
from planet_nn.world.orbital import shade


class TestLunarLambert:
    def test_limits(self):
        ci = torch.linspace(0.05, 1.0, 20)
        ce = torch.linspace(1.0, 0.2, 20)
        assert torch.allclose(lunar_lambert(ci, ce, 0.5, L=0.0), ci)
        assert torch.allclose(lunar_lambert(ci, ce, 0.5, L=1.0), 2 * ci / (ci + ce))
        mix = lunar_lambert(ci, ce, 0.5, L=0.3)
        assert torch.allclose(mix, 0.3 * 2 * ci / (ci + ce) + 0.7 * ci)

    def test_dark_where_unlit(self):
        r = lunar_lambert(torch.tensor([-0.5, 0.0, 0.5]), torch.tensor([1.0, 1.0, 1.0]), 1.0)
        assert r[0] == 0 and r[1] == 0 and r[2] > 0

    def test_mcewen_polynomial(self):
        assert float(mcewen_L(0.0)) == pytest.approx(1.0)
        g = 60.0
        expect = 1 - 0.019 * g + 2.42e-4 * g**2 - 1.46e-6 * g**3
        assert float(mcewen_L(math.radians(g))) == pytest.approx(expect, rel=1e-5)
        assert float(mcewen_L(math.radians(150))) == 0.0  # clamped, never negative

    def test_config_laws(self):
        ci, ce = torch.tensor([0.6]), torch.tensor([0.9])
        assert torch.allclose(reflectance(ci, ce, 0.3, PhotometryConfig(law="lambert")), ci)
        assert torch.allclose(
            reflectance(ci, ce, 0.3, PhotometryConfig(law="lommel_seeliger")), 2 * ci / (ci + ce)
        )
        ll = reflectance(ci, ce, 0.3, PhotometryConfig())
        assert torch.allclose(ll, lunar_lambert(ci, ce, 0.3))


def plane(a: float, b: float, n: int = 32, res: float = 0.5) -> torch.Tensor:
    """z = a x + b y on a north-up grid."""
    j = torch.arange(n, dtype=torch.float32)[None, :]
    i = torch.arange(n, dtype=torch.float32)[:, None]
    x, y = (j + 0.5) * res, -(i + 0.5) * res
    return a * x + b * y


def test_normals_of_a_tilted_plane():
    n = surface_normals(plane(0.3, -0.2), 0.5)
    expect = torch.tensor([-0.3, 0.2, 1.0]) / math.sqrt(0.09 + 0.04 + 1)
    assert n.shape == (3, 32, 32)
    assert torch.allclose(n, expect[:, None, None].expand_as(n), atol=1e-5)


@pytest.mark.parametrize("law", ["lambert", "lommel_seeliger", "lunar_lambert"])
def test_plane_brightness_follows_law(law):
    sun = SunConfig(elevation_deg=40.0, azimuth_deg=120.0)
    h = plane(0.2, 0.1)
    geo = MapGeo(0.0, 0.0, 0.5, 32, 32)
    r = Raster(h, torch.full_like(h, 0.2), geo)
    img = shade(r, sun, PhotometryConfig(law=law))[1:-1, 1:-1]  # shadows near the edge are approximate
    nrm = torch.tensor([-0.2, -0.1, 1.0]) / math.sqrt(1.05)
    s = torch.tensor(sun.direction())
    ci, ce = float(nrm @ s), float(nrm[2])
    g = math.pi / 2 - math.radians(40.0)
    L = {"lambert": 0.0, "lommel_seeliger": 1.0, "lunar_lambert": float(mcewen_L(g))}[law]
    expect = 0.2 * (L * 2 * ci / (ci + ce) + (1 - L) * ci)
    assert torch.allclose(img, torch.full_like(img, expect), rtol=1e-4)


def test_flat_ground_is_lit():
    lit = cast_shadow(torch.zeros(40, 50), 0.25, SunConfig(10.0, 33.0))
    assert torch.all(lit > 0.999)


@pytest.mark.parametrize("az", [250.0, 270.0, 240.0, 300.0, 225.0, 200.0])
@pytest.mark.parametrize("el", [15.0, 30.0, 60.0])
def test_step_shadow_length(az, el):
    """A vertical step of height h casts a shadow of h / tan(el) (along the sun) within a pixel."""
    res, h = 0.25, 5.0
    height = torch.zeros(160, 240)
    height[:, :60] = h  # cliff at the east edge of column 59, high ground to the west
    sun = SunConfig(el, az)  # light from the west half: the shadow falls east of the cliff
    lit = cast_shadow(height, res, sun)
    across = h / math.tan(math.radians(el)) * abs(math.sin(math.radians(az)))  # extent east
    measured = (1.0 - lit[60:100, 60:]).sum(dim=1).mean().item() * res
    assert abs(measured - across) <= res
    assert torch.all(lit[:, :60] > 0.99)  # the high ground itself is lit


def test_shadow_of_a_step_facing_north_south():
    res, h, el = 0.2, 3.0, 30.0
    height = torch.zeros(200, 60)
    height[100:, :] = h  # high ground to the south
    lit = cast_shadow(height, res, SunConfig(el, 180.0))  # sun in the south
    measured = (1.0 - lit[:100, 20:40]).sum(dim=0).mean().item() * res
    assert abs(measured - h / math.tan(math.radians(el))) <= res


def test_batched_shadow_equals_single():
    g = torch.Generator().manual_seed(0)
    hs = torch.randn(3, 40, 40, generator=g).cumsum(1)
    sun = SunConfig(25.0, 70.0)
    batched = cast_shadow(hs, 0.5, sun)
    for k in range(3):
        assert torch.allclose(batched[k], cast_shadow(hs[k], 0.5, sun))


@pytest.mark.parametrize("az", [90.0, 135.0, 200.0])
def test_shading_in_bands_equals_one_pass(monkeypatch, az):
    """Normals and cast shadows computed in bands of rows: the bytes of one pass."""
    from planet_nn.base import photometry

    g = torch.Generator().manual_seed(4)
    h = torch.cumsum(torch.randn(61, 47, generator=g), 0) * 0.2 + torch.randn(61, 47, generator=g) * 0.1
    sun = SunConfig(elevation_deg=20.0, azimuth_deg=az)
    anchor = shadow_anchor(80, 60, sun)
    one = (surface_normals(h, 0.5), cast_shadow(h, 0.5, sun), cast_shadow(h, 0.5, sun, anchor=anchor))
    monkeypatch.setattr(photometry, "_BAND_ELEMENTS", 100)  # a band of 1-2 rows
    banded = (surface_normals(h, 0.5), cast_shadow(h, 0.5, sun), cast_shadow(h, 0.5, sun, anchor=anchor))
    for a, b in zip(one, banded, strict=True):
        assert torch.equal(a, b)
    assert 0.05 < float(one[1].mean()) < 0.95  # some shadow, some light
