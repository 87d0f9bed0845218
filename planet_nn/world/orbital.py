"""Orbital imagery: an orthographic nadir image of the world under a distant sun.

Shading is the chosen photometric law (lunar-Lambert by default) times the albedo, times the
cast-shadow factor; then a sensor model: Gaussian point-spread blur, Gaussian noise and
quantisation to 8 or 12 bits. Large maps render in tiles; each tile is computed with a halo
wide enough for the longest shadow and the blur, so tiles agree at the seams.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.photometry import (
    PhotometryConfig,
    cast_shadow,
    reflectance,
    shadow_anchor,
    surface_normals,
)
from planet_nn.base.raster import Raster
from planet_nn.base.sun import SunConfig
from planet_nn.fileio import save_image_atomic
from planet_nn.world.config import SensorConfig


def shade(
    raster: Raster,
    sun: SunConfig,
    photometry: PhotometryConfig,
    anchor: tuple[float, float, float, float] | None = None,
) -> torch.Tensor:
    """Radiance factor (albedo x reflectance x shadow) of a nadir view, (H, W) float32.

    ``anchor``: the shadow canvas of the map this raster is a tile of (:func:`cast_shadow`)."""
    s = torch.tensor(sun.direction(), dtype=torch.float32, device=raster.device)
    n = surface_normals(raster.height_m, raster.geo.res_m)  # (3, H, W)
    cos_i = (n * s[:, None, None]).sum(0)
    cos_e = n[2]  # the viewer is straight above
    phase = math.pi / 2 - math.radians(sun.elevation_deg)  # angle sun - target - nadir viewer
    lit = cast_shadow(raster.height_m, raster.geo.res_m, sun, anchor=anchor)
    return raster.albedo * reflectance(cos_i, cos_e, phase, photometry) * lit


def flat_reference(albedo: float, sun: SunConfig, photometry: PhotometryConfig) -> float:
    """Radiance factor of flat ground of ``albedo`` under ``sun``: the sensor's exposure anchor."""
    cos_i = torch.tensor(math.sin(math.radians(sun.elevation_deg)))
    phase = math.pi / 2 - math.radians(sun.elevation_deg)
    return float(albedo * reflectance(cos_i, torch.tensor(1.0), phase, photometry))


def apply_sensor(
    radiance: torch.Tensor, ref: float, cfg: SensorConfig, generator: torch.Generator
) -> torch.Tensor:
    """Blur, expose (``ref`` maps to ``cfg.mid_grey``), add noise: (H, W) float in [0, 1]."""
    img = radiance * (cfg.mid_grey / ref)
    if cfg.psf_sigma_px > 0:
        import kornia

        k = 2 * int(math.ceil(3 * cfg.psf_sigma_px)) + 1
        img = kornia.filters.gaussian_blur2d(
            img[None, None], (k, k), (cfg.psf_sigma_px, cfg.psf_sigma_px), "replicate"
        )[0, 0]
    if cfg.noise_sigma > 0:
        img = img + cfg.noise_sigma * torch.randn(img.shape, generator=generator, dtype=img.dtype)
    return img.clamp(0.0, 1.0)


def quantise(img: torch.Tensor, bits: int) -> np.ndarray:
    """[0, 1] floats to uint8 (8 bits) or uint16 holding 0..4095 (12 bits)."""
    top = (1 << bits) - 1
    q = torch.round(img * top).to(torch.int32).numpy()
    return q.astype(np.uint8 if bits == 8 else np.uint16)


def render_orbital_raster(
    raster: Raster,
    sun: SunConfig,
    sensor_cfg: SensorConfig,
    seed: int,
    photometry: PhotometryConfig,
    ref_albedo: float,
) -> np.ndarray:
    """One raster (no tiling, no halo) to a quantised (H, W) image."""
    g = torch.Generator().manual_seed(int(seed))
    rad = shade(raster.to("cpu"), sun, photometry)
    return quantise(
        apply_sensor(rad, flat_reference(ref_albedo, sun, photometry), sensor_cfg, g), sensor_cfg.bits
    )


def shadow_halo_m(world, sun: SunConfig, sensor_cfg: SensorConfig, res_m: float) -> float:
    """Halo around a tile: the longest shadow the world can cast, plus the blur's reach."""
    tan_el = math.tan(math.radians(sun.elevation_deg))
    return world.max_relief_m() / tan_el + (3 * sensor_cfg.psf_sigma_px + 2) * res_m


def _halo(world, geo: MapGeo, i: int, j: int, h: int, w: int, halo_px: int) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) pixels of halo around rows i..i+h, columns j..j+w of
    ``geo``, clamped to the world (nothing outside it casts shadows)."""
    wx0, wy0, wx1, wy1 = world.bounds
    res = geo.res_m
    left = min(halo_px, int(math.floor((geo.x_min_m + j * res - wx0) / res + 1e-6)))
    right = min(halo_px, int(math.floor((wx1 - (geo.x_min_m + (j + w) * res)) / res + 1e-6)))
    top = min(halo_px, int(math.floor((wy1 - (geo.y_max_m - i * res)) / res + 1e-6)))
    bottom = min(halo_px, int(math.floor((geo.y_max_m - (i + h) * res - wy0) / res + 1e-6)))
    return top, bottom, left, right


def render_orbital(
    world,
    geo: MapGeo,
    sun: SunConfig,
    sensor: SensorConfig,
    seed: int,
    photometry: PhotometryConfig,
    progress: bool = True,
    out: np.ndarray | None = None,
    frame: MapGeo | None = None,
) -> np.ndarray:
    """Orthographic nadir image of ``geo``'s window: (H, W) uint8, or uint16 for 12 bits.

    Tiles of ``sensor.tile_px`` are rendered with a halo (clamped to the world) so shadows
    cast from outside a tile fall inside it; the noise of each tile is seeded by (seed, tile).
    Each tile is quantised into ``out`` (a preallocated (H, W) array of the sensor's dtype,
    e.g. a ``np.lib.format.open_memmap``; allocated when None) and freed before the next, so
    peak memory is one tile with its halo (``tile_px`` + 2 halo squared, float32 work arrays)
    plus the output, whatever the map's size. ``progress``: a tqdm bar over the tiles.

    The cast shadows of every tile are sampled on the lattice of the whole map (``frame``,
    default ``geo``; pass the whole map when ``geo`` is one tile of it), so tiles agree with
    the map rendered in one piece to float rounding for any sun azimuth. A map of one tile
    renders exactly as before tiles were anchored.

    A world with its own orbital image (a DTM world: its orthoimage) returns that image
    resampled onto ``geo``; ``sun``, ``sensor``, ``seed`` and ``photometry`` do not apply.
    """
    if getattr(world, "has_orbital_image", False):
        return world.orbital_image(geo)
    world.check_inside(geo.bounds)
    H, W, tp = geo.height_px, geo.width_px, sensor.tile_px
    ref = flat_reference(world.cfg.albedo.base, sun, photometry)
    halo_px = int(math.ceil(shadow_halo_m(world, sun, sensor, geo.res_m) / geo.res_m))
    dtype = np.uint8 if sensor.bits == 8 else np.uint16
    if out is None:
        out = np.zeros((H, W), dtype=dtype)
    elif out.shape != (H, W) or out.dtype != dtype:
        raise ValueError(f"out is {out.shape} {out.dtype}; this map needs {(H, W)} {np.dtype(dtype)}")
    tiles = [(i, j) for i in range(0, H, tp) for j in range(0, W, tp)]
    frame = geo if frame is None else frame
    lattice = None
    if len(tiles) > 1 or frame != geo:
        # The shadow canvas of the whole map with its halo, centred in the frame's pixels.
        ftop, fbottom, fleft, fright = _halo(world, frame, 0, 0, frame.height_px, frame.width_px, halo_px)
        ci, cj, phase_u, phase_v = shadow_anchor(
            frame.height_px + ftop + fbottom, frame.width_px + fleft + fright, sun
        )
        oi = int(round((frame.y_max_m - geo.y_max_m) / geo.res_m))  # geo's first row in the frame
        oj = int(round((geo.x_min_m - frame.x_min_m) / geo.res_m))
        lattice = (ci - ftop - oi, cj - fleft - oj, phase_u, phase_v)
    for n, (i, j) in enumerate(
        tqdm(tiles, desc="orbital tiles", unit="tile", disable=not progress or len(tiles) < 2, leave=False)
    ):
        h, w = min(tp, H - i), min(tp, W - j)
        top, bottom, left, right = _halo(world, geo, i, j, h, w, halo_px)
        big = geo.sub(i - top, j - left, h + top + bottom, w + left + right)
        raster = world.raster(big)
        anchor = None if lattice is None else (lattice[0] - (i - top), lattice[1] - (j - left), *lattice[2:])
        rad = shade(raster, sun, photometry, anchor)
        g = torch.Generator().manual_seed(int(seed) * 1_000_003 + n)
        img = apply_sensor(rad, ref, sensor, g)[top : top + h, left : left + w]
        out[i : i + h, j : j + w] = quantise(img, sensor.bits)
        del raster, rad, img  # free this tile's work arrays before the next tile allocates its own
    return out


def write_orbital(path: str | Path, image: np.ndarray, geo: MapGeo, extra: dict[str, Any]) -> Path:
    """Write ``image`` as PNG (8 or 16 bit) plus a JSON sidecar ``<path>.json``.

    The sidecar holds the MapGeo fields (origin, pixel size, size) and ``extra`` (sun, seed,
    config, bits). The image is written first, the sidecar last: a sidecar means complete.
    """
    path = Path(path)
    save_image_atomic(path, image)
    geo.save(path.with_suffix(".json"), extra={"image": path.name, **extra})
    return path


def read_orbital(path: str | Path) -> tuple[np.ndarray, MapGeo]:
    """Read an image written by :func:`write_orbital` and its georeference."""
    import cv2

    from planet_nn.errors import DataError

    path = Path(path)
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise DataError(f"cannot read the orbital image {path}")
    return img, MapGeo.load(path.with_suffix(".json"))
