"""Sliding-window search: one query encode, then every indexed candidate scored in one pass.

The pass runs in chunks of about 2,048 rows (docs/design.md: one-shot products over 40,401 rows
spend most of their time allocating temporaries).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import cv2
import numpy as np
import torch

from planet_nn.errors import InputError
from planet_nn.search.index import MapIndex


@dataclasses.dataclass
class SearchResult:
    """Top places of one query and the scores of every candidate."""

    indices: np.ndarray  # (n,) int64 candidate numbers of the top places, best first
    xy_m: np.ndarray  # (n, 2) float64 their centres (x, y), metres
    scores: np.ndarray  # (n,) float32 their scores (higher is better)
    all_scores: np.ndarray  # (N,) float32 every candidate's score, grid row-major
    grid_shape: tuple[int, int] | None  # (rows, cols) when the index is a full grid
    seconds: float  # wall time of the query (encode + score + ranking)

    def score_map(self) -> np.ndarray:
        """(rows, cols) north-up score map."""
        if self.grid_shape is None:
            raise InputError("this index is not a full grid, so it has no score map")
        return self.all_scores.reshape(self.grid_shape)

    def top(self) -> tuple[float, float, float]:
        """(x, y, score) of the best place."""
        return float(self.xy_m[0, 0]), float(self.xy_m[0, 1]), float(self.scores[0])


def check_query(query: torch.Tensor, input_shape: Any) -> torch.Tensor:
    """A (1, C, H, W) or (C, H, W) query matching the candidates' (C, H, W); else InputError."""
    if query.dim() == 3:
        query = query[None]
    expected = tuple(input_shape)
    if query.dim() != 4 or query.shape[0] != 1 or tuple(query.shape[1:]) != expected:
        raise InputError(
            f"query has shape {tuple(query.shape)} but the map candidates are {expected}; "
            f"give one image of shape (1, {', '.join(map(str, expected))})"
        )
    if not torch.isfinite(query).all():
        raise InputError("query image holds NaN or infinite values")
    return query


def score_all(scorer: Any, f_query: torch.Tensor, proj: torch.Tensor, chunk_rows: int = 2048) -> torch.Tensor:
    """(N,) float32 scores of one encoded query against all projected candidates, in chunks."""
    out = torch.empty(len(proj), dtype=torch.float32)
    with torch.inference_mode():
        for r0 in range(0, len(proj), chunk_rows):
            out[r0 : r0 + chunk_rows] = scorer.score_projected(f_query, proj[r0 : r0 + chunk_rows]).float()
    return out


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


def select_top(order: np.ndarray, xy_m: np.ndarray, n: int, nms_radius_m: float = 0.0) -> np.ndarray:
    """The first ``n`` of ``order``; with NMS, each at least ``nms_radius_m`` from those kept."""
    if nms_radius_m <= 0:
        return order[:n]
    kept: list[int] = []
    kept_xy = np.empty((n, 2))
    r2 = nms_radius_m**2
    for k in order:
        if kept and (((kept_xy[: len(kept)] - xy_m[k]) ** 2).sum(1) < r2).any():
            continue
        kept_xy[len(kept)] = xy_m[k]
        kept.append(int(k))
        if len(kept) == n:
            break
    return np.asarray(kept, dtype=np.int64)


def sliding_search(
    scorer: Any,
    query: torch.Tensor,
    index: MapIndex,
    top_n: int = 100,
    nms_radius_m: float = 0.0,
    chunk_rows: int = 2048,
) -> SearchResult:
    """Rank every candidate of ``index`` for one (1, C, H, W) query.

    Returns the ``top_n`` places as (x, y, score) in map metres, best first.
    """
    query = check_query(query, index.meta["input_shape"])
    was_training = isinstance(scorer, torch.nn.Module) and scorer.training
    if was_training:
        scorer.eval()
    try:
        t0 = time.perf_counter()
        with torch.inference_mode():
            f_query = scorer.encode_query(query)
        scores = score_all(scorer, f_query, index.proj_tensor, chunk_rows).numpy()
        top = _top_places(scores, index.xy_m, top_n, nms_radius_m)
        seconds = time.perf_counter() - t0
    finally:
        if was_training:
            scorer.train()
    return SearchResult(
        indices=top,
        xy_m=index.xy_m[top],
        scores=scores[top],
        all_scores=scores,
        grid_shape=index.grid_shape,
        seconds=seconds,
    )


def _top_places(scores: np.ndarray, xy_m: np.ndarray, n: int, nms_radius_m: float) -> np.ndarray:
    if nms_radius_m <= 0:
        return top_order(scores, n)
    # NMS needs a longer ordered prefix; fall back to the full ranking if it runs short.
    top = select_top(top_order(scores, min(len(scores), 50 * n)), xy_m, n, nms_radius_m)
    return top if len(top) == min(n, len(scores)) else select_top(rank(scores), xy_m, n, nms_radius_m)


def score_map_image(score_map: np.ndarray, colormap: int = cv2.COLORMAP_VIRIDIS) -> np.ndarray:
    """(rows, cols) scores -> (rows, cols, 3) uint8 BGR image, min..max stretched (for save_image_atomic)."""
    s = np.asarray(score_map, dtype=np.float64)
    lo, hi = np.nanmin(s), np.nanmax(s)
    grey = np.zeros(s.shape, np.uint8) if hi <= lo else np.round(255 * (s - lo) / (hi - lo)).astype(np.uint8)
    return cv2.applyColorMap(grey, colormap)
