"""In-memory view of one zone of a generated dataset, the contract between
``data.generate`` (which writes shards) and ``data.datasets`` (which samples pairs).

All images are uint8 grey. Views are ordered front, right, rear, left (yaw + 0, 90, 180,
270 degrees). ``topdown`` and ``orbital`` are the same ``square_m`` square centred on the
rover, north up, at ``square_m / S`` metres per pixel.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from planet_nn.base.mapgeo import MapGeo


@dataclasses.dataclass
class ZoneArrays:
    """Every location of one zone (train, val or test), in location order."""

    zone: str  # zone name
    index: np.ndarray  # (L,) int64 location id, unique within the dataset
    xy_m: np.ndarray  # (L, 2) float64 rover position (x east, y north), metres
    z_m: np.ndarray  # (L,) float64 terrain height under the rover, metres
    yaw_rad: np.ndarray  # (L,) float64 heading of the front view, radians clockwise from north
    views: np.ndarray  # (L, 4, Hv, Wv) uint8 rover-camera views
    topdown: np.ndarray  # (L, S, S) uint8 views reprojected onto the ground (v0 query)
    orbital: np.ndarray  # (L, S, S) uint8 orbital crop of the same square (v0 match)
    twin_views: np.ndarray  # (L, 4, Hv, Wv) uint8 twin-world views at the same place (v1 map side)
    orbital_map: np.ndarray  # (Hm, Wm) uint8 orbital map of the whole zone (+ margin)
    orbital_geo: MapGeo  # georeference of orbital_map
    square_m: float  # side of the topdown / orbital squares, metres
    sun_rad: np.ndarray | None = None  # (L, 2) float64 the rover's sun (elevation, azimuth), radians
    twin_offsets: Any = None  # data.twin_offsets.TwinOffsets: twin renders at offsets (v1 pairs)

    def __post_init__(self) -> None:
        n = len(self.index)
        for name in ("xy_m", "z_m", "yaw_rad", "views", "topdown", "orbital", "twin_views", "sun_rad"):
            if getattr(self, name) is not None and len(getattr(self, name)) != n:
                raise ValueError(f"ZoneArrays.{name} has {len(getattr(self, name))} rows, expected {n}")

    def __len__(self) -> int:
        return len(self.index)
