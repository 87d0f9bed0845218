"""Sub-cell refinement on the rover: re-rank the top K cells of one query (``search/refine.py``).

The evaluation scores sub-cell windows from a cached fine index of the whole zone, because it
has hundreds of queries per map. ``planet-nn localise`` has one query per call, so only the top
K cells' sub-cell windows are read from the map and encoded (K = 5, 3 divisions: 40 windows,
the centres keeping their scores), and no fine index of the whole map (``divisions**2`` times
the coarse one) is built. The fine grid is the one an evaluation indexes (``step / divisions``
from the same north-west corner), so a window is cut and scored here as it is there.
onnxruntime + numpy only.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from planet_nn.errors import InputError
from planet_nn.runtime.map_input import MapCandidates
from planet_nn.search.raster_windows import NODATA_MAX_FRACTION
from planet_nn.search.refine import cell_members, check_divisions, refine_top

Refiner = Callable[[Any, np.ndarray], tuple[np.ndarray, np.ndarray]]


def sub_cell_refiner(
    scorer: Any, maps: MapCandidates, size_hw: tuple[int, int], top_k: int, divisions: int
) -> tuple[Refiner, dict[str, Any]]:
    """``refine(f_query, scores) -> (refined scores (N,), (N, 2) best window centre of each
    candidate, metres)`` over the scored candidates of ``maps``, and its ``localise.json`` record.

    ``f_query`` is the query's features as ``scorer.encode_query`` gave them; a sub-cell window
    more than ``NODATA_MAX_FRACTION`` no-data scores -inf, as the scan would have skipped it.
    """
    if top_k < 1:
        raise InputError(f"--refine-top must be >= 1 to refine (0 = off), got {top_k}")
    check_divisions(divisions)
    fine, windows = maps.fine_windows(divisions, size_hw)
    members = cell_members(maps.cand.shape, fine.shape, divisions)
    if maps.kept is not None:  # a GeoTIFF's scored windows: rows of the full grid
        members = members[maps.kept]
    fine_xy = fine.xy_m

    def refine(f_query: Any, scores: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        def fine_scores_of(ids: np.ndarray) -> np.ndarray:
            inputs, nodata = windows(ids)
            proj = scorer.project_map(scorer.encode_map(inputs))
            fine_scores = np.asarray(scorer.score_projected(f_query, proj), np.float32)
            return np.where(nodata <= NODATA_MAX_FRACTION, fine_scores, -np.inf).astype(np.float32)

        refined, best = refine_top(scores, members, fine_scores_of, top_k)
        return refined, fine_xy[best]

    record = {"top_k": int(top_k), "divisions": int(divisions), "fine_step_m": float(fine.step_m)}
    return refine, record
