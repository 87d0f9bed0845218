"""Candidate windows of a map read by tiles, never the whole map in memory (numpy only).

A *raster* is anything with ``geo`` (``MapGeo``), ``shape`` (H, W), ``read(i0, j0, h, w)``
-> ((h, w) float32 pixels, (h, w) bool validity) and ``strips()`` -> (i0, raw (h, W), valid
(h, W)) north to south: :class:`planet_nn.base.georaster.GeoRaster` over a GeoTIFF.

1. :func:`scan_windows` streams the map once, strip by strip: the sha256 of its pixels and
   validity (for the index fingerprint) and the no-data fraction of every candidate window;
2. windows with more than ``NODATA_MAX_FRACTION`` of no-data are skipped, not scored;
3. :func:`raster_windows` is the candidate source of the kept windows: a batch is read as one
   box per grid row of windows, then each window is shrunk to the model input
   (``cv2.INTER_AREA`` in :func:`planet_nn.search.grid.model_inputs`);
   :func:`checked_raster_windows` reads any window of a grid with its no-data fraction.

Peak memory is a strip (256 x W by default) plus a batch's boxes, whatever the map's size.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from typing import Any

import numpy as np
from tqdm import tqdm

from planet_nn.errors import InputError
from planet_nn.search.grid import CandidateGrid, model_inputs, window_pixels

NODATA_MAX_FRACTION = 0.5  # a window with more no-data than this is skipped, not scored


def scan_windows(
    raster: Any, grid: CandidateGrid, progress: bool = True, strip_rows: int = 256
) -> tuple[str, np.ndarray]:
    """(sha256 of the pixels and their validity, (N,) no-data fraction of each candidate window).

    One pass over the raster's strips of ``strip_rows`` rows. A window's no-data count is the
    difference of running row sums taken at its top and bottom rows, so only (2 rows, cols)
    counts are kept per grid row.
    """
    rows, cols = grid.shape
    i0, j0, n = window_pixels(grid)
    top, left = i0[::cols], j0[:cols]  # (rows,) first pixel row, (cols,) first pixel column
    wanted = np.unique(np.concatenate([top, top + n]))  # pixel rows at which running sums are kept
    at: dict[int, np.ndarray] = {}
    running = np.zeros(cols, np.int64)  # no-data pixels of each column band, rows above the strip
    height = raster.shape[0]
    h_raw, h_valid = hashlib.sha256(), hashlib.sha256()  # row-major bytes: the same for any strip size
    bar = tqdm(total=height, desc="map scan", unit="row", disable=not progress)
    for s, raw, valid in raster.strips(strip_rows):
        h_raw.update(np.ascontiguousarray(raw).tobytes())
        h_valid.update(np.ascontiguousarray(valid).view(np.uint8).tobytes())
        prefix = np.zeros((len(raw), raw.shape[1] + 1), np.int32)
        np.cumsum(~valid, axis=1, out=prefix[:, 1:])
        bands = (prefix[:, left + n] - prefix[:, left]).astype(np.int64)  # (h, cols)
        below = running + np.concatenate([np.zeros((1, cols), np.int64), np.cumsum(bands, axis=0)])
        for b in wanted[(wanted >= s) & (wanted <= s + len(raw))]:
            at[int(b)] = below[b - s]
        running = below[-1]
        bar.update(len(raw))
    bar.close()
    if len(at) < len(wanted):
        raise InputError(f"the map {raster.path} ended before its last candidate window")
    counts = np.stack([at[int(t) + n] - at[int(t)] for t in top])  # (rows, cols)
    header = f"{raster.dtype}|{raster.shape}|{getattr(raster, 'bits', None)}"
    sha = hashlib.sha256(f"{header}|{h_raw.hexdigest()}|{h_valid.hexdigest()}".encode()).hexdigest()
    return sha, counts.reshape(-1) / float(n * n)


def kept_windows(
    nodata: np.ndarray, what: str, max_fraction: float = NODATA_MAX_FRACTION
) -> tuple[np.ndarray, int]:
    """(indices of the windows to score, how many were skipped); InputError if none is left."""
    keep = np.flatnonzero(nodata <= max_fraction)
    if keep.size == 0:
        raise InputError(
            f"every one of the {len(nodata)} candidate windows of {what} is more than "
            f"{max_fraction:.0%} no-data; search a region of the map that has data"
        )
    return keep, int(len(nodata) - keep.size)


def _read_windows(
    raster: Any, pixels: tuple[np.ndarray, np.ndarray, int], idx: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(k, n, n) float32 native-resolution crops of grid windows ``idx`` (no-data read as 0) and
    their (k,) no-data fractions; ``pixels`` is the grid's ``window_pixels``, computed once per
    source. One box read per grid row of windows."""
    i0, j0, n = pixels
    crops = np.empty((len(idx), n, n), np.float32)
    nodata = np.empty(len(idx), np.float64)
    for row in np.unique(i0[idx]):
        k = np.flatnonzero(i0[idx] == row)
        c0, c1 = int(j0[idx[k]].min()), int(j0[idx[k]].max()) + n
        box, valid = raster.read(int(row), c0, n, c1 - c0)
        for m in k:
            cols = slice(j0[idx[m]] - c0, j0[idx[m]] - c0 + n)
            crops[m], nodata[m] = box[:, cols], 1.0 - valid[:, cols].mean()
    return crops, nodata


def raster_windows(
    raster: Any, grid: CandidateGrid, keep: np.ndarray, size_hw: tuple[int, int]
) -> Callable[[np.ndarray], np.ndarray]:
    """A candidate source over the kept windows: positions (k,) in ``keep`` -> (k, 1, H, W)
    float32 model inputs; no-data pixels read as 0."""
    pixels = window_pixels(grid)

    def candidates(positions: np.ndarray) -> np.ndarray:
        return model_inputs(_read_windows(raster, pixels, keep[positions])[0], size_hw)

    return candidates


def checked_raster_windows(
    raster: Any, grid: CandidateGrid, size_hw: tuple[int, int]
) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """A source over every window of ``grid``, for windows chosen after the scan (the sub-cell
    windows of ``search/refine.py``): indices (k,) -> ((k, 1, H, W) model inputs, (k,) no-data
    fractions), so the caller can skip what the scan would have skipped."""
    pixels = window_pixels(grid)

    def candidates(indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        crops, nodata = _read_windows(raster, pixels, np.asarray(indices, np.int64))
        return model_inputs(crops, size_hw), nodata

    return candidates


def resampling(map_res_m: float, window_m: float, size_hw: tuple[int, int]) -> dict[str, Any]:
    """What the windows go through on their way to the model, for the command's output."""
    n = int(round(window_m / map_res_m))
    model_res_m = window_m / size_hw[1]
    how = "none" if n == size_hw[1] else ("downsampled" if n > size_hw[1] else "upsampled")
    return {
        "map_res_m": float(map_res_m),
        "model_res_m": float(model_res_m),
        "window_px": n,
        "input_px": [int(size_hw[0]), int(size_hw[1])],
        "method": "cv2.INTER_AREA",
        "direction": how,
    }
