"""Ranking candidates by score: the full order, the top k, and the top N distinct places.

numpy only, shared by the torch searches and the rover runtime. Ties keep grid order
(stable sorts), so every caller ranks the same scores the same way.
"""

from __future__ import annotations

import numpy as np


def rank(scores: np.ndarray) -> np.ndarray:
    """Candidate numbers from best to worst; ties keep grid order (stable)."""
    return np.argsort(-np.asarray(scores, dtype=np.float64), kind="stable")


def top_order(scores: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` best candidate numbers, best first, exactly as ``rank(scores)[:k]``.

    A partition finds the k-th best score; only candidates at or above it are sorted
    (stable, so ties keep grid order), which is ~10x cheaper than ranking all 40,401.
    """
    s = np.asarray(scores, dtype=np.float64)
    if k >= len(s):
        return rank(s)
    kth = np.partition(-s, k - 1)[k - 1]
    sel = np.flatnonzero(-s <= kth)  # every candidate tied with the k-th is kept, in grid order
    return sel[np.argsort(-s[sel], kind="stable")][:k]


def select_top(order: np.ndarray, xy_m: np.ndarray, n: int, nms_m: float = 0.0) -> np.ndarray:
    """The first ``n`` of ``order``; with NMS, each at least ``nms_m`` metres from those kept."""
    if nms_m <= 0:
        return order[:n]
    kept: list[int] = []
    kept_xy = np.empty((n, 2))
    r2 = nms_m**2
    for k in order:
        if kept and (((kept_xy[: len(kept)] - xy_m[k]) ** 2).sum(1) < r2).any():
            continue
        kept_xy[len(kept)] = xy_m[k]
        kept.append(int(k))
        if len(kept) == n:
            break
    return np.asarray(kept, dtype=np.int64)


def top_places(scores: np.ndarray, xy_m: np.ndarray, n: int, nms_m: float = 0.0) -> np.ndarray:
    """Candidate numbers of the ``n`` best places, best first (int64).

    ``nms_m`` > 0: N distinct places, greedily skipping any candidate within ``nms_m`` metres
    of one already taken; ``nms_m`` = 0: the plain top N.
    """
    if nms_m <= 0:
        return top_order(scores, n)
    # NMS needs a longer ordered prefix; fall back to the full ranking if it runs short.
    top = select_top(top_order(scores, min(len(scores), 50 * n)), xy_m, n, nms_m)
    return top if len(top) == min(n, len(scores)) else select_top(rank(scores), xy_m, n, nms_m)
