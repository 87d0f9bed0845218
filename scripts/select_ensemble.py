"""Greedy forward selection of ensemble members, and their weights, on a validation config.

    python scripts/select_ensemble.py --config configs/search/eval_select_tiny.yaml \
        --work runs/select_family MODEL MODEL ...

Each candidate is evaluated alone once with ``planet-nn evaluate`` (model only) into
``--work/<i>/eval``, which keeps its score matrices; every ensemble after that is ranked from
the stored scores (``planet_nn.stored_scores``: the same numbers as evaluating it, in
milliseconds). Round 0 takes the candidate with the lowest Best N (``--metric``, % of the
candidates, on the config's first set) alone; each round then adds the candidate whose
ensemble with the members so far lowers it most, and stops when none lowers it by
``--min-gain``. With ``--tune-weights`` the members' weights are then halved or doubled, one
at a time, while that lowers the metric by ``--min-gain``. Candidates whose maps the sun
alignment turns differently cannot be added from stored scores; such an ensemble is made and
evaluated itself. Finally the chosen ensemble is made with ``planet-nn ensemble`` and
evaluated for real in ``--work/<index>x<weight>_.../``: the script fails if that evaluation
does not give the number the stored scores gave. A stopped run resumes (finished evaluations
are reused). Prints one JSON line per ensemble tried and writes ``--work/selection.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from planet_nn.errors import InputError
from planet_nn.model_selection import evaluated, refuse_held_out, run_cli

WEIGHT_STEPS = (0.5, 2.0)


def made_ensemble(members: list[str], weights: list[float], out: Path) -> str:
    """The folder of the ensemble of ``members`` with ``weights`` in ``out`` (made if needed)."""
    if len(members) == 1:
        return members[0]
    if not (out / "model_card.json").is_file():
        run_cli(["ensemble", *members, "--out", str(out), "--weights", *map(str, weights)])
    return str(out)


class Selection:
    """The candidates' stored evaluations and the metric of any weighted subset of them."""

    def __init__(self, candidates: list[str], config: str, work: Path, metric: str) -> None:
        from planet_nn.stored_scores import read_evaluation

        self.candidates, self.config, self.work, self.metric = candidates, config, work, metric
        alone = [evaluated(c, config, work / str(i) / "eval") for i, c in enumerate(candidates)]
        self.stored = [read_evaluation(folder) for folder in alone]
        self.set_name = next(iter(self.stored[0].sets))

    def score(self, members: list[str], weights: list[float]) -> dict:
        """{members, weights, metric, recall@1_5m, how} of the weighted ensemble of ``members``."""
        from planet_nn.stored_scores import TurnsDiffer, ensemble_sets

        try:
            stored = [self.stored[self.candidates.index(m)] for m in members]
            row = ensemble_sets(stored, weights)[self.set_name]
            how = "stored scores"
        except TurnsDiffer:
            folder = self.folder(members, weights)
            row = self.evaluated_row(made_ensemble(members, weights, folder / "model"), folder / "eval")
            how = "evaluated (the sun alignment turns its members' maps differently)"
        line = {"members": members, "weights": weights, self.metric: row[self.metric]}
        line.update({"recall@1_5m": row["recall@1_5m"], "how": how})
        print(json.dumps(line), flush=True)
        return line

    def folder(self, members: list[str], weights: list[float]) -> Path:
        """Where an ensemble made and evaluated itself lives: ``--work/<index>x<weight>_...``."""
        tags = (f"{self.candidates.index(m)}x{w:g}" for m, w in zip(members, weights, strict=True))
        return self.work / "_".join(tags)

    def evaluated_row(self, model: str, out: Path) -> dict:
        sets = json.loads((evaluated(model, self.config, out) / "results.json").read_text())["sets"]
        return sets[self.set_name]["methods"]["model"]


def greedy(sel: Selection, min_gain: float) -> list[dict]:
    """The rounds of forward selection: each adds the member that lowers the metric most."""
    m = sel.metric
    singles = [sel.score([c], [1.0]) for c in sel.candidates]
    rounds = [min(singles, key=lambda r: r[m])]
    while len(rounds[-1]["members"]) < len(sel.candidates):
        chosen = rounds[-1]["members"]
        equal = [1.0] * (len(chosen) + 1)
        trials = [sel.score([*chosen, c], equal) for c in sel.candidates if c not in chosen]
        pick = min(trials, key=lambda r: r[m])
        if pick[m] > rounds[-1][m] - min_gain:
            break
        rounds.append(pick)
    return rounds


def tune_weights(sel: Selection, best: dict, min_gain: float, max_rounds: int = 8) -> list[dict]:
    """Halve or double one member's weight at a time while that lowers the metric by ``min_gain``."""
    m, steps = sel.metric, []
    seen = {_ratios(best["weights"])}  # weights in the same ratios rank alike: try each once
    for _ in range(max_rounds):
        trials = []
        for i in range(len(best["members"])):
            for factor in WEIGHT_STEPS:
                w = list(best["weights"])
                w[i] *= factor
                if _ratios(w) not in seen:
                    seen.add(_ratios(w))
                    trials.append(sel.score(best["members"], w))
        if not trials:
            break
        pick = min(trials, key=lambda r: r[m])
        if pick[m] > best[m] - min_gain:
            break
        best = pick
        steps.append(pick)
    return steps


def _ratios(weights: list[float]) -> tuple[float, ...]:
    return tuple(round(w / max(weights), 9) for w in weights)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("candidates", nargs="+", help="exported v0 model folders")
    parser.add_argument("--config", required=True, help="a validation evaluation config (never held-out)")
    parser.add_argument("--work", required=True, help="folder for the evaluations and the chosen ensemble")
    parser.add_argument("--metric", default="best_n_5m_pct", help="lower is better (default best_n_5m_pct)")
    parser.add_argument("--min-gain", type=float, default=0.1, help="stop below this gain (default 0.1)")
    parser.add_argument("--tune-weights", action="store_true", help="then halve or double members' weights")
    args = parser.parse_args()
    refuse_held_out(args.config)
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    sel = Selection(args.candidates, args.config, work, args.metric)
    rounds = greedy(sel, args.min_gain)
    weighting = tune_weights(sel, rounds[-1], args.min_gain) if args.tune_weights else []
    best = (weighting or rounds)[-1]
    folder = sel.folder(best["members"], best["weights"])
    model = made_ensemble(best["members"], best["weights"], folder / "model")
    confirmed = sel.evaluated_row(model, folder / "eval")[args.metric]
    selection = {
        "config": args.config,
        "metric": args.metric,
        "min_gain": args.min_gain,
        "rounds": rounds,
        "weighting": weighting,
        "chosen": best["members"],
        "weights": best["weights"],
        "model": model,
        "evaluated": {args.metric: confirmed},
    }
    (work / "selection.json").write_text(json.dumps(selection, indent=2))
    print(json.dumps({"chosen": best["members"], "weights": best["weights"], args.metric: confirmed}))
    if confirmed != best[args.metric]:
        sys.exit(f"the chosen ensemble evaluated to {confirmed}, its stored scores gave {best[args.metric]}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except InputError as e:  # a held-out config, or a planet-nn step that failed: its message
        sys.exit(str(e))
