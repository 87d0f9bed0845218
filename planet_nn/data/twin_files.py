"""A dataset zone's orbital and twin-world files: ``DATA/zones/<zone>_<name>``.

Written by :meth:`planet_nn.data.pipeline.LunaPipeline.ensure_zone_files`; read here by
search, the loaders and the generator's workers.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from planet_nn.data.shards import ZONE_FILES, check_zone_files
from planet_nn.errors import DataError

__all__ = ["ZONE_FILES", "load_twin", "load_twin_products", "save_npy_atomic"]


def load_twin_products(root: str | Path, zone: str):
    """A zone's twin-world products (TwinProducts) from a dataset folder, sha256 checked."""
    import cv2

    from planet_nn.base.mapgeo import MapGeo
    from planet_nn.world.twin import TwinProducts

    check_zone_files(root, zone)
    zdir = Path(root) / "zones"

    def image(name: str) -> np.ndarray:
        img = cv2.imread(str(zdir / name), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise DataError(f"{zdir / name} is missing or unreadable; rerun 'planet-nn generate'")
        return img

    try:
        dem = np.load(zdir / f"{zone}_twin_dem.npy", allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise DataError(f"{zdir}/{zone}_twin_dem.npy is missing or unreadable ({exc})") from None
    return TwinProducts(
        dem_m=dem,
        dem_geo=MapGeo.load(zdir / f"{zone}_twin_dem.json"),
        near_texture=image(f"{zone}_orbital.png"),
        near_geo=MapGeo.load(zdir / f"{zone}_orbital.json"),
        far_texture=image(f"{zone}_twin_far.png"),
        far_geo=MapGeo.load(zdir / f"{zone}_twin_far.json"),
    )


def load_twin(root: str | Path, zone: str, device: str = "cpu"):
    """The twin world (RasterStack, shading baked) of a dataset's zone."""
    from planet_nn.world.twin import twin_raster

    return twin_raster(load_twin_products(root, zone), device)


def save_npy_atomic(path: Path, array: np.ndarray) -> None:
    """``array`` as a .npy file, written atomically."""
    from planet_nn.fileio import write_bytes_atomic

    buf = io.BytesIO()
    np.save(buf, array)
    write_bytes_atomic(path, buf.getvalue())
