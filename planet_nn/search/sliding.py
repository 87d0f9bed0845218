"""Sliding-window search: one query encode, then every indexed candidate scored in one pass.

The pass runs in chunks of about 2,048 rows (docs/design.md: one-shot products over 40,401 rows
spend most of their time allocating temporaries). The ranking itself is the numpy core in
``planet_nn.search.ranking``.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import cv2
import numpy as np
import torch

from planet_nn.errors import InputError
from planet_nn.models.modes import eval_mode
from planet_nn.search.index import MapIndex
from planet_nn.search.ranking import top_places
from planet_nn.search.scorer import SiameseScorer


@dataclasses.dataclass
class SearchResult:
    """Top places of one query and the scores of every candidate."""

    indices: np.ndarray  # (n,) int64 candidate numbers of the top places, best first
    xy_m: np.ndarray  # (n, 2) float64 their centres (x, y), metres
    scores: np.ndarray  # (n,) float32 their scores (higher is better)
    all_scores: np.ndarray  # (N,) float32 every candidate's score, grid row-major
    grid_shape: tuple[int, int] | None  # (rows, cols) when the index is a full grid
    seconds: float  # wall time of the query (encode + score + ranking)
    query_features: Any = None  # (1, Dq) the encoded query: a second pass scores more windows with it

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


def score_all(
    scorer: SiameseScorer, f_query: torch.Tensor, proj: torch.Tensor, chunk_rows: int = 2048
) -> torch.Tensor:
    """(N,) float32 scores of one encoded query against all projected candidates, in chunks."""
    out = torch.empty(len(proj), dtype=torch.float32)
    with torch.inference_mode():
        for r0 in range(0, len(proj), chunk_rows):
            out[r0 : r0 + chunk_rows] = scorer.score_projected(f_query, proj[r0 : r0 + chunk_rows]).float()
    return out


def sliding_search(
    scorer: SiameseScorer,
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
    with eval_mode(scorer):
        t0 = time.perf_counter()
        with torch.inference_mode():
            f_query = scorer.encode_query(query)
        scores = score_all(scorer, f_query, torch.from_numpy(index.proj), chunk_rows).numpy()
        top = top_places(scores, index.xy_m, top_n, nms_radius_m)
        seconds = time.perf_counter() - t0
    return SearchResult(
        indices=top,
        xy_m=index.xy_m[top],
        scores=scores[top],
        all_scores=scores,
        grid_shape=index.grid_shape,
        seconds=seconds,
        query_features=f_query,
    )


def score_map_image(score_map: np.ndarray, colormap: int = cv2.COLORMAP_VIRIDIS) -> np.ndarray:
    """(rows, cols) scores -> (rows, cols, 3) uint8 BGR image, min..max stretched (for save_image_atomic)."""
    s = np.asarray(score_map, dtype=np.float64)
    lo, hi = np.nanmin(s), np.nanmax(s)
    grey = np.zeros(s.shape, np.uint8) if hi <= lo else np.round(255 * (s - lo) / (hi - lo)).astype(np.uint8)
    return cv2.applyColorMap(grey, colormap)
