"""``planet-nn compare A B``: two evaluations of the same queries, query by query.

A mean Best N is carried by a few hard queries (README, "Thesis scale"), so two models'
means can differ by chance. This command pairs the two runs' per-query Best N (both
``results.json`` of ``planet-nn evaluate``, same region, same query ids) and reports, per
region and distance, each run's mean, median and share of queries found within 1% of the
candidates, the mean difference B - A with a paired bootstrap 95% interval (queries
resampled), and the shares of queries where B ranks the truth higher and where A does (the
rest are ties). Best N is a
percentage of the region's candidates throughout; lower is better. Beside it, R@1 within d
(a candidate within d ranked first) of each run over all the region's queries, and how many
queries B finds at rank 1 that A does not (gained) and the other way round (lost).

A and B are evaluation folders (or their ``results.json``). A folder of a sets evaluation
(``results.json`` with ``sets``) is compared set by set over the sets both hold.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.errors import DataError, InputError
from planet_nn.fileio import write_json_atomic

WITHIN_PCT = 1.0  # "found within 1% of the candidates": the share of queries the README reports


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("a", help="evaluation folder (or results.json) of run A, the reference")
    parser.add_argument("b", help="evaluation folder (or results.json) of run B, compared with A")
    parser.add_argument("--method", default="model", help="method of A compared (default: model)")
    parser.add_argument("--method-b", default=None, help="method of B (default: --method)")
    parser.add_argument("--region", action="append", help="region to compare (default: every common one)")
    parser.add_argument(
        "--distances", type=float, nargs="+", default=[5.0, 10.0], help="distances d, metres (default: 5 10)"
    )
    parser.add_argument("--draws", type=int, default=10000, help="bootstrap resamples (default: 10000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap")
    parser.add_argument("--json", dest="json_out", help="also write the comparison to this JSON file")


def load_results(path: str | Path) -> tuple[Path, dict]:
    """(folder, parsed results.json) of an evaluation folder or its results.json."""
    p = Path(path)
    file = p / "results.json" if p.is_dir() else p
    if not file.is_file():
        raise DataError(f"{file} does not exist; give a folder written by 'planet-nn evaluate'")
    try:
        return file.parent, json.loads(file.read_text())
    except json.JSONDecodeError as exc:
        raise DataError(f"{file} is not valid JSON ({exc})") from None


def paired_difference(a: np.ndarray, b: np.ndarray, draws: int = 10000, seed: int = 0) -> dict[str, float]:
    """Mean of ``b - a`` over paired (Q,) values with a bootstrap 95% interval (Q resampled).

    Returns ``diff``, ``lo``, ``hi``, ``b_better`` and ``a_better`` (shares of pairs with b < a
    and with a < b; the rest are ties).
    """
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    d = b - a
    rng = np.random.default_rng(seed)
    means = np.empty(draws)
    for s in range(0, draws, 1000):  # (1000, Q) index blocks: bounded memory for large Q
        idx = rng.integers(0, len(d), (min(1000, draws - s), len(d)))
        means[s : s + len(idx)] = d[idx].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return {
        "diff": float(d.mean()),
        "lo": float(lo),
        "hi": float(hi),
        "b_better": float(np.mean(b < a)),
        "a_better": float(np.mean(a < b)),
    }


def _shares(region: dict, method: str, d: float, label: str) -> np.ndarray:
    """(Q,) Best N within ``d`` of ``method`` as % of the region's candidates (NaN: none within d)."""
    pq = region.get("per_query", {})
    if method not in pq:
        raise DataError(f"{label} has no per-query results for method {method!r} (it has {sorted(pq)})")
    dists = region["methods"][method]["distances_m"]
    if float(d) not in dists:
        raise InputError(f"{label} was evaluated at {dists} m, not at {d:g} m; choose --distances among them")
    col = dists.index(float(d))
    best = np.array([np.nan if row[col] is None else row[col] for row in pq[method]["best_n"]], np.float64)
    return 100.0 * best / region["n_candidates"]


def paired_shares(ra: dict, rb: dict, args: argparse.Namespace, label: str) -> dict[tuple, tuple]:
    """{(region, d): ((Q',) A's shares, (Q',) B's shares, candidates, (Q,) A's rank-1 hits,
    (Q,) B's)} of two ``results.json``.

    The shares keep only the Q' queries with a candidate within ``d`` in both runs; the hits
    (bool: the best candidate within ``d`` ranked first) cover every query, a query with
    none within ``d`` a miss, as R@1 in the results.
    """
    method_b = args.method_b or args.method
    common = [r for r in ra.get("regions", {}) if r in rb.get("regions", {})]
    names = args.region or common
    missing = [r for r in names if r not in common]
    if missing or not names:
        raise DataError(
            f"{label}: region(s) {missing or names} not in both runs (A has {sorted(ra.get('regions', {}))}, "
            f"B has {sorted(rb.get('regions', {}))})"
        )
    out = {}
    for name in names:
        a_reg, b_reg = ra["regions"][name], rb["regions"][name]
        if a_reg["query_ids"] != b_reg["query_ids"] or a_reg["n_candidates"] != b_reg["n_candidates"]:
            raise DataError(
                f"{label} region {name}: the runs searched different queries or candidates "
                f"({len(a_reg['query_ids'])} / {len(b_reg['query_ids'])} queries, "
                f"{a_reg['n_candidates']} / {b_reg['n_candidates']} candidates); a paired comparison "
                "needs the same dataset, zone, grid, region and seed"
            )
        for d in args.distances:
            a = _shares(a_reg, args.method, d, f"{label} A".strip())
            b = _shares(b_reg, method_b, d, f"{label} B".strip())
            both = np.isfinite(a) & np.isfinite(b)
            # rank 1 as a share, NaN a miss: metrics.recall_at's rule, kept per query here
            first = 100.0 / a_reg["n_candidates"] + 1e-9
            out[(name, float(d))] = (a[both], b[both], int(a_reg["n_candidates"]), a <= first, b <= first)
    return out


def summary_row(
    label: str, region: str, d: float, a: np.ndarray, b: np.ndarray, n_cand, hits: tuple, args
) -> dict:
    """One comparison row from paired (Q',) shares and the (Q,) rank-1 ``hits`` of A and B."""
    hit_a, hit_b = hits
    if len(a) == 0:
        raise DataError(f"{label} region {region}: no query has a candidate within {d:g} m in both runs")
    return {
        "set": label,
        "region": region,
        "distance_m": float(d),
        "n_queries": int(len(a)),
        "n_candidates": n_cand,
        "mean_a": float(a.mean()),
        "mean_b": float(b.mean()),
        "median_a": float(np.median(a)),
        "median_b": float(np.median(b)),
        "within_1pct_a": float(np.mean(a <= WITHIN_PCT)),
        "within_1pct_b": float(np.mean(b <= WITHIN_PCT)),
        **paired_difference(a, b, args.draws, args.seed),
        "recall1_a": float(hit_a.mean()),
        "recall1_b": float(hit_b.mean()),
        "rank1_gained": int((hit_b & ~hit_a).sum()),
        "rank1_lost": int((hit_a & ~hit_b).sum()),
    }


def _members(folder: Path) -> list[str]:
    """``set/member`` folders of a sets evaluation that hold a results.json."""
    return sorted(str(p.parent.relative_to(folder)) for p in folder.glob("*/*/results.json"))


def compare(args: argparse.Namespace) -> list[dict]:
    """The comparison rows of ``args.a`` against ``args.b`` (one evaluation each, or sets).

    A sets evaluation gives one row group per set; a set's members (the worlds of a suite)
    are pooled, each query's share taken of its own member's candidates.
    """
    if args.draws < 100:
        raise InputError(f"--draws must be at least 100 for a 95% interval, got {args.draws}")
    (fa, ra), (fb, rb) = load_results(args.a), load_results(args.b)
    if "sets" not in ra and "sets" not in rb:
        pairs = paired_shares(ra, rb, args, "")
        return [summary_row("", r, d, a, b, n, (ha, hb), args) for (r, d), (a, b, n, ha, hb) in pairs.items()]
    if "sets" not in ra or "sets" not in rb:
        raise DataError(f"one of {args.a} and {args.b} is a sets evaluation and the other is not")
    members_a, members_b = _members(fa), _members(fb)
    sets = sorted({m.split("/")[0] for m in members_a})
    rows = []
    for name in sets:
        mine = [m for m in members_a if m.split("/")[0] == name]
        if [m for m in members_b if m.split("/")[0] == name] != mine:
            continue  # the set is not in B, or holds other worlds there
        pooled: dict[tuple, list] = {}
        for m in mine:
            part = paired_shares(load_results(fa / m)[1], load_results(fb / m)[1], args, m)
            for key, values in part.items():
                pooled.setdefault(key, []).append(values)
        for (r, d), parts in pooled.items():
            a, b, ha, hb = (np.concatenate([p[k] for p in parts]) for k in (0, 1, 3, 4))
            n = parts[0][2] if len({p[2] for p in parts}) == 1 else None
            rows.append(summary_row(name, r, d, a, b, n, (ha, hb), args))
    if not rows:
        raise DataError(f"{args.a} and {args.b} hold no set with the same worlds")
    return rows


def format_rows(rows: list[dict]) -> str:
    """A fixed-width table of :func:`compare`'s rows (Best N in % of the candidates)."""
    head = (
        f"{'set':<30} {'region':<8} {'d':>4} {'Q':>4} {'mean A':>7} {'mean B':>7} {'B - A':>7} "
        f"{'95% interval':>17} {'med A':>6} {'med B':>6} {'<=1% A':>6} {'<=1% B':>6} {'B / A better':>12} "
        f"{'R@1 A -> B':>12} {'gained/lost':>11}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        interval = f"[{r['lo']:+.2f}, {r['hi']:+.2f}]"
        better = f"{r['b_better']:.0%} / {r['a_better']:.0%}"
        gained_lost = f"+{r['rank1_gained']} / -{r['rank1_lost']}"
        lines.append(
            f"{r['set'] or '-':<30} {r['region']:<8} {r['distance_m']:>4g} {r['n_queries']:>4} "
            f"{r['mean_a']:>7.2f} {r['mean_b']:>7.2f} {r['diff']:>+7.2f} "
            f"{interval:>17} {r['median_a']:>6.2f} {r['median_b']:>6.2f} "
            f"{r['within_1pct_a']:>6.0%} {r['within_1pct_b']:>6.0%} {better:>12} "
            f"{r['recall1_a']:>5.2f} -> {r['recall1_b']:.2f} {gained_lost:>11}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    rows = compare(args)
    print(
        "Best N as % of the candidates (lower is better); B - A < 0: B is better; "
        "R@1 within d over all queries, gained / lost: queries only B / only A ranks first"
    )
    print(format_rows(rows))
    if args.json_out:
        out: dict[str, Any] = {"a": str(args.a), "b": str(args.b), "method": args.method, "rows": rows}
        out["method_b"] = args.method_b or args.method
        print(f"wrote {write_json_atomic(args.json_out, out)}")
    return 0
