"""Sub-cell refinement: re-rank the top K places by the best window inside each one's cell.

A candidate of the 5 m grid stands for the 5 m cell around its centre, but the model was
trained on exact matches (a query against its own square), so a rover 2-3 m off the nearest
centre matches that window less well than a look-alike elsewhere matches its own. The fix
is the thesis's two-pass idea applied to v0: rank the coarse grid, then score each of the top
K cells at ``divisions x divisions`` window centres spread over the cell (the coarse centre
among them) and give the cell the best of those scores. The refined scores are never below a
cell's own, so the top K stay above every other candidate and the rest of the ranking is
untouched; the best sub-cell window is also a finer position estimate.

Sub-cell windows come from a *fine grid*: the same region at ``step / divisions``, whose every
``divisions``-th row and column are the coarse grid (``planet_nn.search.grid.centre_axes``
starts both at the region's north-west corner). numpy only, for the torch searches and the
rover runtime alike.
"""

from __future__ import annotations

import numpy as np

from planet_nn.errors import InputError
from planet_nn.search.ranking import top_order


def check_divisions(divisions: int) -> None:
    """An odd ``divisions`` >= 3, so a cell's sub-grid holds its coarse centre; else InputError."""
    if divisions < 3 or divisions % 2 == 0:
        raise InputError(f"refine divisions must be odd and at least 3 (e.g. 3), got {divisions}")


def cell_members(coarse_shape: tuple[int, int], fine_shape: tuple[int, int], divisions: int) -> np.ndarray:
    """(N, divisions**2) fine-grid candidate numbers inside each coarse cell, row-major on both
    grids; -1 where a cell at the region's edge reaches past the fine grid.

    Coarse (r, c) is fine (r * divisions, c * divisions); its cell holds the fine centres within
    half a coarse step of it on both axes.
    """
    check_divisions(divisions)
    rows, cols = coarse_shape
    f_rows, f_cols = fine_shape
    if (rows - 1) * divisions >= f_rows or (cols - 1) * divisions >= f_cols:
        raise InputError(
            f"fine grid {fine_shape} does not hold the coarse grid {coarse_shape} at {divisions} divisions"
        )
    half = divisions // 2
    d = np.arange(-half, half + 1)
    r = (np.arange(rows) * divisions)[:, None, None, None] + d[None, None, :, None]
    c = (np.arange(cols) * divisions)[None, :, None, None] + d[None, None, None, :]
    r, c = np.broadcast_arrays(r, c)
    inside = (r >= 0) & (r < f_rows) & (c >= 0) & (c < f_cols)
    members = np.where(inside, r * f_cols + c, -1)
    return members.reshape(rows * cols, divisions * divisions)


def refine_top(
    scores: np.ndarray, members: np.ndarray, fine_scores_of, top_k: int
) -> tuple[np.ndarray, np.ndarray]:
    """Re-rank one query's top ``top_k`` candidates by the best score in their cells.

    ``scores`` (N,) the coarse scores; ``members`` (N, S) from :func:`cell_members`;
    ``fine_scores_of(fine_ids)`` returns the (M,) scores of those fine candidates for this query
    (every member of the top K cells but their centres, whose coarse scores stand).
    Returns the refined (N,) float32 scores (the top K's raised to their cells' best, the rest as
    they were) and the (N,) fine candidate number of each candidate's best window (its own
    centre's for those not refined).
    """
    scores = np.asarray(scores, np.float32)
    if top_k < 1:
        raise InputError(f"refine top K must be at least 1, got {top_k}")
    half = members.shape[1] // 2  # the middle member is the coarse centre itself
    best_fine = members[:, half].copy()
    refined = scores.copy()
    top = top_order(scores, min(top_k, len(scores)))
    cells = members[top]  # (K, S)
    valid = cells >= 0
    valid[:, half] = False  # the centre keeps its score as ranked: not scored again
    fine = fine_scores_of(cells[valid])
    grid = np.full(cells.shape, -np.inf, np.float32)
    grid[valid] = fine
    grid[:, half] = scores[top]  # the centre's own score, as ranked: refinement never lowers a cell
    pick = np.argmax(grid, axis=1)  # first maximum: the centre wins a tie with itself
    refined[top] = grid[np.arange(len(top)), pick]
    best_fine[top] = cells[np.arange(len(top)), pick]
    return refined, best_fine


def measured_refinement(card: dict) -> tuple[int, int]:
    """(top K, divisions) the model card's held-out results were measured with (``card["heldout"]``'s
    ``refine_top`` and ``refine_divisions``; K = 0: no refinement): the search a runtime defaults to."""
    heldout = card.get("heldout") or {}
    return int(heldout.get("refine_top", 0)), int(heldout.get("refine_divisions", 3))
