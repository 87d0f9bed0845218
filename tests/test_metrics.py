"""Best N within d, recall and errors on hand-made cases."""

import math

import numpy as np
import pytest

from planet_nn.metrics import (
    best_n,
    best_n_batch,
    localisation_row,
    ranks_of,
    recall_at,
    summarise,
    top1_error,
)

# Five candidates on a line, 5 m apart; the truth stands on candidate 2 (x = 10).
XY = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0], [15.0, 0.0], [20.0, 0.0]])
TRUTH = np.array([10.0, 0.0])


def test_ranks_are_one_based_and_stable_on_ties():
    assert ranks_of(np.array([0.1, 0.9, 0.5, 0.9])).tolist() == [4, 1, 3, 2]


def test_best_n_by_hand():
    # ranking: cand 4 (far, 10 m), cand 1 (5 m), cand 2 (truth), cand 0, cand 3
    scores = np.array([0.2, 0.8, 0.5, 0.1, 0.9])
    got = best_n(scores, XY, TRUTH, [0.0, 4.9, 5.0, 10.0, 100.0])
    assert got.tolist() == [3.0, 3.0, 2.0, 1.0, 1.0]


def test_best_n_nan_when_no_candidate_within_d():
    got = best_n(np.arange(5.0), XY, np.array([12.0, 0.0]), [1.0, 2.0, 3.0])
    assert math.isnan(got[0]) and got[1] == 3.0 and got[2] == 2.0  # cands 2 (rank 3), 3 (rank 2)


def test_batch_recall_error_and_summary():
    perfect = np.array([0.0, 0.0, 1.0, 0.0, 0.0])  # truth candidate first
    wrong = np.array([1.0, 0.0, 0.2, 0.0, 0.5])  # best is 10 m off; truth ranked 3rd
    scores = np.stack([perfect, wrong])
    truths = np.stack([TRUTH, TRUTH])
    best = best_n_batch(scores, XY, truths, [0.0, 5.0, 10.0])
    assert best.tolist() == [[1.0, 1.0, 1.0], [3.0, 3.0, 1.0]]
    assert top1_error(scores, XY, truths).tolist() == [0.0, 10.0]
    assert recall_at(best[:, 1], 1) == 0.5 and recall_at(best[:, 1], 5) == 1.0
    assert recall_at(np.array([np.nan, 1.0]), 5) == 0.5  # no candidate within d is a miss
    s = summarise(best, [0.0, 5.0, 10.0], 5, top1_error(scores, XY, truths), [0.1, 0.3])
    assert s["best_n_mean"] == [2.0, 2.0, 1.0]
    assert s["best_n_std"] == [1.0, 1.0, 0.0]
    assert s["best_n_mean_frac"] == [0.4, 0.4, 0.2]
    assert s["recall@1_5m"] == 0.5 and s["recall@10_10m"] == 1.0
    assert s["search_reduction_5m"] == pytest.approx(0.6)
    assert s["top1_error_median_m"] == 5.0
    assert s["top1_error_p95_m"] == pytest.approx(9.5)
    assert s["seconds_per_query_mean"] == pytest.approx(0.2)


def test_summary_is_json_clean_with_undefined_columns():
    import json

    best = np.array([[np.nan, 2.0, 1.0]])
    s = summarise(best, [0.0, 5.0, 10.0], 5, np.array([3.0]))
    assert s["best_n_mean"][0] is None and s["n_valid"] == [0, 1, 1]
    json.dumps(s, allow_nan=False)


def test_localisation_row_by_hand():
    err = [0.5, 1.9, 4.0, 9.0, 30.0]
    best5 = [1.0, 3.0, np.nan, 2.0, np.nan]  # two queries have no candidate within 5 m
    row = localisation_row(
        err, best5, list_length=[10, 10, 10, 20, 10], scored=50, rendered=[0, 2, 4, 6, 8], seconds=0.5
    )
    assert row["n_queries"] == 5
    assert (row["within_2m"], row["within_5m"], row["within_10m"]) == (0.4, 0.6, 0.8)
    assert row["error_median_m"] == 4.0 and row["error_p90_m"] == pytest.approx(9.0 + 0.6 * 21.0)
    assert row["best_n_5m"] == 2.0 and row["best_n_5m_found"] == 3
    assert row["best_n_5m_pct"] == pytest.approx(100 * (0.1 + 0.3 + 0.1) / 3)
    assert (row["scored_per_query"], row["rendered_per_query"], row["seconds_per_query"]) == (50.0, 4.0, 0.5)
    none = localisation_row([7.0], [np.nan], 5, 5, 0, 0.1)
    assert none["best_n_5m"] is None and none["best_n_5m_pct"] is None and none["best_n_5m_found"] == 0
