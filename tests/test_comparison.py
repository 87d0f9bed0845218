"""``planet-nn compare``: two evaluations of the same queries, paired query by query."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np
import pytest

from planet_nn.comparison import compare, paired_difference
from planet_nn.errors import DataError, InputError


def results(best_5m, best_10m, n_candidates=400, ids=None, method="model") -> dict:
    """A results.json of ``planet-nn evaluate`` with one region and the given per-query Best N."""
    q = len(best_5m)
    return {
        "regions": {
            "zone": {
                "n_candidates": n_candidates,
                "query_ids": list(range(q)) if ids is None else ids,
                "methods": {method: {"distances_m": [2.0, 5.0, 10.0]}},
                "per_query": {
                    method: {"best_n": [[None, b5, b10] for b5, b10 in zip(best_5m, best_10m, strict=True)]}
                },
            }
        }
    }


def write(folder, data):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.json").write_text(json.dumps(data))
    return folder


def args(a, b, **kw) -> argparse.Namespace:
    base = dict(method="model", method_b=None, region=None, distances=[5.0, 10.0], draws=2000, seed=0)
    return argparse.Namespace(a=str(a), b=str(b), **{**base, **kw})


@pytest.fixture
def pair(tmp_path):
    rng = np.random.default_rng(1)
    a5 = rng.integers(1, 60, 40).astype(float)
    b5 = np.maximum(a5 - rng.integers(-3, 10, 40), 1)
    a10, b10 = np.ceil(a5 / 2), np.ceil(b5 / 2)
    a = write(tmp_path / "a", results(a5.tolist(), a10.tolist()))
    b = write(tmp_path / "b", results(b5.tolist(), b10.tolist()))
    return a, b, (a5, b5, a10, b10)


def test_rows_are_the_paired_shares_of_the_candidates(pair):
    a, b, (a5, b5, a10, b10) = pair
    rows = compare(args(a, b))
    assert [(r["region"], r["distance_m"]) for r in rows] == [("zone", 5.0), ("zone", 10.0)]
    for row, (x, y) in zip(rows, ((a5, b5), (a10, b10)), strict=True):
        sa, sb = 100 * x / 400, 100 * y / 400
        assert row["mean_a"] == pytest.approx(sa.mean()) and row["mean_b"] == pytest.approx(sb.mean())
        assert row["median_b"] == pytest.approx(np.median(sb))
        assert row["diff"] == pytest.approx((sb - sa).mean())
        assert row["lo"] <= row["diff"] <= row["hi"]
        assert row["within_1pct_a"] == pytest.approx(np.mean(sa <= 1.0))
        assert row["b_better"] + row["a_better"] + np.mean(sa == sb) == pytest.approx(1.0)


def test_a_run_against_itself_differs_by_nothing(pair):
    a, _, _ = pair
    for row in compare(args(a, a)):
        assert row["diff"] == row["lo"] == row["hi"] == 0.0
        assert row["b_better"] == row["a_better"] == 0.0


def test_the_interval_narrows_with_more_queries():
    rng = np.random.default_rng(0)
    widths = []
    for q in (20, 2000):
        a = rng.exponential(2.0, q)
        b = a + rng.normal(-0.5, 1.0, q)
        r = paired_difference(a, b, draws=2000, seed=0)
        widths.append(r["hi"] - r["lo"])
    assert widths[1] < widths[0] / 5


def test_queries_without_a_candidate_within_d_are_left_out_of_both(tmp_path):
    a = write(tmp_path / "a", results([1.0, None, 8.0], [1.0, 2.0, 4.0]))
    b = write(tmp_path / "b", results([2.0, 3.0, None], [1.0, 1.0, 1.0]))
    five, ten = compare(args(a, b))
    assert five["n_queries"] == 1 and five["diff"] == pytest.approx(100 * (2.0 - 1.0) / 400)
    assert ten["n_queries"] == 3


def test_other_queries_or_distances_are_refused(pair, tmp_path):
    a, _, (a5, _, a10, _) = pair
    other = write(tmp_path / "c", results(a5.tolist(), a10.tolist(), ids=list(range(1, 41))))
    with pytest.raises(DataError, match="different queries"):
        compare(args(a, other))
    with pytest.raises(InputError, match="not at 3 m"):
        compare(args(a, a, distances=[3.0]))
    with pytest.raises(DataError, match="no per-query results for method 'ncc'"):
        compare(args(a, a, method_b="ncc"))
    with pytest.raises(DataError, match="does not exist"):
        compare(args(a, tmp_path / "nowhere"))


def test_sets_evaluations_pool_each_sets_worlds(tmp_path):
    rng = np.random.default_rng(2)
    parts = {}
    for run in ("a", "b"):
        write(tmp_path / run, {"sets": {}, "config": {}})
        for member, n in (("w0", 100), ("w1", 200)):
            best = rng.integers(1, 30, 5).astype(float)
            parts[run, member] = 100 * best / n
            write(tmp_path / run / "unseen" / member, results(best.tolist(), best.tolist(), n_candidates=n))
    (row,) = compare(args(tmp_path / "a", tmp_path / "b", distances=[5.0]))
    a = np.concatenate([parts["a", "w0"], parts["a", "w1"]])
    b = np.concatenate([parts["b", "w0"], parts["b", "w1"]])
    assert row["set"] == "unseen" and row["n_queries"] == 10 and row["n_candidates"] is None
    assert row["mean_a"] == pytest.approx(a.mean()) and row["diff"] == pytest.approx((b - a).mean())


def test_the_command_prints_the_table_and_writes_json(pair, tmp_path):
    a, b, _ = pair
    out = tmp_path / "cmp.json"
    cmd = [sys.executable, "-m", "planet_nn.cli", "compare", str(a), str(b), "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "95% interval" in done.stdout and done.stdout.count("zone") == 2
    saved = json.loads(out.read_text())
    assert saved["rows"] == compare(args(a, b, draws=10000))
    bad = subprocess.run([*cmd[:4], str(a), str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("error:") and len(bad.stderr.splitlines()) == 1


def test_rank_one_hits_count_every_query_and_who_gained_them(tmp_path):
    """R@1 over all queries (none within d: a miss in that run); gained / lost count the
    queries only B, or only A, ranks first."""
    ones = [1.0] * 5
    a = write(tmp_path / "a", results([1.0, 1.0, 3.0, None, 1.0], ones, n_candidates=100))
    b = write(tmp_path / "b", results([1.0, 2.0, 1.0, 1.0, 1.0], [*ones[:4], 2.0], n_candidates=100))
    five, ten = compare(args(a, b))
    assert five["recall1_a"] == pytest.approx(3 / 5) and five["recall1_b"] == pytest.approx(4 / 5)
    assert (five["rank1_gained"], five["rank1_lost"]) == (2, 1)
    assert five["n_queries"] == 4  # the shares still pair only queries found in both
    assert (ten["recall1_a"], ten["recall1_b"], ten["rank1_gained"], ten["rank1_lost"]) == (1.0, 0.8, 0, 1)
