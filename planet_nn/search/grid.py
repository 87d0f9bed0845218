"""The candidate grid: square windows at regular steps over a region of a north-up map.

Candidates are numbered row-major: row 0 is the northernmost row of centres, column 0 the
westernmost, matching the map's own pixel order, so ``scores.reshape(grid.shape)`` is a
north-up score map.

numpy and OpenCV only: the rover runtime cuts its windows here too. The torch tensors a
torch model takes come from ``planet_nn.search.torch_index``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import cv2
import numpy as np

from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import DataError, InputError

Region = tuple[float, float, float, float]  # (x_min, y_min, x_max, y_max) metres


@dataclasses.dataclass(frozen=True)
class CandidateGrid:
    """Centres of the candidate windows, in map metres."""

    geo: MapGeo  # the map the windows are cut from
    window_m: float  # side of each window, metres
    step_m: float  # spacing of the centres, metres
    x_m: np.ndarray  # (cols,) float64 centre x of each column, west to east
    y_m: np.ndarray  # (rows,) float64 centre y of each row, north to south

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the score map."""
        return (len(self.y_m), len(self.x_m))

    def __len__(self) -> int:
        return len(self.x_m) * len(self.y_m)

    @property
    def xy_m(self) -> np.ndarray:
        """(N, 2) float64 centres (x, y), row-major."""
        return row_major(self.x_m, self.y_m)

    @property
    def region(self) -> Region:
        """Bounds covered by the windows (x_min, y_min, x_max, y_max)."""
        h = self.window_m / 2
        return (self.x_m[0] - h, self.y_m[-1] - h, self.x_m[-1] + h, self.y_m[0] + h)

    def params(self) -> dict:
        """Plain description used in index fingerprints and metadata."""
        return {
            "window_m": float(self.window_m),
            "step_m": float(self.step_m),
            "x0_m": float(self.x_m[0]),
            "y0_m": float(self.y_m[0]),
            "rows": self.shape[0],
            "cols": self.shape[1],
            "geo": self.geo.to_json(),
        }


def make_grid(
    geo: MapGeo, window_m: float = 50.0, step_m: float = 5.0, region: Region | None = None
) -> CandidateGrid:
    """Windows of ``window_m`` every ``step_m`` whose squares lie inside ``region`` (default: the map).

    The first window touches the region's north-west corner; the grid covers as many steps
    as fit. Thesis: 1.05 km at 50 m / 5 m -> 201 x 201 = 40,401 candidates.
    """
    if not step_m > 0:
        raise InputError(f"grid step must be positive (e.g. 5 m), got {step_m}")
    if not window_m > 0:
        raise InputError(f"window size must be positive (e.g. 50 m), got {window_m}")
    mx0, my0, mx1, my1 = geo.bounds
    if min(mx1 - mx0, my1 - my0) < window_m - 1e-6:
        raise InputError(
            f"the map ({mx1 - mx0:.1f} m x {my1 - my0:.1f} m) is smaller than one {window_m:g} m window; "
            "use a larger map or a smaller grid.window_m"
        )
    x0, y0, x1, y1 = region if region is not None else geo.bounds
    eps = 1e-6 * max(1.0, window_m)
    if x1 <= x0 or y1 <= y0:
        raise InputError(f"search region {region} is empty; give (x_min, y_min, x_max, y_max) with min < max")
    if x0 < mx0 - eps or y0 < my0 - eps or x1 > mx1 + eps or y1 > my1 + eps:
        raise InputError(
            f"search region x in [{x0:.1f}, {x1:.1f}], y in [{y0:.1f}, {y1:.1f}] m is outside the map "
            f"x in [{mx0:.1f}, {mx1:.1f}], y in [{my0:.1f}, {my1:.1f}] m; choose a region inside it"
        )
    if min(x1 - x0, y1 - y0) < window_m - eps:
        raise InputError(
            f"search region ({x1 - x0:.1f} m x {y1 - y0:.1f} m) is smaller than one {window_m:g} m window"
        )
    x_m, y_m = centre_axes((x0, y0, x1, y1), window_m, step_m)
    return CandidateGrid(geo=geo, window_m=float(window_m), step_m=float(step_m), x_m=x_m, y_m=y_m)


def centre_axes(region: Region, window_m: float, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(cols,) x west to east and (rows,) y north to south of the windows of ``window_m`` every
    ``step_m`` that fit inside ``region``, the first touching its north-west corner (float64 m)."""
    x0, y0, x1, y1 = region
    cols = int(np.floor((x1 - x0 - window_m) / step_m + 1e-9)) + 1
    rows = int(np.floor((y1 - y0 - window_m) / step_m + 1e-9)) + 1
    x_m = x0 + window_m / 2 + step_m * np.arange(cols, dtype=np.float64)
    y_m = y1 - window_m / 2 - step_m * np.arange(rows, dtype=np.float64)
    return x_m, y_m


def row_major(x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """(rows * cols, 2) float64 centres (x, y), row 0 first: the candidates' numbering."""
    xx, yy = np.meshgrid(x_m, y_m)
    return np.stack([xx.ravel(), yy.ravel()], axis=1)


def centred_region(geo: MapGeo, size_m: float | None) -> Region:
    """A square region of side ``size_m`` centred on the map (the whole map for None)."""
    if size_m is None:
        return geo.bounds
    from planet_nn.data.blocks import centred_square

    return centred_square(geo.bounds, size_m)


def zone_region(geo: MapGeo, margin_m: float) -> Region:
    """The zone proper: the orbital map's bounds less its margin."""
    x0, y0, x1, y1 = geo.bounds
    return (x0 + margin_m, y0 + margin_m, x1 - margin_m, y1 - margin_m)


def select_queries(xy_m: np.ndarray, bounds: Region, window_m: float, count: int, seed: int) -> np.ndarray:
    """Up to ``count`` location rows of (L, 2) ``xy_m`` whose ``window_m`` window lies inside
    ``bounds``, drawn with ``seed``, sorted: the queries of an evaluation (and of training's
    search validation, which must draw the same ones)."""
    x0, y0, x1, y1 = bounds
    h = window_m / 2
    inside = np.flatnonzero(
        (xy_m[:, 0] - h >= x0) & (xy_m[:, 0] + h <= x1) & (xy_m[:, 1] - h >= y0) & (xy_m[:, 1] + h <= y1)
    )
    if len(inside) == 0:
        raise DataError(
            f"no location's {window_m:g} m window lies in the region {bounds}; use a larger region"
        )
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(inside, size=min(count, len(inside)), replace=False))


def window_pixels(grid: CandidateGrid) -> tuple[np.ndarray, np.ndarray, int]:
    """Top-left pixel rows (N,), columns (N,) and the common side in pixels of every window."""
    xy = grid.xy_m
    n = int(round(grid.window_m / grid.geo.res_m))
    res = grid.geo.res_m
    j0 = np.rint((xy[:, 0] - grid.window_m / 2 - grid.geo.x_min_m) / res).astype(np.int64)
    i0 = np.rint((grid.geo.y_max_m - (xy[:, 1] + grid.window_m / 2)) / res).astype(np.int64)
    i0 = np.clip(i0, 0, grid.geo.height_px - n)
    j0 = np.clip(j0, 0, grid.geo.width_px - n)
    return i0, j0, n


def crop_windows(image: np.ndarray, grid: CandidateGrid, indices: np.ndarray) -> np.ndarray:
    """(k, n, n) crops of a (H, W) map image at candidates ``indices`` (native resolution)."""
    if image.shape[:2] != (grid.geo.height_px, grid.geo.width_px):
        raise InputError(
            f"map image is {image.shape[:2]} but its georeference says "
            f"{(grid.geo.height_px, grid.geo.width_px)}; use the map's own sidecar"
        )
    i0, j0, n = window_pixels(grid)
    return np.stack([image[i0[k] : i0[k] + n, j0[k] : j0[k] + n] for k in indices])


def model_inputs(windows: np.ndarray, size_hw: tuple[int, int]) -> np.ndarray:
    """(k, h, w) grey windows -> (k, 1, H, W) float32 model inputs; uint8 is scaled to [0, 1].

    ``cv2.INTER_AREA`` is the anti-aliased shrink (the orbital 0.22 m/px window of 227 px
    becomes the 224 px input); windows already of the input size are copied as they are.
    """
    h, w = size_hw
    out = np.empty((len(windows), h, w), np.float32)
    for k, win in enumerate(windows):
        out[k] = win if win.shape == (h, w) else cv2.resize(win, (w, h), interpolation=cv2.INTER_AREA)
    scale = 255.0 if windows.dtype == np.uint8 else 1.0
    return (out / scale)[:, None]


def orbital_windows(
    image: np.ndarray, grid: CandidateGrid, size_hw: tuple[int, int]
) -> Callable[[np.ndarray], np.ndarray]:
    """A candidate source: indices (k,) -> (k, 1, H, W) float32 windows of the map image."""

    def candidates(indices: np.ndarray) -> np.ndarray:
        return model_inputs(crop_windows(image, grid, indices), size_hw)

    return candidates
