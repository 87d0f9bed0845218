"""Greedy forward selection of ensemble members on a validation config (never a held-out set).

    python scripts/select_ensemble.py --config configs/search/eval_val_twosun_tiny.yaml \
        --work runs/select_ensemble MODEL MODEL ...

Round 0 takes the candidate with the lowest mean Best N (``--metric``, % of the candidates)
alone; each round then adds the candidate whose ensemble with the members chosen so far
lowers it most, and stops when no candidate lowers it by ``--min-gain`` (or all are in).
Every candidate set is made with ``planet-nn ensemble`` and evaluated with ``planet-nn
evaluate`` in ``--work/<members>/``, model only; finished evaluations are reused, so a
stopped run resumes where it was. Prints one JSON line per evaluation and writes
``--work/selection.json`` ({config, metric, min_gain, rounds, chosen}). A single candidate is
evaluated as it is (an ensemble needs two members).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

MODEL_ONLY = 'base_overrides=["sun_align=true","methods=[model]"]'


def evaluate(members: list[str], candidates: list[str], config: str, work: Path, metric: str) -> float:
    """The config's first set's ``metric`` for the ensemble of ``members`` (made if needed)."""
    tag = "_".join(str(candidates.index(m)) for m in members)
    out = work / tag
    if not (out / "eval" / "results.json").is_file():
        model = members[0]
        if len(members) > 1:
            model = str(out / "model")
            if not (out / "model" / "model_card.json").is_file():
                run(["-m", "planet_nn.cli", "ensemble", *members, "--out", model])
        evaluation = ["evaluate", "--config", config, "--onnx", model, "--out", str(out / "eval"), "--quiet"]
        run(["-m", "planet_nn.cli", *evaluation, MODEL_ONLY])
    sets = json.loads((out / "eval" / "results.json").read_text())["sets"]
    result = next(iter(sets.values()))["methods"]["model"]
    line = {"members": members, metric: result[metric], "recall@1_5m": result["recall@1_5m"]}
    print(json.dumps(line), flush=True)
    return float(result[metric])


def run(args: list[str]) -> None:
    proc = subprocess.run([sys.executable, *args], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"failed: {' '.join(args)}\n{proc.stderr.strip()}")


def refuse_held_out(config: str) -> None:
    """Exit unless every set of the sets config ``config`` reads data a trainer may see: a
    held-out config by its name, or any evaluation-only dataset (``eval_only``) by its data."""
    from planet_nn.config import load_config
    from planet_nn.data.suite import is_eval_only
    from planet_nn.evaluation_sets import EvalSetsConfig

    if "heldout" in Path(config).name:
        sys.exit(f"{config} is a held-out config; select on a validation config")
    for s in load_config(EvalSetsConfig, config).sets:
        if is_eval_only(s.dataset):
            sys.exit(f"{config}: set '{s.name}' reads evaluation-only data ({s.dataset}); select on val data")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("candidates", nargs="+", help="exported v0 model folders")
    parser.add_argument("--config", required=True, help="a validation evaluation config (never held-out)")
    parser.add_argument("--work", required=True, help="folder for the ensembles and their evaluations")
    parser.add_argument("--metric", default="best_n_5m_pct", help="lower is better (default best_n_5m_pct)")
    parser.add_argument("--min-gain", type=float, default=0.1, help="stop below this gain (default 0.1)")
    args = parser.parse_args()
    refuse_held_out(args.config)
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)

    def score(members: list[str]) -> float:
        return evaluate(members, args.candidates, args.config, work, args.metric)

    singles = {c: score([c]) for c in args.candidates}
    chosen = [min(singles, key=singles.get)]
    best, rounds = singles[chosen[0]], [{"chosen": list(chosen), args.metric: singles[chosen[0]]}]
    while len(chosen) < len(args.candidates):
        trials = {c: score([*chosen, c]) for c in args.candidates if c not in chosen}
        pick = min(trials, key=trials.get)
        if trials[pick] > best - args.min_gain:
            break
        chosen.append(pick)
        best = trials[pick]
        rounds.append({"chosen": list(chosen), args.metric: best})
    selection = {"config": args.config, "metric": args.metric, "min_gain": args.min_gain, "rounds": rounds}
    (work / "selection.json").write_text(json.dumps({**selection, "chosen": chosen}, indent=2))
    print(json.dumps({"chosen": chosen, args.metric: best}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
