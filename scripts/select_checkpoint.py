"""Choose a training run's checkpoint on one or more validation configs.

    python scripts/select_checkpoint.py runs/v0_distil48_mirror96 --mirror \
        --config configs/search/eval_select_tiny.yaml configs/search/eval_select_lowsun_tiny.yaml

Every kept checkpoint of the run (``step_*.pt``, written every ``train.keep_every`` steps) is
exported to ``--work/<step>/model`` and evaluated, the model alone and sun-aligned (with the
test-time mirror under ``--mirror``, and any eval-config overrides of ``--search``, e.g.
``--search sun_align_rotation=exact``), on each config into ``--work/<step>/<config
stem>[_mirror][_<key>-<value>...]``. A checkpoint's score is the mean of ``--metric`` over the configs, each
config the mean over its sets, so every selection family counts once whatever its number of
queries; the lowest wins. Held-out configs are refused. Finished exports and evaluations are
reused: a stopped selection resumes, and a run still training can be scored again as its
checkpoints arrive. Prints a table, writes ``--work/selection.json`` and prints the chosen
checkpoint's line as JSON last.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from planet_nn.config import parse_override
from planet_nn.errors import ConfigError, InputError
from planet_nn.model_selection import evaluated, model_only, refuse_held_out, run_cli


def exported(checkpoint: Path, out: Path) -> Path:
    """``out``, holding the ONNX export of ``checkpoint`` (made if needed)."""
    if not (out / "model_card.json").is_file():
        run_cli(["export", "--checkpoint", str(checkpoint), "--out", str(out), "--force"])
    return out


def set_means(results_dir: Path, metrics: tuple[str, ...]) -> dict[str, float]:
    """Each of ``metrics`` of the model, averaged over the sets of one sets evaluation."""
    sets = json.loads((results_dir / "results.json").read_text())["sets"]
    rows = [entry["methods"]["model"] for entry in sets.values()]
    means = {m: sum(float(r[m]) for r in rows) / len(rows) for m in metrics}
    if not all(math.isfinite(v) for v in means.values()):
        raise InputError(
            f"{results_dir}: {metrics} not finite (no query has a candidate within that distance?); "
            "choose another --metric or a finer grid"
        )
    return means


def search_suffix(mirror: bool, search: tuple[str, ...]) -> str:
    """The evaluation folder's name after the config stem: ``_mirror`` and one ``_key-value`` per
    override, so evaluations searched differently never share a folder."""
    parts = (["mirror"] if mirror else []) + [item.replace("=", "-") for item in search]
    return "".join(f"_{p}" for p in parts)


def score_checkpoint(
    checkpoint: Path, configs: list[str], work: Path, metric: str, mirror: bool, search: tuple[str, ...] = ()
) -> dict:
    """{step, metric, recall@1_5m, per_config} of one checkpoint, evaluated where needed."""
    step_dir = work / checkpoint.stem
    model = exported(checkpoint, step_dir / "model")
    per_config = {}
    for config in configs:
        name = Path(config).stem + search_suffix(mirror, search)
        folder = evaluated(model, config, step_dir / name, model_only(mirror, search))
        per_config[name] = set_means(folder, (metric, "recall@1_5m"))
    row = {"step": checkpoint.stem, "model": str(model)}
    for m in (metric, "recall@1_5m"):
        row[m] = sum(v[m] for v in per_config.values()) / len(per_config)
    row["per_config"] = per_config
    return row


def table(rows: list[dict], metric: str) -> str:
    names = list(rows[0]["per_config"])
    head = ["checkpoint", *names, f"mean {metric}", "mean R@1 5 m"]
    lines = [" | ".join(head)]
    for r in rows:
        cells = [f"{r['per_config'][n][metric]:.3f}" for n in names]
        lines.append(" | ".join([r["step"], *cells, f"{r[metric]:.3f}", f"{r['recall@1_5m']:.3f}"]))
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", help="a training run folder holding step_*.pt checkpoints")
    parser.add_argument(
        "--config", nargs="+", required=True, help="validation evaluation configs (never held-out)"
    )
    parser.add_argument("--work", help="folder for exports and evaluations (default runs/ckpt_select/<run>)")
    parser.add_argument("--metric", default="best_n_5m_pct", help="lower is better (default best_n_5m_pct)")
    parser.add_argument("--mirror", action="store_true", help="search with the test-time mirror")
    parser.add_argument(
        "--search",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="eval-config overrides of the search, e.g. sun_align_rotation=exact",
    )
    args = parser.parse_args()
    for item in args.search:
        try:
            parse_override(item)  # the key=value shape of every planet-nn override
        except ConfigError as e:
            raise InputError(f"--search: {e}") from None
        if any(c in item for c in "\"'/ "):
            raise InputError(f"--search {item!r}: no quotes, slashes or spaces (it names a folder)")
    for config in args.config:
        refuse_held_out(config)
    run = Path(args.run)
    checkpoints = sorted(run.glob("step_*.pt"))
    if not checkpoints:
        raise InputError(f"{run} holds no step_*.pt checkpoints (train with train.keep_every set)")
    work = Path(args.work) if args.work else Path("runs") / "ckpt_select" / run.name
    search = tuple(args.search)
    rows = [score_checkpoint(c, args.config, work, args.metric, args.mirror, search) for c in checkpoints]
    chosen = min(rows, key=lambda r: r[args.metric])
    print(table(rows, args.metric))
    selection = {
        "run": str(run),
        "configs": args.config,
        "metric": args.metric,
        "mirror": args.mirror,
        "search": list(search),
        "rows": rows,
        "chosen": chosen["step"],
        "model": chosen["model"],
    }
    work.mkdir(parents=True, exist_ok=True)
    (work / "selection.json").write_text(json.dumps(selection, indent=2))
    print(json.dumps({"chosen": chosen["step"], "model": chosen["model"], args.metric: chosen[args.metric]}))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except InputError as e:  # a held-out config, no checkpoints, or a planet-nn step that failed
        sys.exit(str(e))
