"""Training curves of a run as a figure, from its ``metrics.jsonl``.

``curves.png`` in the run folder has two panels against the optimiser step: the training
loss (light: every logged record; dark: a running mean) with the validation loss, and the
validation metrics (ROC AUC, accuracy). A run that mines hard negatives
(``data.hard_negatives``) gets a third: the share of the training zone's map windows that
outscore each query's own square at every mining round (mean and median, log scale), the
training zone's Best N. A run with ``train.search_val`` gets one more: the val zone's Best N
from the evaluation's search (mean and median, log scale). The training loop redraws it at every validation;
``planet-nn curves RUN [RUN ...]`` redraws it by hand (several runs: one figure each, or
``--out FILE`` for all of them overlaid, as in an ablation).
"""

from __future__ import annotations

import argparse
import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from planet_nn.errors import DataError, InputError
from planet_nn.fileio import write_bytes_atomic
from planet_nn.train.metrics_log import read_jsonl

CURVES_NAME = "curves.png"
OUT_IS_FILE = True  # --out names the overlay PNG (redrawn in place; the CLI checks its folder)
VAL_METRICS = ("auc", "acc")  # drawn on the right panel when present
SEARCH_METRIC = "search_best_n_pct"  # train.search_val's record: a panel of its own when present


def _series(records: list[dict], split: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    rows = [(r["step"], r[key]) for r in records if r.get("split") == split and r.get(key) is not None]
    if not rows:
        return np.zeros(0), np.zeros(0)
    a = np.asarray(rows, dtype=np.float64)
    return a[:, 0], a[:, 1]


def _running_mean(y: np.ndarray, window: int) -> np.ndarray:
    if len(y) < 2 or window <= 1:
        return y
    c = np.cumsum(np.insert(y, 0, 0.0))
    lo = np.maximum(np.arange(1, len(y) + 1) - window, 0)
    return (c[1:] - c[lo]) / (np.arange(1, len(y) + 1) - lo)


def plot_runs(
    runs: Sequence[str | os.PathLike], out: str | os.PathLike, labels: Sequence[str] | None = None
) -> Path:
    """Draw the curves of one or more run folders into the PNG ``out``; return its path.

    A DataError when a run folder has no ``metrics.jsonl`` record at all.
    """
    labels = list(labels) if labels is not None else [Path(r).name for r in runs]
    all_records = [read_jsonl(Path(run) / "metrics.jsonl") for run in runs]
    for run, records in zip(runs, all_records, strict=True):
        if not records:
            raise DataError(f"{run} holds no metrics.jsonl records; is it a run folder of 'planet-nn train'?")
    mined = any(r.get("split") == "mine" for records in all_records for r in records)
    searched = any(r.get(SEARCH_METRIC) is not None for records in all_records for r in records)
    panels = 2 + mined + searched
    fig = Figure(figsize=(5.0 * panels, 3.8))
    axes = fig.subplots(1, panels)
    ax_loss, ax_val = axes[0], axes[1]
    ax_mine = axes[2] if mined else None
    ax_search = axes[-1] if searched else None
    single = len(runs) == 1
    for k, (records, label) in enumerate(zip(all_records, labels, strict=True)):
        colour = f"C{k}"
        if mined:
            mine_series = (("mine_rank_pct", "o-", "mean"), ("mine_rank_pct_median", "s--", "median"))
            for key, style, kind in mine_series:
                s, y = _series(records, "mine", key)
                if len(s):
                    ax_mine.plot(s, y, style, color=colour, ms=3, label=f"{label} {kind}")
        if searched:
            search_series = ((SEARCH_METRIC, "o-", "mean"), (SEARCH_METRIC + "_median", "s--", "median"))
            for key, style, kind in search_series:
                s, y = _series(records, "val", key)
                if len(s):
                    ax_search.plot(s, y, style, color=colour, ms=3, label=f"{label} {kind}")
        s, y = _series(records, "train", "loss")
        if len(s):
            if single:
                ax_loss.plot(s, y, color=colour, alpha=0.25, lw=0.8)
            ax_loss.plot(s, _running_mean(y, 20), color=colour, lw=1.5, label=f"{label} train")
        s, y = _series(records, "val", "loss")
        if len(s):
            ax_loss.plot(s, y, "o--", color=colour, ms=3, lw=1, label=f"{label} val")
        for m, style in zip(VAL_METRICS, ("o-", "s:"), strict=True):
            if single or m == "auc":
                s, y = _series(records, "val", m)
                if len(s):
                    ax_val.plot(
                        s,
                        y,
                        style,
                        color=colour if not single else f"C{VAL_METRICS.index(m)}",
                        ms=3,
                        label=f"{label} val {m}" if not single else f"val {m}",
                    )
    ax_loss.set(xlabel="step", ylabel="loss", title="loss")
    ax_val.set(xlabel="step", ylabel="metric", title="validation", ylim=(0.0, 1.0))
    ax_val.axhline(0.5, color="0.6", lw=0.8, ls=":")
    if searched:
        ax_search.set(
            xlabel="step",
            ylabel="Best N, % of the candidates",
            title="val zone search (lower is better)",
            yscale="log",
        )
    if mined:
        ax_mine.set(
            xlabel="step",
            ylabel="% of far windows above the truth",
            title="training zone, at each mining round",
            yscale="log",
        )
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7)
    if single:
        fig.suptitle(str(runs[0]), fontsize=9)
    fig.tight_layout()
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return write_bytes_atomic(out, buf.getvalue())


def plot_run(run: str | os.PathLike) -> Path:
    """Redraw ``RUN/curves.png`` from ``RUN/metrics.jsonl``."""
    return plot_runs([run], Path(run) / CURVES_NAME)


# ----------------------------------------------------------------------------- command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("runs", nargs="+", help="run folders of 'planet-nn train' (with metrics.jsonl)")
    parser.add_argument(
        "--out", default=None, help="one PNG with all runs overlaid (default: RUN/curves.png for each run)"
    )
    parser.add_argument(
        "--labels", nargs="+", default=None, help="legend names for --out (default: folder names)"
    )


def run(args: argparse.Namespace) -> int:
    for r in args.runs:
        if not Path(r).is_dir():
            raise DataError(f"run folder {r} does not exist")
    if args.labels is not None and len(args.labels) != len(args.runs):
        raise InputError(f"--labels gives {len(args.labels)} names for {len(args.runs)} runs")
    paths = [plot_runs(args.runs, args.out, args.labels)] if args.out else [plot_run(r) for r in args.runs]
    for p in paths:
        print(p)
    return 0
