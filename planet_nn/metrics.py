"""Localisation metrics: the thesis's "Best N within distance d", recall and errors (numpy only).

For one query, candidates are ranked by score (rank 1 = best; ties keep candidate order).
Best N at distance d is the rank of the best-ranked candidate whose centre lies within d of
the truth: how far down the list a person must read to find a place within d. It is NaN when
no candidate lies within d (d smaller than the grid's distance to the truth).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np


def ranks_of(scores: np.ndarray) -> np.ndarray:
    """(M,) scores -> (M,) int64 1-based rank of each candidate (1 = highest score)."""
    order = np.argsort(-np.asarray(scores, dtype=np.float64), kind="stable")
    ranks = np.empty(len(order), np.int64)
    ranks[order] = np.arange(1, len(order) + 1)
    return ranks


def best_n(
    scores: np.ndarray, cand_xy_m: np.ndarray, truth_xy_m: np.ndarray, distances_m: Sequence[float]
) -> np.ndarray:
    """Best N of one query: (D,) float64 rank of the best candidate within each d (NaN if none).

    ``scores`` (M,), ``cand_xy_m`` (M, 2), ``truth_xy_m`` (2,), ``distances_m`` (D,).
    """
    ranks = ranks_of(scores)
    dist = np.hypot(*(np.asarray(cand_xy_m, np.float64) - np.asarray(truth_xy_m, np.float64)).T)
    by_dist = np.argsort(dist, kind="stable")
    best_so_far = np.minimum.accumulate(ranks[by_dist])  # best rank among the k nearest
    d = np.asarray(distances_m, np.float64)
    count = np.searchsorted(dist[by_dist], d + 1e-9, side="right")  # candidates within d
    out = np.full(len(d), np.nan)
    has = count > 0
    out[has] = best_so_far[count[has] - 1]
    return out


def best_n_batch(
    scores: np.ndarray, cand_xy_m: np.ndarray, truth_xy_m: np.ndarray, distances_m: Sequence[float]
) -> np.ndarray:
    """(Q, M) scores, (M, 2), (Q, 2) -> (Q, D) Best N per query and distance."""
    return np.stack([best_n(s, cand_xy_m, t, distances_m) for s, t in zip(scores, truth_xy_m, strict=True)])


def top1_error(scores: np.ndarray, cand_xy_m: np.ndarray, truth_xy_m: np.ndarray) -> np.ndarray:
    """(Q, M), (M, 2), (Q, 2) -> (Q,) distance in metres from the top-1 candidate to the truth."""
    top = np.argmax(np.asarray(scores), axis=1)  # first maximum: same tie rule as ranks_of
    return np.hypot(*(np.asarray(cand_xy_m)[top] - np.asarray(truth_xy_m)).T)


def recall_at(best: np.ndarray, k: int) -> float:
    """Fraction of queries whose Best N (at one d) is <= k; NaN (no candidate within d) counts as a miss."""
    best = np.asarray(best, np.float64)
    return float(np.mean(np.nan_to_num(best, nan=np.inf) <= k))


def summarise(
    best: np.ndarray,
    distances_m: Sequence[float],
    n_candidates: int,
    top1_err_m: np.ndarray,
    seconds_per_query: Sequence[float] = (),
    recall_k: Sequence[int] = (1, 5, 10),
    recall_radii_m: Sequence[float] = (5.0, 10.0),
) -> dict:
    """Everything the evaluation reports for one method on one region, as plain JSON types.

    ``best`` (Q, D) from :func:`best_n_batch`; recall radii must be among ``distances_m``.
    """
    d = [float(v) for v in distances_m]
    best = np.asarray(best, np.float64)
    with warnings.catch_warnings():  # columns without any valid rank give NaN quietly
        warnings.simplefilter("ignore", RuntimeWarning)
        mean, std = np.nanmean(best, axis=0), np.nanstd(best, axis=0)
    out: dict = {
        "n_queries": int(best.shape[0]),
        "n_candidates": int(n_candidates),
        "distances_m": d,
        "best_n_mean": _clean(mean),
        "best_n_std": _clean(std),
        "best_n_mean_frac": _clean(mean / n_candidates),
        "best_n_std_frac": _clean(std / n_candidates),
        "n_valid": [int(v) for v in np.isfinite(best).sum(0)],
    }
    for r in recall_radii_m:
        if float(r) not in d:
            raise ValueError(f"recall radius {r} m is not among distances_m {d}")
        col = best[:, d.index(float(r))]
        for k in recall_k:
            out[f"recall@{k}_{r:g}m"] = recall_at(col, k)
        # Thesis: "reduces the search area by 90-95%": 1 - mean Best N / all candidates.
        out[f"search_reduction_{r:g}m"] = (
            _clean(1.0 - np.nanmean(col) / n_candidates) if np.isfinite(col).any() else None
        )
    err = np.asarray(top1_err_m, np.float64)
    out["top1_error_median_m"] = float(np.median(err)) if len(err) else None
    out["top1_error_p95_m"] = float(np.percentile(err, 95)) if len(err) else None
    t = np.asarray(seconds_per_query, np.float64)
    out["seconds_per_query_mean"] = float(t.mean()) if len(t) else None
    out["seconds_per_query_median"] = float(np.median(t)) if len(t) else None
    return out


def _clean(v):
    """NaN -> None so the JSON is valid; arrays -> lists."""
    a = np.asarray(v, np.float64)
    if a.ndim == 0:
        return None if not np.isfinite(a) else float(a)
    return [None if not np.isfinite(x) else float(x) for x in a]


def localisation_row(
    errors_m: Sequence[float],
    best_n_5m: Sequence[float],
    list_length: Sequence[float] | float,
    scored: Sequence[float] | float,
    rendered: Sequence[float] | float,
    seconds: Sequence[float] | float,
    radii_m: Sequence[float] = (2.0, 5.0, 10.0),
) -> dict:
    """One method's row of the v1 results table, as plain JSON types.

    ``errors_m`` (Q,) distance of each query's estimate from the truth; ``best_n_5m`` (Q,)
    rank of the first candidate within 5 m in the method's ranked list (NaN: none is);
    ``list_length`` the length of that list (per query or one number); ``scored``,
    ``rendered`` and ``seconds`` per query (or one number for all).
    """
    err = np.asarray(errors_m, np.float64)
    best = np.asarray(best_n_5m, np.float64)
    found = np.isfinite(best)
    frac = best / np.broadcast_to(np.asarray(list_length, np.float64), best.shape)
    row: dict = {"n_queries": int(len(err))}
    for r in radii_m:
        row[f"within_{r:g}m"] = float(np.mean(err <= r)) if len(err) else None
    row["error_median_m"] = float(np.median(err)) if len(err) else None
    row["error_p90_m"] = float(np.percentile(err, 90)) if len(err) else None
    row["best_n_5m"] = float(best[found].mean()) if found.any() else None
    row["best_n_5m_pct"] = float(100 * frac[found].mean()) if found.any() else None
    row["best_n_5m_found"] = int(found.sum())
    for name, v in (("scored", scored), ("rendered", rendered), ("seconds", seconds)):
        a = np.asarray(v, np.float64)
        row[f"{name}_per_query"] = float(a.mean()) if a.size else None
    return row
