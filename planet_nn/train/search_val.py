"""Validation as the evaluation measures it: Best N of a sliding-window search over the val zone.

Pair AUC does not pick the checkpoint that searches best (README, "More steps, more of the
zone": best.pt by AUC was worse on the val zone's Best N than last.pt). With
``train.search_val`` set, the loop also runs the ``planet-nn evaluate`` protocol on each val
zone every ``every`` steps: candidates are the zone's map windows on the ``step_m`` grid, the
queries its locations' top-down squares, and the record is the mean Best N within
``distance_m`` as a percentage of the candidates (``search_best_n_pct``, lower is better),
pooled over the zones' queries. ``train.best_metric: search_best_n_pct`` then selects best.pt
by it. The candidates, grid and queries are those of :mod:`planet_nn.evaluation` (same
grid, same query draw, same window resize), so the number equals ``evaluate.py ... zone=val``
with ``regions`` the whole zone.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch

from planet_nn.data.zone_arrays import ZoneArrays
from planet_nn.models.modes import eval_mode
from planet_nn.search.grid import CandidateGrid, make_grid, select_queries, zone_region
from planet_nn.train.config import SearchValConfig


@dataclasses.dataclass
class ZoneSearch:
    """One val zone made ready for the search: its candidate grid and its queries."""

    zone: ZoneArrays
    grid: CandidateGrid
    queries: np.ndarray  # (Q,) location rows of ``zone`` whose window lies inside the grid


def prepare(zone: ZoneArrays, margin_m: float, cfg: SearchValConfig) -> ZoneSearch:
    """The grid over ``zone``'s map less ``margin_m`` and up to ``cfg.num_queries`` queries."""
    grid = make_grid(zone.orbital_geo, zone.square_m, cfg.step_m, zone_region(zone.orbital_geo, margin_m))
    queries = select_queries(zone.xy_m, grid.region, zone.square_m, cfg.num_queries, cfg.seed)
    return ZoneSearch(zone=zone, grid=grid, queries=queries)


def _zone_best_n(core: torch.nn.Module, item: ZoneSearch, cfg: SearchValConfig, input_px: int) -> np.ndarray:
    """(Q,) float64 Best N within ``cfg.distance_m`` of each query (NaN: no candidate that near)."""
    from planet_nn.metrics import best_n_batch
    from planet_nn.search.sliding import sliding_search
    from planet_nn.search.torch_index import build_index, orbital_candidates, to_model_input

    z, grid = item.zone, item.grid
    candidates = orbital_candidates(z.orbital_map, grid, input_px)
    index = build_index(core, candidates, grid.xy_m, "", batch_size=cfg.batch_size, progress=False)
    # each query searched as the evaluation searches it (planet_nn.evaluation._model_scores)
    rows = [
        sliding_search(core, to_model_input(z.topdown[q : q + 1], input_px), index, top_n=1).all_scores
        for q in item.queries
    ]
    return best_n_batch(np.stack(rows), grid.xy_m, z.xy_m[item.queries], [cfg.distance_m])[:, 0]


def search_best_n(
    core: torch.nn.Module, zones: list[ZoneSearch], cfg: SearchValConfig, input_px: int
) -> dict[str, float]:
    """The search record of ``core`` over every prepared zone, queries pooled.

    ``search_best_n_pct``: mean Best N within ``distance_m`` as % of each zone's candidates;
    ``search_best_n_pct_median``; ``search_recall1``: share of queries whose top-1 lies within
    ``distance_m``; ``search_queries``; ``search_seconds``.
    """
    tic = time.perf_counter()
    shares, firsts = [], []
    with eval_mode(core):
        for item in zones:
            best = _zone_best_n(core, item, cfg, input_px)
            shares.append(100.0 * best / len(item.grid))
            firsts.append(best == 1)
    # NaN where no candidate lies within distance_m (a truth past the grid's last row or column
    # by most of a step); left out of the mean and median, as the evaluation does
    share = np.concatenate(shares)
    return {
        "search_best_n_pct": float(np.nanmean(share)),
        "search_best_n_pct_median": float(np.nanmedian(share)),
        "search_recall1": float(np.mean(np.concatenate(firsts))),
        "search_queries": float(len(share)),
        "search_seconds": time.perf_counter() - tic,
    }
