"""What an input image's dtype means, in one place for every reader (numpy and OpenCV only).

- ``uint8``: 0..255 is black..white (divided by 255);
- ``uint16``: 0..65535 is black..white (divided by 65535); a reader that knows the file's bit
  depth (a GeoTIFF's ``NBITS=12``) passes ``bits`` and 0..2**bits - 1 is black..white;
- ``float16/32/64``: already in [0, 1]; every value must be finite and inside [0, 1], so a
  float image holding 0..255 is refused instead of being read as 255 times too bright;
- anything else (signed integers, bool, complex) is refused.

Colour images are converted to grey with OpenCV's weights.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import DataError, InputError

RULE = "uint8 (0..255), uint16 (0..65535) or float in [0, 1]"


def to_unit_float(image: np.ndarray, what: str, bits: int | None = None) -> np.ndarray:
    """``image`` as float32 in [0, 1] by the rules above; InputError naming ``what`` otherwise.

    ``bits``: the bit depth of a uint16 image stored in its low bits (12: 0..4095).
    """
    if image.dtype == np.uint8:
        return image.astype(np.float32) / 255.0
    if image.dtype == np.uint16 and bits is not None:
        top = (1 << bits) - 1
        if image.size and int(image.max()) > top:
            raise InputError(f"{what} says {bits} bits but holds values up to {int(image.max())} (> {top})")
        return image.astype(np.float32) / float(top)
    if image.dtype == np.uint16:
        return image.astype(np.float32) / 65535.0
    if not np.issubdtype(image.dtype, np.floating):
        raise InputError(f"{what} has pixels of type {image.dtype}; give {RULE}")
    if image.size and not np.isfinite(image).all():
        raise InputError(f"{what} contains NaN or infinite values; give {RULE}")
    lo, hi = (float(image.min()), float(image.max())) if image.size else (0.0, 0.0)
    if lo < 0.0 or hi > 1.0:
        hint = (
            " (it looks like 0..255: divide by 255 or save it as uint8)" if hi > 1.0 and hi <= 255.0 else ""
        )
        raise InputError(f"{what} is a float image with values in [{lo:g}, {hi:g}]; give {RULE}{hint}")
    return image.astype(np.float32)


def to_uint8(image: np.ndarray) -> np.ndarray:
    """float [0, 1] -> uint8, rounded half to even like the dataset's ``to_uint8``."""
    return np.round(np.clip(image, 0.0, 1.0).astype(np.float32) * np.float32(255.0)).astype(np.uint8)


def read_grey(path: str | Path, what: str) -> np.ndarray:
    """(H, W) float32 in [0, 1] from a grey or colour image file (PNG, TIFF, JPEG ...)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{what} image {path} does not exist")
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise InputError(f"cannot read the {what} image {path}; give a PNG/TIFF/JPEG file")
    if image.ndim == 3:
        code = cv2.COLOR_BGRA2GRAY if image.shape[2] == 4 else cv2.COLOR_BGR2GRAY
        image = cv2.cvtColor(image, code)
    return to_unit_float(image, f"the {what} image {path}")


def read_map(map_path: str | Path, geo_path: str | Path | None = None) -> tuple[np.ndarray, MapGeo]:
    """A grey orbital map (H, W) float32 in [0, 1] and its ``MapGeo`` sidecar (default: the
    map's path with ``.json``); an InputError when the sidecar is missing or disagrees."""
    map_path = Path(map_path)
    image = read_grey(map_path, "map")
    if geo_path is not None:
        geo_path = Path(geo_path)
        if not geo_path.is_file():
            raise InputError(f"--geo {geo_path} does not exist; check the path of the map's sidecar")
    else:
        geo_path = map_path.with_suffix(".json")
        if not geo_path.is_file():
            raise InputError(f"the map's georeference sidecar {geo_path} does not exist; pass --geo")
    try:
        geo = MapGeo.load(geo_path)
    except (DataError, InputError, TypeError) as exc:
        raise InputError(f"bad georeference {geo_path}: {exc}") from None
    if image.shape != (geo.height_px, geo.width_px):
        raise InputError(
            f"map image {map_path} is {image.shape[1]} x {image.shape[0]} px but {geo_path} says "
            f"{geo.width_px} x {geo.height_px}; use the map's own sidecar"
        )
    return image, geo


def resample_onto(image: np.ndarray, src: MapGeo, dst: MapGeo) -> np.ndarray:
    """An integer ``image`` on grid ``src`` resampled bilinearly onto the pixel centres of
    ``dst`` (same dtype; edges replicated)."""
    i, j = np.meshgrid(np.arange(dst.height_px), np.arange(dst.width_px), indexing="ij")
    x, y = dst.ij_to_xy(i.astype(np.float64), j.astype(np.float64))
    si, sj = src.xy_to_ij(x, y)
    out = cv2.remap(
        image.astype(np.float32),
        sj.astype(np.float32),
        si.astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    return np.round(out).clip(0, np.iinfo(image.dtype).max).astype(image.dtype)
