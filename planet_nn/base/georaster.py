"""Real orbital maps and DTMs from GeoTIFF, read by windows (rasterio, imported only here).

A :class:`GeoRaster` is an open single-band GeoTIFF with its geotransform, CRS and no-data
mask; ``read(i0, j0, h, w)`` returns one pixel window, so a map larger than memory is never
held whole. What it refuses, each with one :class:`InputError` line:

- a file without georeferencing (no CRS and an identity geotransform);
- a map that is not north up with square pixels: ``planet_nn`` keeps the convention of
  :mod:`planet_nn.base.mapgeo` (row ``i`` grows south, column ``j`` east, square pixels) and
  never flips, rotates or resamples a file silently; warp such a file first (``gdalwarp``);
- a CRS whose unit is not the metre (a geographic CRS in degrees included);
- pixel types other than uint8, uint16 (12 bits when the file says ``NBITS=12``) and float.

Pixel values (a map): :func:`planet_nn.base.pixels.to_unit_float`'s rules, float32 in [0, 1];
a DTM: float32 metres as stored. The validity mask is GDAL's (``read_masks``: the file's
nodata value, a mask band or an alpha band); invalid pixels read as 0.

rasterio and pyproj come from the ``geo`` extra and are imported lazily, so PNG maps and the
rover runtime work without them.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.pixels import to_unit_float
from planet_nn.errors import InputError

GEOTIFF_SUFFIXES = (".tif", ".tiff")
NORTH_UP = "north up, row i growing south, column j east, square pixels"
MAP_DTYPES = ("uint8", "uint16", "float16", "float32", "float64")


def _rasterio() -> Any:
    """rasterio, with GDAL's block cache capped so windowed reads keep memory small."""
    os.environ.setdefault("GDAL_CACHEMAX", "64")  # MB; GDAL's default is 5% of the RAM
    try:
        import rasterio
    except ImportError:
        raise InputError(
            "reading a GeoTIFF needs rasterio: pip install 'planet-nn[geo]' "
            "(or give a PNG with a JSON sidecar)"
        ) from None
    return rasterio


@dataclasses.dataclass(frozen=True)
class MapCRS:
    """The coordinate reference system of a map, as its file gives it."""

    wkt: str  # WKT of the CRS
    name: str  # its name, e.g. "Moon (2015) - Sphere / Ocentric / Equirectangular, clon = 0"
    units: str  # unit of x and y (always "metre": other units are refused)

    def same_as(self, other: MapCRS) -> bool:
        """True if both describe the same CRS (GDAL's comparison, axis order aside)."""
        crs = _rasterio().crs.CRS
        return crs.from_wkt(self.wkt) == crs.from_wkt(other.wkt)

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "units": self.units, "wkt": self.wkt}


def geo_from_transform(transform: Any, width: int, height: int, path: Path) -> MapGeo:
    """``MapGeo`` of a north-up affine geotransform; InputError for anything else."""
    a, b, c, d, e, f = (float(v) for v in tuple(transform)[:6])
    if b != 0.0 or d != 0.0:
        raise InputError(
            f"{path} has a rotated or sheared geotransform ({a:g}, {b:g}, {c:g}, {d:g}, {e:g}, {f:g}); "
            f"planet_nn needs {NORTH_UP}: warp it first (gdalwarp), nothing is rotated here"
        )
    if a <= 0.0 or e >= 0.0:
        raise InputError(
            f"{path} is not north up (pixel size x {a:g}, y {e:g}: need x > 0 and y < 0); planet_nn "
            f"needs {NORTH_UP}: warp it first (gdalwarp), nothing is flipped here"
        )
    if abs(a + e) > 1e-9 * a:
        raise InputError(
            f"{path} has non-square pixels ({a:g} x {-e:g}); planet_nn needs {NORTH_UP}: resample it "
            "first (gdalwarp -tr), nothing is resampled here"
        )
    return MapGeo(x_min_m=c, y_max_m=f, res_m=a, width_px=int(width), height_px=int(height))


class GeoRaster:
    """One band of a GeoTIFF, open for windowed reads (a map or a DTM).

    ``kind`` is ``"map"`` (pixels to [0, 1]) or ``"dtm"`` (heights in metres).
    """

    def __init__(self, path: str | Path, kind: str = "map") -> None:
        rasterio = _rasterio()
        self.path, self.kind = Path(path), kind
        if not self.path.is_file():
            raise InputError(f"{kind} {self.path} does not exist")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
                self._ds = rasterio.open(self.path)
        except rasterio.errors.RasterioIOError as exc:
            raise InputError(f"cannot read the {kind} {self.path} as a GeoTIFF: {exc}") from None
        ds = self._ds
        self.dtype = ds.dtypes[0]
        if self.dtype not in MAP_DTYPES:
            raise InputError(
                f"{kind} {self.path} has pixels of type {self.dtype}; give uint8, uint16 (8, 12 or 16 bits) "
                "or float"
            )
        if ds.count != 1:
            raise InputError(f"{kind} {self.path} has {ds.count} bands; give a single-band (grey) GeoTIFF")
        if ds.crs is None and ds.transform.is_identity:
            raise InputError(
                f"{kind} {self.path} has no georeferencing (no CRS, no geotransform); give a GeoTIFF "
                "with both, or a PNG with a JSON sidecar (--geo)"
            )
        if ds.crs is None:
            raise InputError(
                f"{kind} {self.path} has a geotransform but no CRS; assign one (gdal_edit -a_srs)"
            )
        unit, factor = ds.crs.linear_units_factor if not ds.crs.is_geographic else ("degree", 0.0)
        if ds.crs.is_geographic or factor != 1.0:
            raise InputError(
                f"{kind} {self.path} is in {ds.crs.to_string()!r} with units of {unit}; planet_nn needs a "
                "projected CRS in metres (e.g. equirectangular or polar stereographic): "
                "reproject it (gdalwarp)"
            )
        self.geo = geo_from_transform(ds.transform, ds.width, ds.height, self.path)
        self.crs = MapCRS(wkt=ds.crs.to_wkt(), name=_crs_name(ds.crs), units="metre")
        nbits = ds.tags(1, "IMAGE_STRUCTURE").get("NBITS")
        self.bits = int(nbits) if nbits and self.dtype == "uint16" else None

    @property
    def shape(self) -> tuple[int, int]:
        return (self.geo.height_px, self.geo.width_px)

    def read_raw(self, i0: int, j0: int, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
        """(h, w) pixels in the file's dtype and (h, w) bool validity, from pixel (i0, j0)."""
        window = self._rasterio_window(i0, j0, h, w)
        raw = self._ds.read(1, window=window)
        valid = self._ds.read_masks(1, window=window) > 0
        if np.issubdtype(raw.dtype, np.floating):
            valid &= np.isfinite(raw)
        raw[~valid] = 0
        return raw, valid

    def read(self, i0: int, j0: int, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
        """(h, w) float32 ([0, 1] for a map, metres for a DTM) and (h, w) bool validity."""
        raw, valid = self.read_raw(i0, j0, h, w)
        what = f"the {self.kind} {self.path}"
        if self.kind == "dtm":
            return raw.astype(np.float32), valid
        return to_unit_float(raw, what, bits=self.bits), valid

    def strips(self, rows: int = 256) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
        """(i0, raw (h, W), valid (h, W)) for the whole file, north to south, ``rows`` at a time."""
        height, width = self.shape
        for i0 in range(0, height, rows):
            yield (i0, *self.read_raw(i0, 0, min(rows, height - i0), width))

    def _rasterio_window(self, i0: int, j0: int, h: int, w: int) -> Any:
        height, width = self.shape
        if i0 < 0 or j0 < 0 or h < 1 or w < 1 or i0 + h > height or j0 + w > width:
            raise InputError(
                f"window rows {i0}..{i0 + h}, columns {j0}..{j0 + w} is outside {self.path} "
                f"({height} x {width} px)"
            )
        return _rasterio().windows.Window(j0, i0, w, h)

    def close(self) -> None:
        self._ds.close()

    def __enter__(self) -> GeoRaster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _crs_name(crs: Any) -> str:
    try:
        from pyproj import CRS

        return CRS.from_wkt(crs.to_wkt()).name
    except Exception:  # noqa: BLE001 - a name is only a label; the WKT is kept whole
        return crs.to_string()


@dataclasses.dataclass
class GeoImage:
    """A whole raster read into memory: the result of :func:`read_geotiff`."""

    image: np.ndarray  # (H, W) float32: [0, 1] for a map, metres for a DTM
    valid: np.ndarray  # (H, W) bool, False where the file has no data
    geo: MapGeo  # where it lies, in the CRS's metres
    crs: MapCRS  # the file's CRS


def read_geotiff(path: str | Path, kind: str = "map") -> GeoImage:
    """A whole GeoTIFF map or DTM (small files; big maps are read by windows, :class:`GeoRaster`)."""
    with GeoRaster(path, kind) as r:
        image, valid = r.read(0, 0, *r.shape)
        return GeoImage(image=image, valid=valid, geo=r.geo, crs=r.crs)


def is_geotiff(path: str | Path) -> bool:
    return Path(path).suffix.lower() in GEOTIFF_SUFFIXES


def open_dtm(path: str | Path, map_crs: MapCRS | None) -> GeoRaster:
    """The DTM beside a map, refused (one line) when its CRS is not the map's."""
    if not is_geotiff(path):
        raise InputError(f"--dtm {path} must be a GeoTIFF (.tif) of heights in metres")
    dtm = GeoRaster(path, "dtm")
    if map_crs is None:
        dtm.close()
        raise InputError(
            f"the map has no CRS (a PNG with a sidecar), so the DTM {path} cannot be checked against it; "
            "give the map as a GeoTIFF"
        )
    if not dtm.crs.same_as(map_crs):
        dtm.close()
        raise InputError(
            f"the DTM {path} is in {dtm.crs.name!r} but the map is in {map_crs.name!r}; reproject one onto "
            "the other's CRS (gdalwarp -t_srs)"
        )
    return dtm


def sample_heights(dtm: GeoRaster, xy: np.ndarray) -> list[float | None]:
    """The DTM height (metres) under each (x, y) (N, 2), bilinear; None outside it or on no-data."""
    out: list[float | None] = []
    height, width = dtm.shape
    for x, y in np.asarray(xy, np.float64):
        i, j = dtm.geo.xy_to_ij(x, y)
        i0, j0 = int(np.floor(i)), int(np.floor(j))
        i0, j0 = min(max(i0, 0), height - 2), min(max(j0, 0), width - 2)
        if not (-0.5 <= i <= height - 0.5 and -0.5 <= j <= width - 0.5) or min(height, width) < 2:
            out.append(None)
            continue
        z, valid = dtm.read(i0, j0, 2, 2)
        if not valid.all():
            out.append(None)
            continue
        fi, fj = min(max(i - i0, 0.0), 1.0), min(max(j - j0, 0.0), 1.0)
        top = z[0, 0] * (1 - fj) + z[0, 1] * fj
        bottom = z[1, 0] * (1 - fj) + z[1, 1] * fj
        out.append(float(top * (1 - fi) + bottom * fi))
    return out


def lat_lon(crs: MapCRS, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, Any]] | None:
    """Latitude and longitude in degrees of (N, 2) map points on the CRS's own datum and body,
    and that datum's description; None when pyproj cannot convert this CRS."""
    try:
        from pyproj import CRS, Transformer

        proj = CRS.from_wkt(crs.wkt)
        geodetic = proj.geodetic_crs
        to_geodetic = Transformer.from_crs(proj, geodetic, always_xy=True)
        lon, lat = to_geodetic.transform(xy[:, 0], xy[:, 1])
    except Exception:  # noqa: BLE001 - pyproj's errors vary by CRS; no lat/lon then
        return None
    lon, lat = np.asarray(lon, np.float64), np.asarray(lat, np.float64)
    if not (np.isfinite(lon).all() and np.isfinite(lat).all()):
        return None
    ellipsoid = geodetic.ellipsoid
    datum = {
        "geodetic_crs": geodetic.name,
        "datum": geodetic.datum.name if geodetic.datum else None,
        "ellipsoid": ellipsoid.name if ellipsoid else None,
        "semi_major_m": float(ellipsoid.semi_major_metre) if ellipsoid else None,
        "body": _body(geodetic.name, ellipsoid.semi_major_metre if ellipsoid else None),
        "longitude_positive": next(
            (a.direction for a in geodetic.axis_info if a.abbrev.lower() in ("lon", "long")), "east"
        ),
    }
    return lat, lon, datum


def _body(name: str, radius_m: float | None) -> str | None:
    """The body a geodetic CRS lies on, from its name or its radius (the Moon: 1,737.4 km)."""
    for body in ("Moon", "Mars", "Mercury", "Earth", "WGS 84"):
        if body.lower() in name.lower():
            return "Earth" if body == "WGS 84" else body
    if radius_m is not None and abs(radius_m - 1737400.0) < 2000.0:
        return "Moon"
    if radius_m is not None and abs(radius_m - 6378137.0) < 30000.0:
        return "Earth"
    return None
