"""One table over several evaluation sets: the in-distribution zone and every held-out set.

``python evaluate.py --config configs/search/eval_heldout_tiny.yaml --onnx MODEL`` runs the
Best-N protocol of :mod:`planet_nn.evaluation` (the ``base`` config's grid, search, methods
and distances, the whole test zone as the region) on each set of ``sets``. A set is a
dataset folder or a suite of worlds (its members' queries are pooled); evaluation-only data
is welcome here, it is what it is for. Writes::

    OUT/config.yaml            the resolved EvalSetsConfig
    OUT/results.json           per set and method: the pooled summary (planet_nn.metrics),
                               Best N as % of candidates, the targets, the sun slice
    OUT/table.md               the tables below, in Markdown
    OUT/<set>/<member>/        each member's own evaluation folder (results, figures) and
                               evaluated.json, what made its results: a rerun reads back a
                               member whose config, model, data and code are unchanged
                               (planet_nn.evaluation_reuse; --fresh evaluates every member)

Table 1, one row per set and method: Best N @ 5 m and @ 10 m (mean rank, and as % of the
candidates), R@1 within 5 m, median top-1 error, and for the model whether it meets the
held-out targets (R@1 at least ``target_recall_ratio`` x the in-distribution set's, Best N @
10 m at most ``target_best_n_10m_pct`` % of candidates, better than NCC and random). The first
set is the in-distribution reference of the verdict; sets marked ``reference`` after it are
more references (no targets of their own), and a table after table 1 gives each held-out
set's R@1 as a ratio of each reference's.
Table 2 slices the model's queries by the rover's sun elevation (``sun_bins_deg``), table 3 by
how far the rover's sun azimuth lies from its map's (``sun_offset_bins_deg``: the orbiter and
the rover see a place at different times of day), a table after it by how far the rover's
cameras lie off the image axes (``heading_bins_deg``; shown where some query falls beyond the
first bin: every training set's rovers face north); table 4, for a set of several worlds, gives
the model's result on each beside its orbital sun and crater density (from ``suite.json``), so
a world's difficulty and its light can be told apart. A rover sun group shares one azimuth, so
table 3's bins hold whole groups: a few suns per bin, not independent queries, often of a few
worlds; both slice tables therefore also give each bin's R@1 against its own worlds'
(``recall@1_5m_vs_world``), so a hard world is not read as its light.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.config import load_config, read_yaml, require, save_config, to_dict
from planet_nn.errors import DataError, InputError
from planet_nn.fileio import write_results


@dataclasses.dataclass
class EvalSetConfig:
    """One row group of the table: a dataset folder or suite, and its zone."""

    name: str = "in-distribution"  # row label (the first set is the in-distribution reference)
    dataset: str = "DATA"  # dataset folder or suite folder
    zone: str = "test"  # zone of each member to evaluate on
    members: list[str] | None = None  # a suite's members to evaluate, e.g. [w000, w001]; null = all
    num_queries: int | None = None  # this set's test locations; null = the config's num_queries
    # an in-distribution reference beside the first set: no targets of its own, and every
    # held-out R@1 is also given as a ratio of its R@1 (the first set is always a reference)
    reference: bool = False

    def __post_init__(self) -> None:
        require(bool(self.name.strip()), "sets[].name must not be empty")
        require(self.members is None or len(self.members) >= 1, "sets[].members must name at least one")
        require(self.num_queries is None or self.num_queries >= 1, "sets[].num_queries must be >= 1")


@dataclasses.dataclass
class EvalSetsConfig:
    """``evaluate.py`` over several sets (a config with ``sets:``)."""

    base: str = "configs/search/eval_tiny.yaml"  # EvalConfig YAML: grid, search, methods, distances
    base_overrides: list[str] = dataclasses.field(default_factory=list)  # key=value for the base config
    out: str = "runs/eval_sets"  # output folder
    num_queries: int = 200  # test locations per set (split evenly over a suite's members)
    sets: list[EvalSetConfig] = dataclasses.field(default_factory=list)  # first = in-distribution
    sun_bins_deg: list[float] = dataclasses.field(default_factory=lambda: [10.0, 20.0, 40.0, 60.0])
    # the rover's sun azimuth from its map's (absolute difference, degrees): table 3's bins
    sun_offset_bins_deg: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, 10.0, 20.0, 30.0, 40.0, 90.0]
    )
    # how far the rover's cameras lie off the image axes (its heading modulo 90 deg, folded to
    # 0-45 deg: 0 for a rover facing north, as every training set's): the heading slice's bins
    heading_bins_deg: list[float] = dataclasses.field(default_factory=lambda: [0.0, 15.0, 30.0, 45.0])
    target_recall_ratio: float = 0.8  # held-out R@1 5 m >= this x the in-distribution R@1
    target_best_n_10m_pct: float = 2.5  # held-out Best N @ 10 m <= this % of the candidates

    def __post_init__(self) -> None:
        require(len(self.sets) >= 1, "sets must list at least one evaluation set (dataset + name)")
        names = [s.name for s in self.sets]
        require(len(set(names)) == len(names), f"sets[].name must be unique, got {names}")
        require(self.num_queries >= 1, "num_queries must be >= 1")
        refs = reference_names(self)
        require(
            names[: len(refs)] == refs,
            "sets[].reference: the in-distribution references come first, before every held-out set",
        )
        for key in ("sun_bins_deg", "sun_offset_bins_deg", "heading_bins_deg"):
            b = getattr(self, key)
            require(len(b) >= 2 and all(np.diff(b) > 0), f"{key} must be increasing edges")


# ----------------------------------------------------------------------------- command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from planet_nn.evaluation import add_arguments as add_eval_arguments

    add_eval_arguments(parser)
    parser.add_argument(
        "--fresh",
        action="store_true",
        help="configs with sets: evaluate every member again, even one whose folder holds the results "
        "of an identical evaluation (the same config, model, data and code)",
    )


def run(args: argparse.Namespace) -> int:
    """``planet-nn evaluate``: a config with ``sets:`` gives the table over sets, else one zone."""
    from planet_nn import evaluation
    from planet_nn.search.config import EvalConfig

    if not is_sets_config(args.config):
        if args.fresh:
            raise InputError(
                "--fresh evaluates the members of a config with sets: again; a one-zone evaluation "
                "keeps only its map index, which it rebuilds whenever model, map or grid change"
            )
        if evaluation.load_eval_config(args).v1 is not None:
            from planet_nn.evaluation_v1 import run as run_v1

            return run_v1(args)
        return evaluation.run(args)
    if args.v0_model:
        raise InputError("--v0-model names the v0 row of a v1 evaluation; a config with sets: takes none")
    overrides = list(args.overrides) + ([f"out={args.out}"] if args.out else [])
    cfg = load_config(EvalSetsConfig, args.config, overrides)
    methods = load_config(EvalConfig, cfg.base, cfg.base_overrides).methods
    scorer = evaluation.load_scorer(args, methods)
    source = evaluation.model_source(args, scorer)
    evaluate_sets(cfg, scorer=scorer, progress=not args.quiet, model_source=source, fresh=args.fresh)
    return 0


LOOK_KEYS = ("mirror", "rotation_looks")  # results.json records of the test-time looks


def is_sets_config(path: str) -> bool:
    """True when the YAML at ``path`` is an EvalSetsConfig (it has ``sets:``)."""
    return "sets" in read_yaml(path)


def slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower() or "set"


# ----------------------------------------------------------------------------- data


def _member_config(base: Any, s: EvalSetConfig, member: Path, n_queries: int, out: Path):
    """The base EvalConfig aimed at one member's zone, the whole zone as the one region."""
    from planet_nn.search.config import RegionConfig

    return dataclasses.replace(
        base,
        dataset=str(member),
        zone=s.zone,
        out=str(out),
        regions=[RegionConfig(name="zone", size_m=None, num_queries=n_queries)],
        index_dir=None,
    )


def set_members(s: EvalSetConfig) -> list[Path]:
    """The dataset folders of set ``s``: its suite's members (those of ``s.members`` only, in
    the suite's order), or the dataset folder itself."""
    from planet_nn.data.suite import member_roots

    members = member_roots(s.dataset)
    if s.members is None:
        return members
    unknown = sorted(set(s.members) - {m.name for m in members})
    if unknown:
        raise InputError(
            f"set {s.name!r}: {s.dataset} has no member {', '.join(unknown)} "
            f"(it has {', '.join(m.name for m in members)})"
        )
    return [m for m in members if m.name in s.members]


# ----------------------------------------------------------------------------- protocol


def evaluate_sets(
    cfg: EvalSetsConfig,
    scorer: Any = None,
    progress: bool = True,
    model_source: str | None = None,
    fresh: bool = False,
) -> dict:
    """Evaluate every set, pool each suite's members, write and print the tables.

    ``model_source``: the path the scorer was loaded from, recorded in ``results["model"]``.
    A member whose folder holds the results of an identical evaluation (``evaluation_reuse``:
    the same config, model, data and code) is read back, not evaluated again, unless ``fresh``.
    """
    from planet_nn.evaluation import evaluate, model_record
    from planet_nn.evaluation_reuse import member_stamp, stored_result, write_stamp
    from planet_nn.search.config import EvalConfig

    base = load_config(EvalConfig, cfg.base, cfg.base_overrides)
    if base.v1 is not None:
        raise InputError(f"base {cfg.base} is a v1 config; the table over sets evaluates v0 models only")
    distances = [float(d) for d in base.distances_m]
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    save_config(cfg, out / "config.yaml")
    pooled: dict[str, dict[str, Any]] = {}
    record = None  # results.json's model, as the members' evaluations recorded it
    looks: dict[str, Any] = {}  # the test-time looks ("mirror", "rotation_looks") the members ran with
    for s in cfg.sets:
        members = set_members(s)
        k, n_set = len(members), s.num_queries or cfg.num_queries
        shares = [n_set // k + (i < n_set % k) for i in range(k)]
        per_method: dict[str, dict[str, list]] = {}
        sun: list[float] = []
        offset: list[float] = []
        heading: list[float] = []
        turns: list[int] = []
        evaluated: list[str] = []
        for member, n in zip(members, shares, strict=True):
            if n == 0:
                continue
            evaluated.append(member.name)
            member_out = out / slug(s.name) / member.name
            mcfg = _member_config(base, s, member, n, member_out)
            stamp = member_stamp(to_dict(mcfg), model_record(scorer, model_source), member)
            member_result = None if fresh else stored_result(member_out, stamp)
            if member_result is None:
                member_result = evaluate(mcfg, scorer=scorer, progress=progress, model_source=model_source)
                write_stamp(member_out, stamp)
            else:
                print(
                    f"set {s.name!r}, {member.name}: reused {member_out / 'results.json'} "
                    "(the same config, model, data and code)"
                )
            region = member_result["regions"]["zone"]
            record = member_result.get("model", record)
            looks.update({key: member_result[key] for key in LOOK_KEYS if member_result.get(key) is not None})
            if "sun_align" in member_result:
                turns.append(member_result["sun_align"])
            sun += [np.nan if v is None else v for v in region["query_sun_elevation_deg"]]
            offset.extend(_sun_offsets(region["query_sun_azimuth_deg"], member_result["map_sun_azimuth_deg"]))
            heading.extend(_camera_axis_offsets(region["query_heading_deg"]))
            for method, pq in region["per_query"].items():
                d = per_method.setdefault(method, {"best_n": [], "frac": [], "err": []})
                best = np.asarray(pq["best_n"], np.float64)
                d["best_n"].append(best)
                d["frac"].append(best / region["n_candidates"])
                d["err"].append(np.asarray(pq["top1_error_m"], np.float64))
        pooled[s.name] = {
            "dataset": s.dataset,
            "members": [m.name for m in members],
            "methods": {
                m: pool_queries(*(np.concatenate(v[k]) for k in ("best_n", "frac", "err")), distances)
                for m, v in per_method.items()
            },
            "sun_slice": _sun_slice(per_method.get("model"), np.asarray(sun), cfg.sun_bins_deg, distances),
            "sun_offset_slice": _sun_slice(
                per_method.get("model"), np.asarray(offset), cfg.sun_offset_bins_deg, distances, OFFSET_KEY
            ),
            "heading_slice": _sun_slice(
                per_method.get("model"), np.asarray(heading), cfg.heading_bins_deg, distances, HEADING_KEY
            ),
        }
        if turns:  # per member: quarter turns, or the exact turn's degrees
            if turns[0].get("rotation") == "exact":
                pooled[s.name]["sun_turn_deg"] = [t["angle_deg"] for t in turns]
            elif "quarter_turns" in turns[0]:  # one turn per map; heading alignment turns per query
                pooled[s.name]["sun_quarter_turns"] = [t["quarter_turns"] for t in turns]
        if len(evaluated) > 1 and "model" in per_method:
            pooled[s.name]["per_world"] = _per_world(s.dataset, evaluated, per_method["model"], distances)
    results = {"config": to_dict(cfg), "sets": pooled, "targets": _targets(cfg, pooled)}
    if record is not None:
        results["model"] = record
    results.update(looks)
    write_results(out, results, format_tables(results))
    print(f"wrote {out / 'results.json'} and {out / 'table.md'}")
    return results


def pool_queries(best: np.ndarray, frac: np.ndarray, err: np.ndarray, distances: list[float]) -> dict:
    """One method's row of a set (``results.json`` ``sets.<set>.methods.<method>``): the summary
    of pooled per-query Best N (Q, D), Best N / candidates (Q, D) and top-1 errors (Q,)."""
    from planet_nn.metrics import recall_at

    d5, d10 = distances.index(5.0), distances.index(10.0)
    with np.errstate(invalid="ignore"):
        return {
            "n_queries": int(len(best)),
            "best_n_5m": float(np.nanmean(best[:, d5])) if len(best) else None,
            "best_n_10m": float(np.nanmean(best[:, d10])) if len(best) else None,
            "best_n_5m_pct": float(100 * np.nanmean(frac[:, d5])) if len(best) else None,
            "best_n_10m_pct": float(100 * np.nanmean(frac[:, d10])) if len(best) else None,
            "recall@1_5m": recall_at(best[:, d5], 1) if len(best) else None,
            "recall@5_5m": recall_at(best[:, d5], 5) if len(best) else None,
            "top1_error_median_m": float(np.median(err)) if len(err) else None,
        }


OFFSET_KEY = "sun_azimuth_offset_deg"  # a sun_offset_slice row's bin


HEADING_KEY = "camera_axis_off_deg"  # a heading_slice row's bin


def _camera_axis_offsets(heading_deg: list) -> np.ndarray:
    """(Q,) how far each rover's cameras lie off the image axes, [0, 45) degrees (a rover
    exactly 45 deg off is counted in the last bin below 45)."""
    from planet_nn.search.sun_rotation import camera_axis_turn_deg

    off = np.abs(camera_axis_turn_deg(np.radians(np.asarray(heading_deg, np.float64))))
    return np.minimum(off, np.nextafter(45.0, 0.0))


def _sun_offsets(rover_azimuth_deg: list, map_azimuth_deg: float | None) -> np.ndarray:
    """(Q,) each query's rover sun azimuth from its map's (``base.sun.azimuth_gap_deg``, [0, 180]
    degrees); NaN where either is unknown (a dataset made before shards stored the sun, a map
    sidecar without one)."""
    from planet_nn.base.sun import azimuth_gap_deg

    rover = np.array([np.nan if a is None else a for a in rover_azimuth_deg], np.float64)
    return azimuth_gap_deg(rover, np.nan if map_azimuth_deg is None else map_azimuth_deg)


def _sun_slice(
    model: dict | None,
    values: np.ndarray,
    edges: list[float],
    distances: list[float],
    key: str = "sun_elevation_deg",
) -> list:
    """The model's pooled row of each bin [lo, hi) of a per-query value (the rover's sun
    elevation, or with ``key`` OFFSET_KEY its azimuth from the map's), the bin under ``key``.

    ``model`` holds one array per evaluated member; a row's ``recall@1_5m_vs_world`` is the
    mean over its queries of (hit at 5 m - their own member's R@1): the bin's R@1 with the
    worlds' own difficulty taken out, since a bin holds a few sun groups, often of a few worlds."""
    if model is None:
        return []
    best, frac, err = (np.concatenate(model[k]) for k in ("best_n", "frac", "err"))
    world = np.repeat(np.arange(len(model["best_n"])), [len(b) for b in model["best_n"]])  # (Q,) member
    hit = np.nan_to_num(best[:, distances.index(5.0)], nan=np.inf) <= 1  # as metrics.recall_at(., 1)
    world_r1 = {w: hit[world == w].mean() for w in np.unique(world)}
    vs_world = hit - np.array([world_r1[w] for w in world])
    rows = []
    for lo, hi in zip(edges, edges[1:], strict=False):
        sel = (values >= lo) & (values < hi)
        row = {key: [lo, hi], **pool_queries(best[sel], frac[sel], err[sel], distances)}
        row["recall@1_5m_vs_world"] = float(vs_world[sel].mean()) if sel.any() else None
        rows.append(row)
    return rows


def _per_world(dataset: str, names: list[str], model: dict, distances: list[float]) -> list[dict]:
    """The model's summary on each member of a suite, beside what the member was drawn with."""
    from planet_nn.data.suite import read_suite

    try:
        drawn = {w["name"]: w for w in read_suite(Path(dataset))["worlds"]}
    except (DataError, KeyError, TypeError):  # a plain folder or an older suite: no draws to show
        drawn = {}
    rows = []
    for j, name in enumerate(names):
        w = drawn.get(name, {})
        rows.append(
            {
                "member": name,
                "orbital_sun": w.get("orbital_sun"),
                "crater_density_x": w.get("crater_density_x"),
                **pool_queries(model["best_n"][j], model["frac"][j], model["err"][j], distances),
            }
        )
    return rows


def reference_names(cfg: EvalSetsConfig) -> list[str]:
    """The in-distribution references: the first set and every set marked ``reference``."""
    return [s.name for i, s in enumerate(cfg.sets) if i == 0 or s.reference]


def _targets(cfg: EvalSetsConfig, pooled: dict) -> dict[str, dict[str, Any]]:
    """Per held-out set: does the model meet the issue's targets? (None without a model row)

    The verdict divides R@1 by the first set's, as the issue defines it; with more references,
    ``recall_ratio_by_reference`` gives the ratio against each (None where a reference's R@1 is 0)."""
    refs = reference_names(cfg)
    ref_model = {r: pooled[r]["methods"].get("model") for r in refs}
    out = {}
    for name in [n for n in pooled if n not in refs]:
        methods = pooled[name]["methods"]
        m = methods.get("model")
        if m is None or ref_model[refs[0]] is None:
            continue
        by_ref = {
            r: m["recall@1_5m"] / v["recall@1_5m"] if v is not None and v["recall@1_5m"] else None
            for r, v in ref_model.items()
        }
        ratio = by_ref[refs[0]]
        beats = {
            b: m["best_n_10m"] < methods[b]["best_n_10m"] and m["recall@1_5m"] >= methods[b]["recall@1_5m"]
            for b in ("ncc", "random")
            if b in methods
        }
        checks = {
            "recall_ratio": ratio,
            "recall_ok": ratio is not None and ratio >= cfg.target_recall_ratio,
            "best_n_10m_ok": m["best_n_10m_pct"] <= cfg.target_best_n_10m_pct,
            "beats": beats,
        }
        checks["all_ok"] = checks["recall_ok"] and checks["best_n_10m_ok"] and all(beats.values())
        if len(refs) > 1:
            checks["recall_ratio_by_reference"] = by_ref
        out[name] = checks
    return out


# ----------------------------------------------------------------------------- tables


def _num(v: Any, fmt: str) -> str:
    return format(v, fmt) if v is not None and np.isfinite(v) else "-"


def format_tables(results: dict) -> str:
    """The set x method table, then the model's sun-elevation slice, in Markdown."""
    lines = [
        "| set | method | queries | Best N @5 m | Best N @10 m | @5 m % cand. | @10 m % cand. "
        "| R@1 5 m | median top-1 error | targets |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    targets = results.get("targets", {})
    for name, s in results["sets"].items():
        for method, m in s["methods"].items():
            t = targets.get(name) if method == "model" else None
            verdict = "" if t is None else ("met" if t["all_ok"] else "missed: " + _misses(t))
            lines.append(
                f"| {name} | {method} | {m['n_queries']} | {_num(m['best_n_5m'], '.1f')} | "
                f"{_num(m['best_n_10m'], '.1f')} | {_num(m['best_n_5m_pct'], '.1f')} | "
                f"{_num(m['best_n_10m_pct'], '.1f')} | {_num(m['recall@1_5m'], '.2f')} | "
                f"{_num(m['top1_error_median_m'], '.1f')} m | {verdict} |"
            )
    lines += _reference_table(targets)
    lines += _slice_table(results, "sun_slice", "sun_elevation_deg", "rover sun elevation")
    offsets = [row for s in results["sets"].values() for row in s.get("sun_offset_slice", [])]
    if any(row["n_queries"] for row in offsets):  # none for data without the suns' azimuths
        lines += _slice_table(results, "sun_offset_slice", OFFSET_KEY, "rover sun azimuth from the map's")
    off_axes = [row for s in results["sets"].values() for row in s.get("heading_slice", [])[1:]]
    if any(row["n_queries"] for row in off_axes):  # none where every query is in the first bin
        lines += _slice_table(results, "heading_slice", HEADING_KEY, "cameras off the image axes")
    per_world = [(name, row) for name, s in results["sets"].items() for row in s.get("per_world", [])]
    if per_world:
        lines += [
            "",
            "| set | world | orbital sun | crater density | queries | R@1 5 m | Best N @10 m % cand. "
            "| median top-1 error |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for name, row in per_world:
            sun = row["orbital_sun"]
            sun_txt = "-" if not sun else f"{sun['elevation_deg']:.1f} deg from {sun['azimuth_deg']:.0f} deg"
            density = row["crater_density_x"]
            lines.append(
                f"| {name} | {row['member']} | {sun_txt} | "
                f"{'-' if density is None else format(density, '.2f') + 'x K'} | {row['n_queries']} | "
                f"{_num(row['recall@1_5m'], '.2f')} | {_num(row['best_n_10m_pct'], '.1f')} | "
                f"{_num(row['top1_error_median_m'], '.1f')} m |"
            )
    for key, what, shown in (
        ("sun_quarter_turns", "quarter turns", lambda k: str(sorted(set(k)))),
        ("sun_turn_deg", "exact turns in degrees", lambda k: ", ".join(f"{a:.1f}" for a in k)),
    ):
        turned = {name: s[key] for name, s in results["sets"].items() if key in s}
        if turned:
            lines += [
                "",
                f"Sun alignment ({what} of query and map windows, per world): "
                + "; ".join(f"{name} {shown(k)}" for name, k in turned.items()),
            ]
    if "mirror" in results:
        lines += [
            "",
            f"Test-time mirror: each pair also scored mirrored across the line to "
            f"{results['mirror']['across_deg']:g} deg (the model's sun), ranked by the mean",
        ]
    if "rotation_looks" in results:
        from planet_nn.search.looks import turns_text

        turns = turns_text(results["rotation_looks"])
        lines += ["", f"Rotation looks: each pair also scored turned {turns} deg, ranked by the mean"]
    return "\n".join(lines)


def _slice_table(results: dict, slice_key: str, bin_key: str, heading: str) -> list[str]:
    """The Markdown lines of one slice table (``sets.<set>.<slice_key>`` rows, binned by
    ``bin_key``), a blank line first."""
    lines = [
        "",
        f"| set | {heading} | queries | R@1 5 m | R@1 vs its world | Best N @10 m % cand. | "
        "median top-1 error |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, s in results["sets"].items():
        for row in s.get(slice_key, []):
            lo, hi = row[bin_key]
            lines.append(
                f"| {name} | {lo:g}-{hi:g} deg | {row['n_queries']} | {_num(row['recall@1_5m'], '.2f')} | "
                f"{_num(row['recall@1_5m_vs_world'], '+.2f')} | "
                f"{_num(row['best_n_10m_pct'], '.1f')} | {_num(row['top1_error_median_m'], '.1f')} m |"
            )
    return lines


def _reference_table(targets: dict) -> list[str]:
    """The Markdown lines of the R@1 ratios of each held-out set against each in-distribution
    reference (a blank line first); none with one reference."""
    rows = {
        name: t["recall_ratio_by_reference"]
        for name, t in targets.items()
        if "recall_ratio_by_reference" in t
    }
    if not rows:
        return []
    refs = list(next(iter(rows.values())))
    lines = [
        "",
        "| set | " + " | ".join(f"R@1 5 m / {r}'s" for r in refs) + " |",
        "|---|" + "---|" * len(refs),
    ]
    for name, by_ref in rows.items():
        lines.append(f"| {name} | " + " | ".join(_num(by_ref[r], ".2f") for r in refs) + " |")
    return lines


def _misses(t: dict) -> str:
    miss = []
    if not t["recall_ok"]:
        miss.append(f"R@1 ratio {_num(t['recall_ratio'], '.2f')}")
    if not t["best_n_10m_ok"]:
        miss.append("Best N @10 m %")
    miss += [f"vs {b}" for b, ok in t["beats"].items() if not ok]
    return ", ".join(miss)
