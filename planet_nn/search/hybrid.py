"""Hybrid search for v1 (thesis 4.4.1.4): uniform candidates, then proximity search.

1. Score uniform candidates at density d over the region (rendered now, or read from a
   pre-rendered map index).
2. Keep the top n (at least ``start_nms_m`` apart, if set). For each, render new twin-world
   candidates at the position its predicted offset points to, plus a ring around it; move
   to the best of them; repeat until the score stops improving.
3. The estimate is the best final candidate plus its predicted offset; its spread is the
   score-weighted standard deviation of the final candidates' predicted positions.

The renderer is injected (``render_candidates(xy (N, 2)) -> (N, C, H, W)``), so this module
knows no world or renderer; the evaluation wires in the twin world and ``render_views``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from planet_nn.errors import InputError
from planet_nn.search.config import HybridConfig
from planet_nn.search.grid import Region, centre_axes, row_major
from planet_nn.search.index import MapIndex
from planet_nn.search.ranking import top_places
from planet_nn.search.scorer import OffsetScorer
from planet_nn.search.sliding import check_query

Renderer = Callable[[np.ndarray], torch.Tensor]  # (N, 2) metres -> (N, C, H, W)


@dataclasses.dataclass
class Track:
    """The proximity search from one first-pass candidate."""

    path_xy_m: np.ndarray  # (T, 2) candidate positions visited, first = the start
    path_scores: np.ndarray  # (T,) their scores
    offset_m: np.ndarray  # (2,) predicted offset at the last position
    final_xy_m: np.ndarray  # (K, 2) candidates of the last proximity step (incl. the best)
    final_scores: np.ndarray  # (K,)
    final_offsets_m: np.ndarray  # (K, 2)

    @property
    def score(self) -> float:
        return float(self.path_scores[-1])

    @property
    def estimate_xy_m(self) -> np.ndarray:
        """(2,) the last position plus its predicted offset."""
        return self.path_xy_m[-1] + self.offset_m


@dataclasses.dataclass
class HybridResult:
    """Estimate of one query."""

    xy_m: np.ndarray  # (2,) estimated rover position, metres
    spread_m: float  # score-weighted std of the final candidates' predicted positions, metres
    score: float  # score of the best final candidate
    tracks: list[Track]  # one per refined first-pass candidate, best first
    n_scored: int  # candidates scored in all (first pass + proximity)
    n_rendered: int  # candidates rendered inside the search
    seconds: float


def uniform_candidates(region: Region, step_m: float) -> np.ndarray:
    """(N, 2) centres of the ``step_m`` cells that tile ``region``, row-major north to south
    (the candidate grid with window = step)."""
    if not step_m > 0:
        raise InputError(f"hybrid density step must be positive, got {step_m}")
    x0, y0, x1, y1 = region
    if x1 <= x0 or y1 <= y0:
        raise InputError(f"hybrid search region {region} is empty")
    return row_major(*centre_axes(region, step_m, step_m))


def ring_offsets(ring_m: float, points: int) -> np.ndarray:
    """(1 + points, 2): the centre, then 4 (plus) or 8 (plus and diagonals) neighbours."""
    plus = [(ring_m, 0.0), (-ring_m, 0.0), (0.0, ring_m), (0.0, -ring_m)]
    diag = [(ring_m, ring_m), (ring_m, -ring_m), (-ring_m, ring_m), (-ring_m, -ring_m)]
    return np.array([(0.0, 0.0)] + (plus if points >= 4 else []) + (diag if points == 8 else []))


def _clip(offset: np.ndarray, max_m: float) -> np.ndarray:
    length = float(np.hypot(*offset))
    return offset if length <= max_m else offset * (max_m / length)


class _Evaluator:
    """Renders and scores candidates for one encoded query, counting the work."""

    def __init__(
        self, scorer: OffsetScorer, f_query: torch.Tensor, render: Renderer, input_shape: tuple[int, ...]
    ):
        self.scorer, self.f_query, self.render, self.input_shape = scorer, f_query, render, input_shape
        self.n_rendered = self.n_scored = 0

    def scores(self, proj: torch.Tensor) -> np.ndarray:
        with torch.inference_mode():
            scores = self.scorer.score_projected(self.f_query, proj).float().numpy()
        self.n_scored += len(proj)
        return scores

    def offsets(self, proj: torch.Tensor) -> np.ndarray:
        with torch.inference_mode():
            return self.scorer.offset_projected(self.f_query, proj).double().numpy()

    def projected(self, proj: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        return self.scores(proj), self.offsets(proj)

    def at(self, xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        images = self.render(np.asarray(xy_m, np.float64))
        if tuple(images.shape[1:]) != self.input_shape:
            raise InputError(
                f"renderer gave candidates {tuple(images.shape[1:])}, the query is {self.input_shape}"
            )
        self.n_rendered += len(images)
        with torch.inference_mode():
            proj = self.scorer.project_map(self.scorer.encode_map(images))
        return self.projected(proj)


def refine(
    ev: _Evaluator,
    start_xy_m: np.ndarray,
    start_score: float,
    start_offset_m: np.ndarray,
    cfg: HybridConfig,
) -> Track:
    """Proximity search from one candidate: follow the predicted offset while the score improves."""
    ring = ring_offsets(cfg.ring_m, cfg.ring_points)
    path, scores = [np.asarray(start_xy_m, np.float64)], [float(start_score)]
    offset = np.asarray(start_offset_m, np.float64)
    final = (path[0][None], np.array(scores, np.float32), offset[None])
    for _ in range(cfg.max_iterations):
        pts = path[-1] + _clip(offset, cfg.max_offset_m) + ring
        s, o = ev.at(pts)
        b = int(np.argmax(s))
        final = (
            np.concatenate([path[-1][None], pts]),
            np.concatenate([[scores[-1]], s]).astype(np.float32),
            np.concatenate([offset[None], o]),
        )
        if s[b] <= scores[-1] + cfg.min_improvement:
            break
        path.append(pts[b])
        scores.append(float(s[b]))
        offset = o[b]
    return Track(
        path_xy_m=np.stack(path),
        path_scores=np.array(scores, np.float32),
        offset_m=offset,
        final_xy_m=final[0],
        final_scores=final[1],
        final_offsets_m=final[2],
    )


def weighted_spread(track: Track, centre: np.ndarray) -> float:
    """Softmax(score)-weighted RMS distance of the final predicted positions from ``centre``."""
    pred = track.final_xy_m + track.final_offsets_m
    s = track.final_scores.astype(np.float64)
    w = np.exp(s - s.max())
    w /= w.sum()
    return float(np.sqrt((w * ((pred - centre) ** 2).sum(1)).sum()))


def hybrid_search(
    scorer: OffsetScorer,
    query: torch.Tensor,
    render_candidates: Renderer,
    cfg: HybridConfig | None = None,
    region: Region | None = None,
    index: MapIndex | None = None,
) -> HybridResult:
    """Locate one (1, C, H, W) query with an offset-predicting scorer (OffsetScorer API).

    The first pass scores either a pre-rendered ``index`` or candidates rendered now every
    ``cfg.density_step_m`` over ``region``.
    """
    cfg = cfg or HybridConfig()
    if not callable(getattr(scorer, "offset_projected", None)):
        raise InputError(
            "hybrid search needs a scorer that predicts offsets (offset_projected), e.g. MatchOffsetNet"
        )
    if (index is None) == (region is None):
        raise InputError("give hybrid search either a region to sample or a pre-rendered index, not both")
    t0 = time.perf_counter()
    if index is not None:
        query = check_query(query, index.meta["input_shape"])
    elif query.dim() == 3:
        query = query[None]
    with torch.inference_mode():
        f_query = scorer.encode_query(query)
    ev = _Evaluator(scorer, f_query, render_candidates, tuple(query.shape[1:]))
    if index is not None:
        xy, proj = index.xy_m, torch.from_numpy(index.proj)
        scores, offsets = ev.scores(proj), None
    else:
        xy = uniform_candidates(region, cfg.density_step_m)
        scores, offsets = ev.at(xy)
    order = top_places(scores, xy, cfg.top_n, cfg.start_nms_m)  # n distinct places with NMS
    starts = np.asarray(order, np.int64)
    # over an index, offsets of the starts only: a correlation offset head costs ms per candidate
    start_offsets = ev.offsets(proj[starts]) if offsets is None else offsets[starts]
    tracks = [refine(ev, xy[k], scores[k], start_offsets[i], cfg) for i, k in enumerate(order)]
    tracks.sort(key=lambda t: -t.score)
    best = tracks[0]
    estimate = best.estimate_xy_m
    return HybridResult(
        xy_m=estimate,
        spread_m=weighted_spread(best, estimate),
        score=best.score,
        tracks=tracks,
        n_scored=ev.n_scored,
        n_rendered=ev.n_rendered,
        seconds=time.perf_counter() - t0,
    )


def topdown_renderer(terrain: Any, window_m: float, size_px: int) -> Renderer:
    """A candidate renderer of north-up top-down squares of ``terrain.albedo_at`` (a Raster).

    For a twin world the albedo is the orbital image with its shading baked in, so this is
    the orthographic view of the twin; (N, 2) centres -> (N, 1, size_px, size_px) float32.
    """
    res = window_m / size_px
    offs = (torch.arange(size_px, dtype=torch.float64) + 0.5) * res - window_m / 2

    def render(xy_m: np.ndarray) -> torch.Tensor:
        xy = torch.as_tensor(np.asarray(xy_m, np.float64))
        x = xy[:, 0, None, None] + offs[None, None, :]  # (N, 1, S) east along columns
        y = xy[:, 1, None, None] - offs[None, :, None]  # (N, S, 1) south along rows
        x, y = torch.broadcast_tensors(x, y)
        return terrain.albedo_at(x.float(), y.float())[:, None].float()

    return render
