"""``planet-nn trend RUN... --x 8 16 24 48``: several evaluations of the same sets, one figure.

An ablation (training worlds, steps, ...) is several sets evaluations (``planet-nn evaluate
--config configs/search/eval_heldout_tiny.yaml``) of one model each. This command reads their
``results.json`` and draws, per set, R@1 within 5 m and Best N @ 10 m (% of the set's
candidates) against the value ``--x`` gives each run, with the issue-10 targets of the
evaluation config where it has them (R@1 at ``target_recall_ratio`` x the first set's, the
in-distribution one; Best N at ``target_best_n_10m_pct``) and the baselines (NCC, random) of
the last run that scored them. The plotted numbers go beside the PNG (``--out`` with ``.json``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from planet_nn.comparison import load_results
from planet_nn.errors import DataError, InputError
from planet_nn.fileio import write_json_atomic

METRICS = (
    ("recall@1_5m", "R@1 within 5 m (share of queries)"),
    ("best_n_10m_pct", "Best N @ 10 m (% of candidates)"),
)
BASELINES = ("ncc", "random")
OUT_IS_FILE = True  # --out names the PNG (the CLI checks its folder before any work)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("runs", nargs="+", help="sets evaluation folders (or their results.json), in x order")
    parser.add_argument(
        "--x", type=float, nargs="+", required=True, help="the x value of each run (e.g. 8 16 24 48)"
    )
    parser.add_argument("--xlabel", default="training worlds", help="what x is (default: training worlds)")
    parser.add_argument("--method", default="model", help="method plotted for each run (default: model)")
    parser.add_argument("--out", required=True, help="PNG to write (its numbers beside it, .json)")


def load_sets(run: str | Path) -> dict[str, Any]:
    """The ``results.json`` of a sets evaluation: {"config": ..., "sets": {name: {...}}}."""
    folder, results = load_results(run)
    if not isinstance(results.get("sets"), dict):
        raise DataError(f"{folder} is not a sets evaluation (no 'sets'): run evaluate with a sets config")
    return results


def collect(runs: list[str], xs: list[float], method: str) -> dict[str, Any]:
    """The plotted numbers: per set, each metric of ``method`` against x, and the baselines."""
    if len(runs) != len(xs):
        raise InputError(f"{len(runs)} runs but {len(xs)} values of --x: give one x per run")
    results = [load_sets(r) for r in runs]
    names = list(results[0]["sets"])
    for run, res in zip(runs, results, strict=True):
        missing = [n for n in names if n not in res["sets"]]
        if missing:
            raise DataError(f"{run} lacks the set(s) {missing} of {runs[0]}: compare runs of one config")
        if any(method not in res["sets"][n]["methods"] for n in names):
            raise DataError(f"{run} has no '{method}' rows; pick --method among its methods")
    sets: dict[str, Any] = {}
    for name in names:
        rows = [res["sets"][name]["methods"][method] for res in results]
        baselines = {}  # from the last run that scored each (model-only runs skip them)
        for b in BASELINES:
            scored = [res["sets"][name]["methods"][b] for res in results if b in res["sets"][name]["methods"]]
            if scored:
                baselines[b] = {key: scored[-1][key] for key, _ in METRICS}
        sets[name] = {**{key: [row[key] for row in rows] for key, _ in METRICS}, "baselines": baselines}
    config = results[-1].get("config", {})
    return {
        "runs": [str(r) for r in runs],
        "x": list(xs),
        "method": method,
        "targets": {k: config.get(k) for k in ("target_recall_ratio", "target_best_n_10m_pct")},
        "sets": sets,
    }


def plot_trend(trend: dict[str, Any], path: str | Path, xlabel: str) -> Path:
    """Two panels (R@1, Best N @ 10 m): one line per set against x, targets dashed, baselines dotted."""
    from matplotlib.figure import Figure

    from planet_nn.viz import _save

    fig = Figure(figsize=(11, 4.2), layout="constrained")
    xs, targets = trend["x"], trend["targets"]
    first = next(iter(trend["sets"].values()))
    for p, (key, label) in enumerate(METRICS):
        ax = fig.add_subplot(1, 2, p + 1)
        for k, (name, s) in enumerate(trend["sets"].items()):
            colour = f"C{k}"
            ax.plot(xs, s[key], "-o", ms=4, color=colour, label=name)
            for b, style in zip(BASELINES, (":", (0, (1, 4))), strict=True):
                if b in s["baselines"]:
                    ax.axhline(s["baselines"][b][key], color=colour, ls=style, lw=0.9, alpha=0.7)
        if key == "recall@1_5m" and targets.get("target_recall_ratio"):
            ratio = targets["target_recall_ratio"]
            goal = [ratio * v for v in first[key]]
            ax.plot(xs, goal, "--", color="black", lw=1, label=f"target: {ratio:g} x the first set")
        if key == "best_n_10m_pct" and targets.get("target_best_n_10m_pct"):
            ax.axhline(targets["target_best_n_10m_pct"], ls="--", color="black", lw=1, label="target")
        if min(xs) > 0:  # world counts double from run to run
            ax.set_xscale("log", base=2)
        ax.set_xticks(xs, [f"{x:g}" for x in xs])
        ax.set_xlabel(xlabel)
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, title=f"{trend['method']}; dotted: NCC, sparse dots: random", title_fontsize=7)
    fig.suptitle("every set of the evaluation against " + xlabel)
    return _save(fig, path)


def run(args: argparse.Namespace) -> int:
    trend = collect(args.runs, args.x, args.method)
    out = plot_trend(trend, args.out, args.xlabel)
    write_json_atomic(out.with_suffix(".json"), trend)
    print(f"wrote {out} and {out.with_suffix('.json')}")
    return 0
