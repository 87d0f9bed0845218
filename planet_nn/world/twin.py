"""The twin world: the thesis's "reprojected virtual moon" (section 4.4.1.1).

A world built only from what orbit provides: a DEM at about 1 m/px and the orbital image
as its texture, with the sun's shading already baked in. The rover renderer draws the
rig's views from it exactly as from the synthetic world (``shading_baked=True`` tells it
not to shade the texture again); these are the v1 map side.

Like the thesis's Blender scene (high-resolution tiles near the location, low-resolution
ones farther out), a twin is a :class:`RasterStack` of two layers:

- near: the orbital map's own grid (e.g. 0.22 m/px over the zone + 50 m), texture = the
  orbital image, height = the DEM sampled bilinearly onto that grid;
- far: the DEM grid (zone + far margin, clamped to the world), texture = an orbital image
  rendered at the far-field pixel size, so the horizon is the real one.

:func:`twin_from_real` builds a single-layer twin from a real DEM + orthoimage pair (the
LROC NAC Tranquillitatis pit in ``../shared/realdata``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.raster import Raster, RasterStack, sample_grid
from planet_nn.errors import DataError, InputError


@dataclasses.dataclass
class TwinProducts:
    """The orbital products a twin world is made of (what the dataset stores on disk)."""

    dem_m: np.ndarray  # (Hd, Wd) float32 heights, metres, ~1 m/px
    dem_geo: MapGeo  # georeference of dem_m
    near_texture: np.ndarray  # (Hn, Wn) uint8/uint16 orbital image of the zone (+ margin)
    near_geo: MapGeo  # georeference of near_texture
    far_texture: np.ndarray  # (Hf, Wf) uint8/uint16 orbital image on the far-field grid
    far_geo: MapGeo  # georeference of far_texture
    texture_full_scale: float | None = None  # texture value of full brightness; None: dtype max


def snapped_geo(bounds: tuple[float, float, float, float], res_m: float) -> MapGeo:
    """The grid of pixel size ``res_m`` aligned to multiples of res_m that lies inside ``bounds``."""
    x0, y0, x1, y1 = bounds
    j0 = math.ceil(x0 / res_m - 1e-9)
    j1 = math.floor(x1 / res_m + 1e-9)
    i0 = math.ceil(y0 / res_m - 1e-9)
    i1 = math.floor(y1 / res_m + 1e-9)
    if j1 <= j0 or i1 <= i0:
        raise InputError(f"bounds {bounds} hold no pixel of {res_m} m")
    return MapGeo(x_min_m=j0 * res_m, y_max_m=i1 * res_m, res_m=res_m, width_px=j1 - j0, height_px=i1 - i0)


def expand_bounds(geo: MapGeo, margin_m: float, clamp: tuple[float, float, float, float]):
    """``geo``'s bounds grown by ``margin_m`` on every side, clipped to ``clamp``."""
    x0, y0, x1, y1 = geo.bounds
    cx0, cy0, cx1, cy1 = clamp
    return (
        max(x0 - margin_m, cx0),
        max(y0 - margin_m, cy0),
        min(x1 + margin_m, cx1),
        min(y1 + margin_m, cy1),
    )


def orbital_dem(world: Any, geo: MapGeo, supersample: int = 2) -> Raster:
    """World heights and albedo block-averaged onto ``geo`` (what an orbital DTM resolves).

    The world is evaluated ``supersample`` times finer and each block of
    ``supersample x supersample`` samples is averaged (area averaging, no aliasing of
    sub-metre relief into the DEM). Returns a Raster on ``geo`` (CPU, float32).
    """
    s = int(supersample)
    fine = MapGeo(geo.x_min_m, geo.y_max_m, geo.res_m / s, geo.width_px * s, geo.height_px * s)
    r = world.raster(fine)
    height, albedo = r.height_m.float().cpu(), r.albedo.float().cpu()
    if s > 1:
        height = F.avg_pool2d(height[None, None], kernel_size=s)[0, 0]
        albedo = F.avg_pool2d(albedo[None, None], kernel_size=s)[0, 0]
    return Raster(height.contiguous(), albedo.contiguous(), geo)


def texture_to_unit(image: np.ndarray, full_scale: float | None = None) -> torch.Tensor:
    """An integer orbital image as float32 in [0, 1]: divided by ``full_scale`` (default: its
    dtype's maximum; 4095 for a 12-bit image stored as uint16)."""
    if not np.issubdtype(image.dtype, np.integer):
        raise InputError(f"orbital texture must be an integer image, got {image.dtype}")
    scale = float(full_scale) if full_scale else float(np.iinfo(image.dtype).max)
    unit = image.astype(np.float32)
    unit /= scale  # in place: one float32 copy of a zone-sized image, not three
    return torch.from_numpy(np.clip(unit, 0.0, 1.0, out=unit))


def build_twin_products(
    world: Any,
    near_geo: MapGeo,
    near_texture: np.ndarray,
    render_texture: Any,
    dem_res_m: float = 1.0,
    supersample: int = 2,
    far_margin_m: float = 300.0,
    far_res_m: float = 1.0,
    shade_raster: Any = None,
) -> TwinProducts:
    """The orbital products of a zone's twin.

    ``near_geo`` / ``near_texture``: the zone's orbital map (already rendered).
    ``render_texture(geo) -> np.ndarray``: renders the orbital image of any window (used for
    the far field), e.g. a closure over :func:`planet_nn.world.orbital.render_orbital`.
    ``shade_raster(raster) -> np.ndarray``: optional; when the far texture shares the DEM's
    grid it is rendered from the DEM raster already evaluated (no second world evaluation).
    """
    bounds = expand_bounds(near_geo, far_margin_m, tuple(world.bounds))
    dem_geo = snapped_geo(bounds, dem_res_m)
    dem = orbital_dem(world, dem_geo, supersample)
    far_geo = snapped_geo(bounds, far_res_m)
    if shade_raster is not None and far_geo == dem_geo:
        far_texture = np.asarray(shade_raster(dem))
    else:
        far_texture = np.asarray(render_texture(far_geo))
    dem_m = dem.height_m.numpy().astype(np.float32)
    return TwinProducts(dem_m, dem_geo, np.asarray(near_texture), near_geo, far_texture, far_geo)


_DEM_BAND_ROWS = 512  # rows of a resampled DEM per sampling call (memory bound)


def twin_raster(products: TwinProducts, device: str | torch.device = "cpu") -> RasterStack:
    """The twin world as a near + far RasterStack with ``shading_baked=True``."""
    return RasterStack([twin_near_layer(products).to(device), twin_far_layer(products).to(device)])


def twin_near_layer(
    products: TwinProducts, bounds: tuple[float, float, float, float] | None = None
) -> Raster:
    """The twin's orbital-resolution layer, or its window of the pixels inside ``bounds``.

    A window lies on the layer's own lattice: its texture is the orbital image's pixels as
    they are and its heights the DEM sampled at the same pixel centres, so a view that samples
    only inside the window sees what it sees in the whole layer (to float rounding).
    """
    i0, j0, geo = (0, 0, products.near_geo) if bounds is None else _window(products.near_geo, bounds)
    texture = products.near_texture[i0 : i0 + geo.height_px, j0 : j0 + geo.width_px]
    return _baked_layer(products, texture, geo)


def twin_far_layer(products: TwinProducts) -> Raster:
    """The twin's far layer: the far texture on its grid, heights from the DEM."""
    return _baked_layer(products, products.far_texture, products.far_geo)


def _baked_layer(products: TwinProducts, texture: np.ndarray, geo: MapGeo) -> Raster:
    if texture.shape != (geo.height_px, geo.width_px):
        raise DataError(
            f"twin texture is {texture.shape}, its georeference says {(geo.height_px, geo.width_px)}"
        )
    dem = torch.from_numpy(np.ascontiguousarray(products.dem_m, dtype=np.float32))
    return Raster(
        height_m=dem_on_grid(dem, products.dem_geo, geo),
        albedo=texture_to_unit(texture, products.texture_full_scale),
        geo=geo,
        shading_baked=True,
    )


def _window(geo: MapGeo, bounds: tuple[float, float, float, float]) -> tuple[int, int, MapGeo]:
    """(first row, first column, sub-grid) of the pixels of ``geo`` inside ``bounds`` (clipped)."""
    x0, y0, x1, y1 = bounds
    r = geo.res_m
    j0 = max(0, math.ceil((x0 - geo.x_min_m) / r - 1e-9))
    j1 = min(geo.width_px, math.floor((x1 - geo.x_min_m) / r + 1e-9))
    i0 = max(0, math.ceil((geo.y_max_m - y1) / r - 1e-9))
    i1 = min(geo.height_px, math.floor((geo.y_max_m - y0) / r + 1e-9))
    if j1 <= j0 or i1 <= i0:
        raise InputError(f"bounds {bounds} hold no pixel of the twin layer {geo.bounds}")
    return i0, j0, geo.sub(i0, j0, i1 - i0, j1 - j0)


def dem_on_grid(dem: torch.Tensor, dem_geo: MapGeo, geo: MapGeo) -> torch.Tensor:
    """Bilinear resample of a (Hd, Wd) DEM onto the pixel centres of ``geo``. (H, W) float32."""
    if dem_geo == geo:
        return dem.clone()
    jj = torch.arange(geo.width_px, dtype=torch.float64)
    ii = torch.arange(geo.height_px, dtype=torch.float64)
    x = geo.x_min_m + (jj + 0.5) * geo.res_m
    y = geo.y_max_m - (ii + 0.5) * geo.res_m
    # Centres in float64 on the axes, rounded to float32 there, then broadcast as views: the
    # same values as a float64 (H, W) grid rounded, without its 16 bytes per pixel (2.2 GB of
    # temporaries for a 2.05 km zone's 0.22 m layer). Sampled in bands of rows: each pixel
    # depends on its own centre only, so the bands give the bytes of one call without its
    # 8-byte-per-pixel sampling grid (0.74 GB for that layer).
    x32, y32 = x.float(), y.float()
    out = torch.empty(geo.height_px, geo.width_px, dtype=torch.float32)
    for i in range(0, geo.height_px, _DEM_BAND_ROWS):
        yy, xx = torch.meshgrid(y32[i : i + _DEM_BAND_ROWS], x32, indexing="ij")
        out[i : i + len(yy)] = sample_grid(dem, dem_geo, xx, yy)
    return out


def twin_from_world(
    world: Any,
    near_geo: MapGeo,
    sun: Any = None,
    near_texture: np.ndarray | None = None,
    render_texture: Any = None,
    device: str | torch.device = "cpu",
    **kwargs: Any,
) -> RasterStack:
    """Build the twin of the zone mapped by ``near_geo`` from the synthetic ``world``.

    ``sun``: the SunConfig of the orbital images (default: the world's). ``near_texture``:
    the zone's orbital image on ``near_geo`` (rendered when None). ``render_texture(geo) ->
    np.ndarray`` renders the orbital image of a window (default: ``render_orbital`` with the
    world's sensor, seed and photometry). ``kwargs`` go to :func:`build_twin_products`
    (dem_res_m, supersample, far_margin_m, far_res_m).
    """
    full_scale = None
    if render_texture is None:
        from planet_nn.world.orbital import render_orbital, render_orbital_raster

        c = world.cfg
        full_scale = float(2**c.orbital.bits - 1)  # 12-bit images come as uint16 holding 0..4095
        sun = sun if sun is not None else c.sun

        def render_texture(geo: MapGeo) -> np.ndarray:
            return render_orbital(world, geo, sun, c.orbital, c.seed, c.photometry, progress=False)

        def shade(raster: Raster) -> np.ndarray:
            return render_orbital_raster(raster, sun, c.orbital, c.seed, c.photometry, c.albedo.base)

        kwargs.setdefault("shade_raster", shade)
    if near_texture is None:
        near_texture = render_texture(near_geo)
    products = build_twin_products(world, near_geo, near_texture, render_texture, **kwargs)
    if full_scale:
        products = dataclasses.replace(products, texture_full_scale=full_scale)
    return twin_raster(products, device)


# ----------------------------------------------------------------------------- real data


def read_real_dem(
    dem_png: str | Path, dem_range_m: float, smooth_sigma_m: float = 3.0, footprint_m: float | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """An 8/16-bit DEM PNG as metres: no-data (value 0) filled, terraces smoothed.

    Returns (height_m (H, W) float32, nodata mask (H, W) bool, pixel size in metres).
    The 8-bit quantisation leaves terraces (0.47 m steps for a 119 m range); a Gaussian of
    ``smooth_sigma_m`` removes them. Zero pixels (e.g. the pit interior the source set to 0)
    are filled from their surroundings with OpenCV inpainting before smoothing, so the
    renderer sees a closed surface and the orthoimage shows the pit as dark texture.
    """
    import cv2

    raw = cv2.imread(str(dem_png), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise InputError(f"cannot read the DEM image {dem_png}")
    if raw.ndim != 2 or not np.issubdtype(raw.dtype, np.integer):
        raise InputError(f"DEM {dem_png} must be a single-channel integer PNG, got {raw.shape} {raw.dtype}")
    nodata = raw == 0
    height = raw.astype(np.float32) * (float(dem_range_m) / float(np.iinfo(raw.dtype).max))
    if nodata.all():
        raise InputError(f"DEM {dem_png} holds no valid pixel (all zero)")
    if nodata.any():
        mask = cv2.dilate(nodata.astype(np.uint8), np.ones((3, 3), np.uint8))  # also the ragged edge
        height = cv2.inpaint(height, mask, inpaintRadius=5, flags=cv2.INPAINT_TELEA)
    res_m = float(footprint_m) / raw.shape[1] if footprint_m else 1.0
    if smooth_sigma_m > 0:
        height = cv2.GaussianBlur(
            height, (0, 0), sigmaX=smooth_sigma_m / res_m, borderType=cv2.BORDER_REFLECT
        )
    return height.astype(np.float32), nodata, res_m


def twin_from_real(
    dem_png: str | Path,
    dem_range_m: float,
    ortho_png: str | Path,
    footprint_m: float,
    centre_xy_m: tuple[float, float] = (0.0, 0.0),
    smooth_sigma_m: float = 3.0,
    device: str | torch.device = "cpu",
) -> Raster:
    """A twin world from a real DEM PNG + co-registered orthoimage PNG of one square footprint.

    ``dem_range_m``: metres spanned by the DEM's integer range (0..255 -> 0..dem_range_m).
    ``footprint_m``: side of the square both images cover. The result lies on the
    orthoimage's grid (its texture at full resolution), centred on ``centre_xy_m``, with the
    smoothed, filled DEM resampled bicubically onto it; ``shading_baked=True``.
    """
    import cv2

    ortho = cv2.imread(str(ortho_png), cv2.IMREAD_UNCHANGED)
    if ortho is None:
        raise InputError(f"cannot read the orthoimage {ortho_png}")
    if ortho.ndim == 3:
        ortho = cv2.cvtColor(ortho, cv2.COLOR_BGR2GRAY)
    height, _, _ = read_real_dem(dem_png, dem_range_m, smooth_sigma_m, footprint_m)
    h, w = ortho.shape
    if h != w:
        raise InputError(f"orthoimage {ortho_png} must be square to share the DEM's footprint, got {h}x{w}")
    # Both images cover the same footprint: resizing maps edge to edge, pixel centres to centres.
    height_on_ortho = cv2.resize(height, (w, h), interpolation=cv2.INTER_CUBIC)
    res_m = float(footprint_m) / w
    geo = MapGeo(
        x_min_m=centre_xy_m[0] - footprint_m / 2,
        y_max_m=centre_xy_m[1] + footprint_m / 2,
        res_m=res_m,
        width_px=w,
        height_px=h,
    )
    return Raster(
        height_m=torch.from_numpy(np.ascontiguousarray(height_on_ortho)),
        albedo=texture_to_unit(ortho),
        geo=geo,
        shading_baked=True,
    ).to(device)
