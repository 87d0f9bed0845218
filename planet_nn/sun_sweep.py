"""``planet-nn sunsweep RUN... --labels A B --out F.png``: each model's result per world against its sun.

A sets evaluation of a suite whose worlds each have their own sun (``configs/search/
eval_sunsweep_tiny.yaml``) writes a per-world table: every member's result beside its orbital
sun. This command draws, for several such evaluations (one model each), R@1 within 5 m and
Best N @ 10 m (% of the candidates) of every world against its sun's elevation, one line per
model, with the random ranking's Best N over those worlds dotted (the mean over the sets that
have per-world rows). The plotted numbers go beside the PNG (``.json``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from planet_nn.errors import DataError, InputError
from planet_nn.fileio import write_json_atomic
from planet_nn.trend import METRICS, load_sets

OUT_IS_FILE = True  # --out names the PNG (the CLI checks its folder before any work)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "runs", nargs="+", help="sets evaluation folders (or their results.json), one model each"
    )
    parser.add_argument(
        "--labels", nargs="+", default=None, help="a legend label per run (default: its folder)"
    )
    parser.add_argument("--out", required=True, help="PNG to write (its numbers beside it, .json)")


def collect(runs: list[str], labels: list[str] | None = None) -> dict[str, Any]:
    """Per run: (sun elevation deg, R@1 5 m, Best N @10 m %) of every world of every set, by elevation."""
    labels = labels or [Path(r).name for r in runs]
    if len(labels) != len(runs):
        raise InputError(f"{len(runs)} runs but {len(labels)} --labels: give one label per run")
    models = []
    for run, label in zip(runs, labels, strict=True):
        sets = load_sets(run)["sets"]
        points = [
            (row["orbital_sun"]["elevation_deg"], *(row[key] for key, _ in METRICS))
            for s in sets.values()
            for row in s.get("per_world", [])
            if row.get("orbital_sun")
        ]
        if not points:
            raise DataError(
                f"{run} has no per-world rows with a sun: evaluate a suite of several worlds "
                "(e.g. configs/search/eval_sunsweep_tiny.yaml)"
            )
        points.sort()
        swept = [s for s in sets.values() if s.get("per_world")]  # not the one-world reference set
        random = [s["methods"]["random"]["best_n_10m_pct"] for s in swept if "random" in s["methods"]]
        models.append(
            {
                "run": str(run),
                "label": label,
                "sun_elevation_deg": [p[0] for p in points],
                **{key: [p[k + 1] for p in points] for k, (key, _) in enumerate(METRICS)},
                "random_best_n_10m_pct": sum(random) / len(random) if random else None,
            }
        )
    return {"models": models}


def plot_sun_sweep(sweep: dict[str, Any], path: str | Path) -> Path:
    """Two panels (R@1, Best N @ 10 m) against the sun's elevation, one line per model."""
    from matplotlib.figure import Figure

    from planet_nn.viz import _save

    fig = Figure(figsize=(11, 4.2), layout="constrained")
    for p, (key, label) in enumerate(METRICS):
        ax = fig.add_subplot(1, 2, p + 1)
        for k, m in enumerate(sweep["models"]):
            ax.plot(m["sun_elevation_deg"], m[key], "-o", ms=4, color=f"C{k}", label=m["label"])
            if key == "best_n_10m_pct" and m["random_best_n_10m_pct"] is not None:
                ax.axhline(m["random_best_n_10m_pct"], color=f"C{k}", ls=":", lw=0.9, alpha=0.7)
        ax.set_xlabel("sun elevation, deg (the orbital map's and the rover's)")
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, title="one point per world; dotted: random", title_fontsize=7)
    fig.suptitle("each world's result against its sun")
    return _save(fig, path)


def run(args: argparse.Namespace) -> int:
    sweep = collect(args.runs, args.labels)
    out = plot_sun_sweep(sweep, args.out)
    write_json_atomic(out.with_suffix(".json"), sweep)
    print(f"wrote {out} and {out.with_suffix('.json')}")
    return 0
