"""Figures of the evaluation (matplotlib, Agg backend, no global pyplot state).

- :func:`plot_best_n`: Best N against d with shaded spread, one panel per region (thesis
  fig. 4.10), axes in metres and ranks plus % of region length and % of candidates;
- :func:`plot_topn_overlay`: query, its true orbital crop and the map with the truth and
  the top-N squares (thesis fig. 4.9);
- :func:`plot_heatmap`: a query's score map over the candidate grid;
- :func:`plot_top1_map`: the map with every query's truth and where each method's top-1 lies;
- :func:`plot_error_cdf`: the distribution of each method's localisation error (v1 table);
- :func:`plot_tracks`: the hybrid search's refinement of each candidate on the map (v1).

Each writes a PNG atomically and returns its path.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from planet_nn.fileio import write_bytes_atomic

COLOURS = {
    "model": "tab:blue",
    "sad": "tab:orange",
    "ssd": "tab:green",
    "ncc": "tab:purple",
    "random": "tab:gray",
    "v0": "tab:cyan",
    "v1_first": "tab:olive",
    "v1_offset": "tab:pink",
    "v1_hybrid": "tab:red",
}


def _save(fig: Figure, path: str | os.PathLike, dpi: int = 110) -> Path:
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return write_bytes_atomic(path, buf.getvalue())


def plot_best_n(
    panels: Sequence[dict], path: str | os.PathLike, title: str = "Best N within distance d"
) -> Path:
    """One panel per region; each panel is a dict with

    ``title``, ``region_length_m``, ``n_candidates`` and ``curves``: method -> dict with
    ``distances_m`` (D,), ``best_n_mean`` (D,), ``best_n_std`` (D,) (None where undefined).
    """
    fig = Figure(figsize=(7.5, 4.4 * len(panels)), layout="constrained")
    for p, panel in enumerate(panels):
        ax = fig.add_subplot(len(panels), 1, p + 1)
        length, n_cand = float(panel["region_length_m"]), float(panel["n_candidates"])
        for name, c in panel["curves"].items():
            d = np.asarray(c["distances_m"], np.float64)
            m = np.array([np.nan if v is None else v for v in c["best_n_mean"]], np.float64)
            s = np.array([np.nan if v is None else v for v in c["best_n_std"]], np.float64)
            colour = COLOURS.get(name)
            ax.plot(d, m, "-o", ms=3, color=colour, label=name)
            ax.fill_between(d, np.maximum(m - s, 1), m + s, color=colour, alpha=0.18, linewidth=0)
        ax.set_xlabel("distance d from the true location (m)")
        ax.set_ylabel("Best N (rank of best candidate within d)")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.set_title(f"{panel['title']}  ({int(n_cand)} candidates, {length:g} m region)")
        top = ax.secondary_xaxis(
            "top", functions=(lambda x, L=length: 100 * x / L, lambda q, L=length: q * L / 100)
        )
        top.set_xlabel("d (% of region length)")
        right = ax.secondary_yaxis(
            "right", functions=(lambda y, n=n_cand: 100 * y / n, lambda q, n=n_cand: q * n / 100)
        )
        right.set_ylabel("Best N (% of candidates)")
        ax.legend(loc="upper right", fontsize=8, title="method (mean, shaded = 1 std)", title_fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def plot_topn_overlay(
    items: Sequence[dict],
    map_image: np.ndarray,
    extent_m: tuple[float, float, float, float],
    window_m: float,
    path: str | os.PathLike,
    title: str = "Top-N matches",
    frame: str | None = None,
) -> Path:
    """One row per query: the query, its true orbital crop, the map region with squares.

    ``map_image`` (H, W) covers ``extent_m`` = (x_min, x_max, y_min, y_max); each item holds
    ``query`` (h, w), ``truth_crop`` (h, w), ``truth_xy_m`` (2,), ``top_xy_m`` (n, 2), ``label``.
    ``frame`` names the map's frame on its axes (a CRS name, "world frame").
    """
    fig = Figure(figsize=(12, 3.9 * len(items)), layout="constrained")
    h = window_m / 2
    for r, it in enumerate(items):
        ax_q, ax_t, ax_m = (fig.add_subplot(len(items), 3, 3 * r + k + 1) for k in range(3))
        ax_q.imshow(it["query"], cmap="gray", extent=(-h, h, -h, h))
        ax_q.set_title(f"query {it.get('label', r)}: top-down (50 m)" if window_m == 50 else "query")
        ax_t.imshow(it["truth_crop"], cmap="gray", extent=(-h, h, -h, h))
        ax_t.set_title("true orbital crop")
        for ax in (ax_q, ax_t):
            ax.set_xlabel("m east")
            ax.set_ylabel("m north")
        ax_m.imshow(map_image, cmap="gray", extent=extent_m)
        tx, ty = it["truth_xy_m"]
        truth = Rectangle(
            (tx - h, ty - h), window_m, window_m, fc="0.55", ec="0.9", lw=2, alpha=0.75, label="truth"
        )
        ax_m.add_patch(truth)
        for k, (x, y) in enumerate(np.asarray(it["top_xy_m"])):
            ax_m.add_patch(
                Rectangle(
                    (x - h, y - h),
                    window_m,
                    window_m,
                    fill=False,
                    ec="white",
                    lw=1.2,
                    label="top N" if k == 0 else None,
                )
            )
            ax_m.text(x - h + 1, y + h - 1, str(k + 1), color="yellow", fontsize=7, va="top")
        ax_m.set_xlim(extent_m[0], extent_m[1])
        ax_m.set_ylim(extent_m[2], extent_m[3])
        where = f", {frame}" if frame else ""
        ax_m.set_xlabel(f"x east (m{where})")
        ax_m.set_ylabel(f"y north (m{where})")
        ax_m.set_title(f"map: truth (grey) and top {len(it['top_xy_m'])} (white)")
        ax_m.legend(loc="lower right", fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def plot_heatmap(
    score_map: np.ndarray,
    x_m: np.ndarray,
    y_m: np.ndarray,
    path: str | os.PathLike,
    truth_xy_m: Sequence[float] | None = None,
    top_xy_m: np.ndarray | None = None,
    title: str = "score map",
) -> Path:
    """(rows, cols) scores over centres ``x_m`` (cols,) and ``y_m`` (rows, north to south)."""
    fig = Figure(figsize=(6, 5), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    step_x = (x_m[1] - x_m[0]) if len(x_m) > 1 else 1.0
    step_y = (y_m[0] - y_m[1]) if len(y_m) > 1 else 1.0
    extent = (x_m[0] - step_x / 2, x_m[-1] + step_x / 2, y_m[-1] - step_y / 2, y_m[0] + step_y / 2)
    im = ax.imshow(score_map, extent=extent, cmap="viridis", origin="upper")
    fig.colorbar(im, ax=ax, label="score (higher = better match)")
    if top_xy_m is not None and len(top_xy_m):
        ax.plot(np.asarray(top_xy_m)[:, 0], np.asarray(top_xy_m)[:, 1], "w+", ms=6, label="top N")
    if truth_xy_m is not None:
        ax.plot([truth_xy_m[0]], [truth_xy_m[1]], "rx", ms=9, mew=2, label="truth")
    ax.set_xlabel("candidate centre x east (m)")
    ax.set_ylabel("candidate centre y north (m)")
    ax.set_title(title)
    if truth_xy_m is not None or top_xy_m is not None:
        ax.legend(loc="lower right", fontsize=8)
    return _save(fig, path)


def plot_top1_map(
    map_image: np.ndarray,
    extent_m: tuple[float, float, float, float],
    truth_xy_m: np.ndarray,
    top1_xy_m: dict[str, np.ndarray],
    path: str | os.PathLike,
    within_m: float = 5.0,
    title: str = "true and found positions",
) -> Path:
    """One panel per method: the map (``extent_m`` = (x_min, x_max, y_min, y_max)), each
    query's truth (dot) joined to its top-1 candidate; green where within ``within_m``.

    ``truth_xy_m`` (Q, 2); ``top1_xy_m`` {method: (Q, 2)}, metres, x east, y north.
    """
    methods = list(top1_xy_m)
    fig = Figure(figsize=(4.6 * len(methods), 4.8), layout="constrained")
    truth = np.asarray(truth_xy_m, np.float64)
    for k, method in enumerate(methods):
        ax = fig.add_subplot(1, len(methods), k + 1)
        ax.imshow(map_image, cmap="gray", extent=extent_m)
        found = np.asarray(top1_xy_m[method], np.float64)
        hit = np.hypot(*(found - truth).T) <= within_m
        for (tx, ty), (fx, fy), ok in zip(truth, found, hit, strict=True):
            ax.plot([tx, fx], [ty, fy], color="lime" if ok else "red", lw=0.6, alpha=0.7)
        ax.scatter(truth[:, 0], truth[:, 1], s=6, c="cyan", label="truth", zorder=3)
        ax.scatter(found[~hit, 0], found[~hit, 1], s=6, c="red", marker="x", label="top-1", zorder=3)
        ax.set_xlim(extent_m[0], extent_m[1])
        ax.set_ylim(extent_m[2], extent_m[3])
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        ax.set_title(f"{method}: {int(hit.sum())}/{len(hit)} top-1 within {within_m:g} m", fontsize=9)
        ax.legend(loc="lower right", fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def plot_error_cdf(
    errors_m: dict[str, Sequence[float]],
    path: str | os.PathLike,
    radii_m: Sequence[float] = (2.0, 5.0, 10.0),
    title: str = "localisation error",
) -> Path:
    """Fraction of queries with an error of at most x metres, one curve per method.

    ``errors_m`` {method: (Q,) errors in metres}; dashed lines mark ``radii_m``.
    """
    fig = Figure(figsize=(7.0, 4.4), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    top = 1.0
    for name, err in errors_m.items():
        e = np.sort(np.asarray(err, np.float64))
        if not len(e):
            continue
        top = max(top, float(e[-1]))
        frac = np.arange(1, len(e) + 1) / len(e)
        ax.step(
            np.concatenate([[0.0], e]),
            np.concatenate([[0.0], frac]),
            where="post",
            color=COLOURS.get(name),
            label=name,
        )
    for r in radii_m:
        ax.axvline(r, color="0.6", ls="--", lw=0.8)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlim(0, top * 1.1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("error of the estimate (m, log above 1 m)")
    ax.set_ylabel("fraction of queries with at most this error")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def plot_tracks(
    map_image: np.ndarray,
    extent_m: tuple[float, float, float, float],
    items: Sequence[dict],
    path: str | os.PathLike,
    title: str = "hybrid search: refinement of each candidate",
    view_m: tuple[float, float, float, float] | None = None,
) -> Path:
    """One panel per query: the map (``extent_m`` = (x_min, x_max, y_min, y_max)), the truth,
    and each refined candidate's track: its start (first pass), its steps, its estimate
    (last position + predicted offset); the chosen estimate is ringed.

    Each item holds ``truth_xy_m`` (2,), ``estimate_xy_m`` (2,), ``label`` and ``tracks``:
    a list of dicts with ``path_xy_m`` (T, 2) and ``estimate_xy_m`` (2,), best first.
    ``view_m`` (x_min, x_max, y_min, y_max): the part of the map shown (default: all of it).
    """
    x_lo, x_hi, y_lo, y_hi = view_m or extent_m
    n = max(1, len(items))
    fig = Figure(figsize=(5.2 * n, 5.4), layout="constrained")
    colours = ["tab:red", "tab:orange", "tab:olive", "tab:purple", "tab:brown", "tab:pink", "tab:gray"]
    for k, it in enumerate(items):
        ax = fig.add_subplot(1, n, k + 1)
        ax.imshow(map_image, cmap="gray", extent=extent_m)
        for t, track in enumerate(it["tracks"]):
            c = colours[t % len(colours)]
            p = np.asarray(track["path_xy_m"], np.float64)
            e = np.asarray(track["estimate_xy_m"], np.float64)
            ax.plot(p[:, 0], p[:, 1], "-", color=c, lw=1.2, marker=".", ms=5)
            ax.plot([p[-1, 0], e[0]], [p[-1, 1], e[1]], ":", color=c, lw=1.2)
            ax.plot(
                p[0, 0], p[0, 1], "s", mfc="none", mec=c, ms=7, label="start (first pass)" if t == 0 else None
            )
            ax.plot(e[0], e[1], "x", color=c, ms=7, mew=2, label="estimate (+ offset)" if t == 0 else None)
        tx, ty = it["truth_xy_m"]
        ax.plot(tx, ty, "*", color="cyan", ms=13, mec="k", label="truth")
        ex, ey = it["estimate_xy_m"]
        ax.plot(ex, ey, "o", mfc="none", mec="yellow", ms=14, mew=1.5, label="chosen")
        ax.set_xlim(x_lo, x_hi)
        ax.set_ylim(y_lo, y_hi)
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        err = float(np.hypot(ex - tx, ey - ty))
        ax.set_title(f"{it.get('label', k)}: error {err:.1f} m", fontsize=9)
        ax.legend(loc="lower right", fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)
