"""An ensemble's held-out-style table from its members' stored scores, without running a model.

Every ``planet-nn evaluate`` keeps each region's (Q, N) score matrices (``scores_<region>.npz``,
``planet_nn.evaluation.save_scores``), and an ensemble ranks by the weighted mean of its
members' scores (``search/ensemble.py:weighted_mean``). So once each candidate model has been
evaluated on a sets config (``evaluate.py --config <sets config>``), the pooled metrics of
any weighted ensemble of them follow from the stored matrices in milliseconds, equal to what
evaluating the ensemble would print. That holds while every member saw each map turned alike:
sun alignment turns a map by quarter turns toward the model's training sun, and an ensemble
turns it toward its members' mean sun, which is each member's turn whenever the members agree
(the quarter turns that bring a map within 45 deg of a sun cover a 90 deg arc, and the mean of
suns within one arc lies in it). Where they disagree, :func:`ensemble_sets` refuses
(:class:`TurnsDiffer`): evaluate that ensemble itself.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.errors import DataError, InputError
from planet_nn.search.sun_align import turn_name

REGION = "zone"  # the one region a sets evaluation gives each member (evaluation_sets._member_config)


class TurnsDiffer(InputError):
    """The members saw a map under different sun-alignment turns: their stored scores do not add."""


@dataclass(frozen=True)
class MemberScores:
    """One model's stored scores on one member of one set (a suite's world, or a dataset)."""

    scores: np.ndarray  # (Q, N) the model's scores, as evaluated
    query_ids: np.ndarray  # (Q,)
    candidate_xy_m: np.ndarray  # (N, 2)
    truth_xy_m: np.ndarray  # (Q, 2)
    turn: str | None  # the sun alignment's turn (``search.sun_align.turn_name``), None when not aligned


@dataclass(frozen=True)
class StoredEvaluation:
    """A sets evaluation folder read back: per set, its evaluated members' stored scores."""

    path: Path
    distances_m: list[float]
    sets: dict[str, dict[str, MemberScores]]  # set name -> member name -> scores


def read_evaluation(path: str | Path) -> StoredEvaluation:
    """The stored model scores of a finished sets evaluation (``OUT`` of ``evaluate.py --config
    <sets config>``); a DataError names what is missing (an evaluation made before scores were
    kept, or one without the model)."""
    from planet_nn.evaluation_sets import slug

    path = Path(path)
    results_file = path / "results.json"
    if not results_file.is_file():
        raise DataError(f"{path} holds no finished evaluation (no results.json)")
    results = json.loads(results_file.read_text())
    if "sets" not in results:
        raise DataError(f"{path} is a one-zone evaluation; stored scores combine sets evaluations")
    sets: dict[str, dict[str, MemberScores]] = {}
    for name, entry in results["sets"].items():
        evaluated = [m["member"] for m in entry.get("per_world", [])] or _evaluated(path / slug(name))
        sets[name] = {m: _read_member(path / slug(name) / m) for m in evaluated}
    # every set ran the one base config: any member's results give the distances
    some = next(iter(results["sets"]))
    member = json.loads((path / slug(some) / next(iter(sets[some])) / "results.json").read_text())
    return StoredEvaluation(path, [float(d) for d in member["config"]["distances_m"]], sets)


def _evaluated(set_dir: Path) -> list[str]:
    """The member folders of a set's evaluation that hold results (a plain dataset: one)."""
    return sorted(p.name for p in set_dir.iterdir() if (p / "results.json").is_file())


def _read_member(folder: Path) -> MemberScores:
    file = folder / f"scores_{REGION}.npz"
    if not file.is_file():
        raise DataError(f"{file} is missing: that evaluation kept no scores (older, or keep_scores: false)")
    with np.load(file) as z:
        if "scores_model" not in z:
            raise DataError(f"{file} holds no model scores (evaluated with methods that leave out 'model')")
        arrays = {k: z[k] for k in ("scores_model", "query_ids", "candidate_xy_m", "truth_xy_m")}
    turn = json.loads((folder / "results.json").read_text()).get("sun_align")
    return MemberScores(
        arrays["scores_model"],
        arrays["query_ids"],
        arrays["candidate_xy_m"],
        arrays["truth_xy_m"],
        turn_name(turn),
    )


def ensemble_sets(evaluations: list[StoredEvaluation], weights: Any = None) -> dict[str, dict[str, Any]]:
    """Per set, the model row of the weighted ensemble of the evaluated models (the keys of
    ``results.json`` ``sets.<set>.methods.model``: Best N % of the candidates, R@1, ...).

    ``evaluations`` must cover the same sets, members, queries and candidates (the same sets
    config); ``weights`` default to equal. One evaluation gives that model's own rows.
    """
    from planet_nn.evaluation_sets import pool_queries
    from planet_nn.metrics import best_n_batch, top1_error
    from planet_nn.search.ensemble import normalised, weighted_mean

    if not evaluations:
        raise InputError("no evaluations to combine")
    raw = np.ones(len(evaluations)) if weights is None else np.asarray(weights, np.float64)
    if raw.shape != (len(evaluations),) or not np.all(np.isfinite(raw) & (raw > 0)):
        raise InputError(f"weights {raw.tolist()}: one positive weight per evaluation")
    w = normalised(raw)
    first = evaluations[0]
    rows = {}
    for name, members in first.sets.items():
        best, frac, err = [], [], []
        for member, ref in members.items():
            parts = [_same_queries(e, name, member, ref) for e in evaluations]
            turns = {p.turn for p in parts}
            if len(turns) > 1:
                raise TurnsDiffer(
                    f"set {name!r} member {member}: the models turned the map by {sorted(turns, key=str)} "
                    "(their training suns or sun alignments differ); evaluate this ensemble itself"
                )
            scores = weighted_mean([p.scores for p in parts], w)  # one model: its own scores, exactly
            b = best_n_batch(scores, ref.candidate_xy_m, ref.truth_xy_m, first.distances_m)
            best.append(b)
            frac.append(b / len(ref.candidate_xy_m))
            err.append(top1_error(scores, ref.candidate_xy_m, ref.truth_xy_m))
        pooled = (np.concatenate(v) for v in (best, frac, err))
        rows[name] = pool_queries(*pooled, first.distances_m)
    return rows


def _same_queries(evaluation: StoredEvaluation, name: str, member: str, ref: MemberScores) -> MemberScores:
    """``evaluation``'s scores on (set, member), refused unless its queries and candidates are ``ref``'s."""
    got = evaluation.sets.get(name, {}).get(member)
    if got is None:
        raise InputError(f"{evaluation.path} has no set {name!r} member {member}: evaluate on one config")
    same = (
        np.array_equal(got.query_ids, ref.query_ids)
        and np.array_equal(got.candidate_xy_m, ref.candidate_xy_m)
        and got.scores.shape == ref.scores.shape
    )
    if not same:
        raise InputError(f"{evaluation.path}: set {name!r} member {member} has other queries or candidates")
    return got
