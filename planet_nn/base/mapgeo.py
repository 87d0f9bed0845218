"""Georeferencing of north-up raster maps: metres <-> pixels.

Convention (docs/design.md): pixel row ``i`` grows south, column ``j`` grows east; world ``x``
east, ``y`` north. Pixel ``(i, j)`` covers the square whose centre is at
``x = x_min_m + (j + 0.5) * res_m``, ``y = y_max_m - (i + 0.5) * res_m``.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.errors import DataError, InputError


@dataclasses.dataclass(frozen=True)
class MapGeo:
    """Where a ``(height_px, width_px)`` north-up raster lies in world metres."""

    x_min_m: float  # west edge of column 0, metres
    y_max_m: float  # north edge of row 0, metres
    res_m: float  # pixel size, metres per pixel (square pixels)
    width_px: int  # number of columns
    height_px: int  # number of rows

    def __post_init__(self) -> None:
        if not self.res_m > 0:
            raise InputError(f"map pixel size must be positive, got res_m={self.res_m}")
        if self.width_px < 1 or self.height_px < 1:
            raise InputError(f"map must have at least one pixel, got {self.height_px}x{self.width_px}")

    @property
    def x_max_m(self) -> float:
        return self.x_min_m + self.width_px * self.res_m

    @property
    def y_min_m(self) -> float:
        return self.y_max_m - self.height_px * self.res_m

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) in metres."""
        return (self.x_min_m, self.y_min_m, self.x_max_m, self.y_max_m)

    def xy_to_ij(self, x: Any, y: Any) -> tuple[Any, Any]:
        """Continuous pixel coordinates (row, column) of world points; pixel centres are integers."""
        j = (x - self.x_min_m) / self.res_m - 0.5
        i = (self.y_max_m - y) / self.res_m - 0.5
        return i, j

    def ij_to_xy(self, i: Any, j: Any) -> tuple[Any, Any]:
        """World (x, y) of continuous pixel coordinates (row, column)."""
        x = self.x_min_m + (j + 0.5) * self.res_m
        y = self.y_max_m - (i + 0.5) * self.res_m
        return x, y

    def contains_window(self, x_c: float, y_c: float, size_m: float) -> bool:
        """True if the square of side ``size_m`` centred on (x_c, y_c) lies inside the map."""
        h = size_m / 2
        eps = 1e-6 * max(1.0, abs(size_m))
        return (
            x_c - h >= self.x_min_m - eps
            and x_c + h <= self.x_max_m + eps
            and y_c - h >= self.y_min_m - eps
            and y_c + h <= self.y_max_m + eps
        )

    def window_px(self, x_c: float, y_c: float, size_m: float) -> tuple[int, int, int]:
        """Top-left pixel (i0, j0) and side ``n`` of the pixel-aligned square nearest the window.

        Raises InputError if the window is not inside the map.
        """
        if not self.contains_window(x_c, y_c, size_m):
            x0, y0, x1, y1 = self.bounds
            raise InputError(
                f"window of {size_m:g} m centred at ({x_c:.2f}, {y_c:.2f}) m is outside the map "
                f"x in [{x0:.2f}, {x1:.2f}], y in [{y0:.2f}, {y1:.2f}]"
            )
        n = int(round(size_m / self.res_m))
        j0 = int(round((x_c - size_m / 2 - self.x_min_m) / self.res_m))
        i0 = int(round((self.y_max_m - (y_c + size_m / 2)) / self.res_m))
        j0 = min(max(j0, 0), self.width_px - n)
        i0 = min(max(i0, 0), self.height_px - n)
        return i0, j0, n

    def crop(self, image: np.ndarray, x_c: float, y_c: float, size_m: float) -> np.ndarray:
        """The pixel-aligned square crop of ``image`` (H, W[, C]) centred on (x_c, y_c)."""
        i0, j0, n = self.window_px(x_c, y_c, size_m)
        return image[i0 : i0 + n, j0 : j0 + n]

    def sub(self, i0: int, j0: int, height_px: int, width_px: int) -> MapGeo:
        """The georeference of the sub-raster starting at pixel (i0, j0)."""
        return MapGeo(
            x_min_m=self.x_min_m + j0 * self.res_m,
            y_max_m=self.y_max_m - i0 * self.res_m,
            res_m=self.res_m,
            width_px=width_px,
            height_px=height_px,
        )

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, d: dict[str, Any], source: str = "<json>") -> MapGeo:
        try:
            return cls(**{f.name: d[f.name] for f in dataclasses.fields(cls)})
        except KeyError as exc:
            raise DataError(f"{source}: georeference lacks the field {exc.args[0]!r}") from None

    def save(self, path: str | Path, extra: dict[str, Any] | None = None) -> Path:
        """Write this georeference (plus ``extra`` fields) as a JSON sidecar, atomically."""
        from planet_nn.fileio import write_json_atomic

        return write_json_atomic(path, {**(extra or {}), **self.to_json()})

    @classmethod
    def load(cls, path: str | Path) -> MapGeo:
        path = Path(path)
        try:
            d = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise DataError(f"cannot read the georeference sidecar {path}: {exc}") from None
        return cls.from_json(d, source=str(path))
