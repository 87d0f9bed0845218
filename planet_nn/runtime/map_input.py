"""The map side of ``planet-nn localise``: candidate windows and the frame of the answer.

Two kinds of map:

- a PNG/TIFF with the project's JSON sidecar (``base/pixels.read_map``): read whole, its
  coordinates are the sidecar's metres (x east, y north), no CRS;
- a GeoTIFF (``base/georaster.GeoRaster``, rasterio imported only then): read by tiles, its
  geotransform and CRS kept; windows more than half no-data are skipped, not scored; each
  place is also given in the CRS (x, y in metres), as latitude / longitude on the CRS's
  datum (pyproj) and, with ``--dtm``, with the DTM's height under it.

Either way each window of ``window_m`` (``window_m / res_m`` map pixels) is resampled to the
model input with ``cv2.INTER_AREA``, and the output says so (``resampling``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.base.mapgeo import MapGeo
from planet_nn.search.grid import CandidateGrid, make_grid, model_inputs, orbital_windows
from planet_nn.search.raster_windows import (
    NODATA_MAX_FRACTION,
    checked_raster_windows,
    kept_windows,
    raster_windows,
    resampling,
    scan_windows,
)
from planet_nn.search.sun_rotation import turned_orbital_windows, turned_raster_crops

PNG_FRAME = "the map's own frame from its JSON sidecar: x east, y north, metres (no CRS)"


@dataclasses.dataclass
class MapCandidates:
    """The candidate windows of one map, ready for the index."""

    geo: MapGeo  # the map's georeference (CRS metres for a GeoTIFF)
    cand: CandidateGrid  # every window of the grid, skipped ones included
    grid: dict[str, Any]  # the grid as the index fingerprint and meta hold it
    xy_m: np.ndarray  # (N, 2) float64 centres of the windows that are scored
    pixels: np.ndarray | str  # the map pixels, or their sha256 for a map read by tiles
    windows: Callable[[np.ndarray], np.ndarray]  # positions (k,) -> (k, 1, H, W) model inputs
    skipped: int  # windows more than NODATA_MAX_FRACTION no-data, not scored
    raster: Any = None  # the open GeoRaster of a GeoTIFF map (None for a PNG)
    dtm: Any = None  # the open GeoRaster of the DTM beside it (None without one)
    kept: np.ndarray | None = None  # (N,) grid numbers of the scored windows (None: every one)
    turn_deg: float = 0.0  # every window turned counter-clockwise by this (heading alignment)

    def close(self) -> None:
        for raster in (self.raster, self.dtm):
            if raster is not None:
                raster.close()

    def fine_windows(
        self, divisions: int, size_hw: tuple[int, int]
    ) -> tuple[CandidateGrid, Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]]:
        """The grid at ``step_m / divisions`` over the same map (every ``divisions``-th row and
        column the candidates' own) and its source: fine grid numbers (k,) -> ((k, 1, H, W)
        model inputs, (k,) no-data fractions). Only coordinates are made here; windows are
        read when asked for (``search/refine.py`` asks for a few cells' worth per query)."""
        fine = make_grid(self.geo, self.cand.window_m, self.cand.step_m / divisions)
        return fine, self.checked_windows(fine, size_hw)

    def checked_windows(
        self, grid: CandidateGrid, size_hw: tuple[int, int]
    ) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """A source over every window of ``grid`` on this map, turned by ``turn_deg``: grid
        numbers (k,) -> ((k, 1, H, W) model inputs, (k,) no-data fractions; 0 for a PNG map)."""
        turn = self.turn_deg
        if self.raster is None:
            if turn:
                windows = turned_orbital_windows(self.pixels, grid, size_hw, turn)
            else:
                windows = orbital_windows(self.pixels, grid, size_hw)
            return lambda ids: (windows(ids), np.zeros(len(ids)))
        if not turn:
            return checked_raster_windows(self.raster, grid, size_hw)
        raster = self.raster

        def read(ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            crops, nodata = turned_raster_crops(raster, grid, np.asarray(ids, np.int64), turn)
            return model_inputs(crops, size_hw), nodata

        return read

    def turned(self, turn_deg: float, size_hw: tuple[int, int]) -> MapCandidates:
        """The same candidates with every window turned counter-clockwise by ``turn_deg`` about
        its centre, resampled from the map (``search/sun_rotation.py``; a GeoTIFF read by tiles
        one box per window); the index fingerprint names the turn. The scored windows stay those
        the unturned scan kept."""
        turned = dataclasses.replace(
            self, grid={**self.grid, "turn_deg": float(turn_deg)}, turn_deg=float(turn_deg)
        )
        source, keep = turned.checked_windows(self.cand, size_hw), self.kept

        def windows(positions: np.ndarray) -> np.ndarray:
            return source(positions if keep is None else keep[positions])[0]

        return dataclasses.replace(turned, windows=windows)

    @property
    def crs(self) -> Any:
        return None if self.raster is None else self.raster.crs

    def report(self, size_hw: tuple[int, int]) -> dict[str, Any]:
        """Keys of ``localise.json`` on the map: resampling, skipped windows, the frame."""
        frame: dict[str, Any] = {"crs": None, "units": "metre", "axes": PNG_FRAME}
        if self.crs is not None:
            frame = {
                "crs": self.crs.name,
                "units": self.crs.units,
                "axes": "x_m, y_m (= crs_x, crs_y): easting, northing in the CRS, metres",
                "crs_wkt": self.crs.wkt,
            }
        return {
            "resampling": resampling(self.geo.res_m, self.cand.window_m, size_hw),
            "skipped_nodata": self.skipped,
            "nodata_max_fraction": NODATA_MAX_FRACTION,
            "frame": frame,
        }


def map_candidates(
    map_path: str | Path,
    geo_path: str | Path | None,
    window_m: float,
    step_m: float,
    size_hw: tuple[int, int],
    dtm_path: str | Path | None = None,
    progress: bool = True,
) -> MapCandidates:
    """The windows of ``window_m`` every ``step_m`` over the map; InputError for a bad map.

    A GeoTIFF map is used as one unless a sidecar is given (``geo_path``) or lies beside it.
    ``dtm_path`` (a GeoTIFF) is opened and checked against the map's CRS before any work.
    """
    from planet_nn.base.georaster import GeoRaster, is_geotiff, open_dtm

    if geo_path is None and is_geotiff(map_path) and not Path(map_path).with_suffix(".json").is_file():
        raster = GeoRaster(map_path, "map")
        dtm = open_dtm(dtm_path, raster.crs) if dtm_path is not None else None
        cand = make_grid(raster.geo, window_m, step_m)
        sha, nodata = scan_windows(raster, cand, progress)
        keep, skipped = kept_windows(nodata, f"the map {map_path}")
        rows, cols = cand.shape
        grid = {
            "window_m": window_m,
            "step_m": float(step_m),
            "rows": rows,
            "cols": cols,
            "geo": raster.geo.to_json(),
            "crs": raster.crs.wkt,
            "nodata_max_fraction": NODATA_MAX_FRACTION,
        }
        windows = raster_windows(raster, cand, keep, size_hw)
        xy_m = cand.xy_m[keep]
        return MapCandidates(raster.geo, cand, grid, xy_m, sha, windows, skipped, raster, dtm, keep)
    from planet_nn.base.pixels import read_map

    image, geo = read_map(map_path, geo_path)
    if dtm_path is not None:
        open_dtm(dtm_path, None)  # refuses: a PNG map has no CRS to check the DTM against
    cand = make_grid(geo, window_m, step_m)
    rows, cols = cand.shape
    grid = {"window_m": window_m, "step_m": float(step_m), "rows": rows, "cols": cols, "geo": geo.to_json()}
    return MapCandidates(geo, cand, grid, cand.xy_m, image, orbital_windows(image, cand, size_hw), 0)


def add_map_coordinates(top: list[dict[str, Any]], maps: MapCandidates) -> dict[str, Any]:
    """Give each place of ``top`` its CRS coordinates, latitude / longitude and DTM height.

    Returns the description of the latitude / longitude (datum, body), empty without a CRS.
    """
    if maps.crs is None or not top:
        return {}
    from planet_nn.base.georaster import lat_lon, sample_heights

    xy = np.array([[t["x_m"], t["y_m"]] for t in top], np.float64)
    geodetic = lat_lon(maps.crs, xy)
    heights = sample_heights(maps.dtm, xy) if maps.dtm is not None else None
    for k, t in enumerate(top):
        t["crs_x"], t["crs_y"] = t["x_m"], t["y_m"]
        if geodetic is not None:
            t["lat_deg"], t["lon_deg"] = float(geodetic[0][k]), float(geodetic[1][k])
        if heights is not None:
            t["z_m"] = heights[k]
    if geodetic is None:
        return {"lat_lon": None}
    return {"lat_lon": {"units": "degree", **geodetic[2]}}
