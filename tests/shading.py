"""Test helpers: a crater height field, its shading by the orbital renderer, and NCC, to check
that an image operation (a quarter turn, a mirror) agrees with rendering the moved terrain."""

from __future__ import annotations

import numpy as np
import torch


def crater_field(seed: int = 0) -> np.ndarray:
    """(64, 64) height field of six bowl craters in an asymmetric layout, metres."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:64, 0:64].astype(np.float32)
    height = np.zeros((64, 64), np.float32)
    for cy, cx, r in rng.uniform([8, 8, 3], [56, 56, 8], size=(6, 3)):
        d = np.hypot(yy - cy, xx - cx) / r
        height += np.where(d < 1, -r * 0.3 * (1 - d**2), 0).astype(np.float32)
    return height


def shaded(height: np.ndarray, azimuth_deg: float) -> np.ndarray:
    """The orbital renderer's radiance of ``height`` (1 m pixels) under a 30 deg sun."""
    from planet_nn.base.mapgeo import MapGeo
    from planet_nn.base.photometry import PhotometryConfig
    from planet_nn.base.raster import Raster
    from planet_nn.base.sun import SunConfig
    from planet_nn.world.orbital import shade

    geo = MapGeo(
        x_min_m=0.0,
        y_max_m=float(height.shape[0]),
        res_m=1.0,
        width_px=height.shape[1],
        height_px=height.shape[0],
    )
    raster = Raster(torch.from_numpy(np.ascontiguousarray(height)), torch.full(height.shape, 0.15), geo)
    return shade(raster, SunConfig(elevation_deg=30.0, azimuth_deg=azimuth_deg), PhotometryConfig()).numpy()


def ncc(a: np.ndarray, b: np.ndarray) -> float:
    """Normalised cross-correlation of two images of one shape."""
    a, b = a - a.mean(), b - b.mean()
    return float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum()))
