"""The co-registration figure: checkerboards before and after, and the NCC surfaces."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from planet_nn.analysis.coreg import shift_raster
from planet_nn.viz import _save

NO_DATA_BLUE = colormaps["gray"].with_extremes(bad="#2b4a7a")  # no-data drawn dark blue


def checkerboard(a, a_ok, b, b_ok, squares: int = 8) -> np.ndarray:
    """(H, W) float: squares of ``a`` and ``b`` alternating, each stretched to its own 2-98 %
    range (so two sensors of different brightness compare); NaN where the square's raster
    has no data."""

    def stretch(x, ok):
        lo, hi = np.percentile(x[ok], [2, 98]) if ok.any() else (0.0, 1.0)
        return np.where(ok, np.clip((x - lo) / max(hi - lo, 1e-6), 0, 1), np.nan)

    h, w = a.shape
    i, j = np.mgrid[0:h, 0:w]
    pick = ((i * squares // h) + (j * squares // w)) % 2 == 0
    return np.where(pick, stretch(a, a_ok), stretch(b, b_ok))


def plot_coregistration(path: str | os.PathLike, fixed, fixed_ok, moving, moving_ok, result: dict) -> Path:
    """2 x 2 panel: checkerboard before / after, coarse NCC surface, full-resolution NCC near the peak."""
    offset = result["offset"]
    moved, moved_ok = shift_raster(moving, moving_ok, offset)
    fig = Figure(figsize=(11, 10), layout="constrained")
    axes = fig.subplots(2, 2)
    for ax, (img, title) in zip(
        axes[0],
        [
            (checkerboard(fixed, fixed_ok, moving, moving_ok), "before: fixed / moving (blue: no-data)"),
            (
                checkerboard(fixed, fixed_ok, moved, moved_ok),
                f"after: moving moved by dx={offset.dx:+.2f}, dy={offset.dy:+.2f} px",
            ),
        ],
        strict=True,
    ):
        ax.imshow(img, cmap=NO_DATA_BLUE, vmin=0, vmax=1, interpolation="nearest")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("column (px, east)")
        ax.set_ylabel("row (px, south)")
    conf = result["confidence"]
    scale = 2 ** result["levels"]
    coarse = result["coarse_surface"]
    r = (coarse.shape[0] // 2) * scale
    ax = axes[1, 0]
    half = r + scale / 2
    im = ax.imshow(coarse, extent=(-half, half, half, -half), cmap="viridis")
    ax.plot([offset.dx], [offset.dy], "r+", ms=12, mew=2)
    peaks = f"peak {conf['coarse_peak_ncc']:.3f}, second {conf['coarse_second_peak_ncc']:.3f}"
    ax.set_title(f"masked NCC at 1/{scale} scale ({peaks})", fontsize=10)
    ax.set_xlabel("dx (full-resolution px, + = moving right)")
    ax.set_ylabel("dy (full-resolution px, + = moving down)")
    fig.colorbar(im, ax=ax, label="NCC")
    fine = result["fine_surface"]
    cy, cx = result["fine_centre"]
    k = fine.shape[0] // 2
    ax = axes[1, 1]
    im = ax.imshow(fine, extent=(cx - k - 0.5, cx + k + 0.5, cy + k + 0.5, cy - k - 0.5), cmap="viridis")
    markers = {"ncc": "r+", "phase_correlation": "wx", "ecc": "c1"}
    for name, o in result["methods"].items():
        ax.plot([o.dx], [o.dy], markers[name], ms=12, mew=2, label=f"{name} ({o.dx:+.2f}, {o.dy:+.2f})")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(f"full-resolution NCC near the peak ({conf['peak_ncc']:.3f})", fontsize=10)
    ax.set_xlabel("dx (px)")
    ax.set_ylabel("dy (px)")
    fig.colorbar(im, ax=ax, label="NCC")
    return _save(fig, path)
