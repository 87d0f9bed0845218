"""Crater density by size: cumulative N(>= D) per km^2 from a crater catalogue.

Two catalogues, one statistic:

- a real LROC NAC crop: the labelled boxes of its ``.txt`` (``ID,X,Y,W,H,C_X,CY``, pixels);
  a crater's diameter is the mean of its box's width and height, times the pixel size;
- a synthetic map: the world's own crater list (``World.craters_in``), centres inside the map.

The labels skip craters under 8 px (``SOURCE_README.md``: 4 m at 0.5 m/px) and those a person
did not see (degraded, in shadow), so densities are compared from ``D_MIN_M`` up only and the
real numbers are a lower bound of what is on the ground; the synthetic list holds every
crater drawn, visible or not.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planet_nn.errors import InputError

D_MIN_M = 4.0  # the labelling floor: 8 px at 0.5 m/px
D_BINS_M = (4.0, 8.0, 16.0, 32.0, 64.0)  # cumulative counts N(>= D) at these diameters
MIN_COUNT_FOR_SLOPE = 5


def read_boxes(path: str | Path, res_m: float) -> np.ndarray:
    """(N,) crater diameters in metres from a crop's ``.txt`` of boxes."""
    path = Path(path)
    try:
        rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise InputError(f"{path} is not a crater box list ID,X,Y,W,H,C_X,CY: {exc}") from None
    if rows.size and rows.shape[1] < 5:
        raise InputError(f"{path} has {rows.shape[1]} columns; a crater box list has ID,X,Y,W,H,...")
    return (rows[:, 3] + rows[:, 4]) / 2 * res_m if rows.size else np.zeros(0)


def cumulative_density(diameters_m: np.ndarray, area_km2: float) -> dict:
    """N(>= D) per km^2 at ``D_BINS_M`` and the slope b of N ~ D^-b fitted over the bins with
    at least ``MIN_COUNT_FOR_SLOPE`` craters."""
    d = np.asarray(diameters_m, dtype=np.float64)
    counts = np.array([(d >= b).sum() for b in D_BINS_M])
    density = counts / area_km2
    sel = counts >= MIN_COUNT_FOR_SLOPE
    slope = (
        float(-np.polyfit(np.log(np.array(D_BINS_M)[sel]), np.log(density[sel]), 1)[0])
        if sel.sum() >= 2
        else float("nan")
    )
    return {
        "d_m": list(D_BINS_M),
        "count": counts.tolist(),
        "per_km2": density.tolist(),
        "slope_b": slope,
        "area_km2": area_km2,
    }
