"""v1 in ``planet-nn evaluate``: the rover's 4 views against twin-world views (thesis 4.4).

A config with a ``v1:`` section (``configs/search/eval_v1_tiny.yaml``) evaluates a
MatchOffsetNet on the same queries as the v0 protocol (each region's
:func:`~planet_nn.evaluation.region_queries`) in two ways:

- first pass: every pre-rendered candidate of the region (``planet-nn candidates``, rendered
  here if absent) ranked through its map index, one query forward plus a matrix product;
  the estimate is the best candidate (``v1_first``) or the best candidate plus its
  predicted offset (``v1_offset``);
- hybrid (``v1_hybrid``): :func:`~planet_nn.search.hybrid.hybrid_search` from the same
  index, the twin renderer in the loop (new candidates where the offsets point, kept in
  the region).

Beside them, on the same queries: the v0 model (``v0_model`` / ``--v0-model``) and the
classical baselines of the config's ``methods``, as the v0 protocol runs them (top-down
query against the orbital windows). Writes::

    OUT/config.yaml, OUT/results.json   the resolved config; per region the table rows,
                                        per-query errors and estimates, the hybrid tracks
    OUT/table.md                        the table (one per region)
    OUT/error_cdf_<region>.png          error distribution of every method
    OUT/tracks_<region>.png             the refinement of each candidate for a few queries
    OUT/overlay_/top1_/heatmap_/best_n  the v0 protocol's figures (v0 and the baselines)
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.config import save_config, to_dict
from planet_nn.errors import DataError, InputError
from planet_nn.fileio import write_results
from planet_nn.search.config import EvalConfig

LABELS = {
    "v0": "v0 (top-down vs orbital)",
    "v1_first": "v1 first pass",
    "v1_offset": "v1 + offset",
    "v1_hybrid": "v1 hybrid",
}


def evaluate_v1(
    cfg: EvalConfig, scorer: Any, v0_scorer: Any = None, zone: Any = None, progress: bool = True
) -> dict:
    """Run the v1 evaluation and write its outputs; returns the results (also results.json)."""
    from planet_nn.evaluation import check_window, model_input_px, region_queries, zone_bounds_of
    from planet_nn.search.adapters import model_input_hw, model_version

    if cfg.v1 is None:
        raise InputError(
            "this config has no v1 section; a v0 model is evaluated with configs/search/eval_tiny.yaml"
        )
    if scorer is None or model_version(scorer) != "v1":
        raise InputError("a v1 evaluation needs a v1 model (MatchOffsetNet): pass --checkpoint or --onnx")
    if v0_scorer is not None and model_version(v0_scorer) != "v0":
        raise InputError("the v0 row needs a v0 model (one top-down image); v0_model is a v1 model")
    if cfg.sun_align or cfg.mirror or cfg.rotation_looks_deg:
        raise InputError(
            "sun_align, mirror and rotation_looks_deg turn orbital windows (v0); "
            "a v1 config must leave them off"
        )
    if zone is None:
        from planet_nn.data.shards import load_zone

        zone = load_zone(cfg.dataset, cfg.zone)
    check_window(cfg, zone)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    save_config(cfg, out / "config.yaml")
    hw = model_input_hw(scorer)
    cands, cand_path, index, index_path, cost = _candidates(cfg, zone, scorer, hw, out, progress)
    zone_bounds = zone_bounds_of(cfg, zone)
    grid_methods = [m for m in cfg.methods if m != "model"] + (["model"] if v0_scorer is not None else [])
    v0_px = model_input_px(v0_scorer, cfg.input_px) if v0_scorer is not None else cfg.input_px
    renderer = _Renderer(cfg.dataset, zone.zone, hw, math.radians(cands.meta["yaw_deg"]))
    results: dict[str, Any] = {
        "config": to_dict(cfg),
        "zone": zone.zone,
        "candidates": {
            "file": str(cand_path),
            "index": str(index_path),
            "count": len(cands),
            "step_m": cands.meta["step_m"],
            "region_m": cands.meta["region_m"],
            "yaw_deg": cands.meta["yaw_deg"],
            **cost,  # rendered in this run, and how long it took (once, not per query)
        },
        "regions": {},
    }
    panels = []
    for region in cfg.regions:
        picked = region_queries(cfg, region, zone, zone_bounds)
        grid_res: dict[str, Any] = {}
        if grid_methods:
            from planet_nn.evaluation import evaluate_region

            gcfg = dataclasses.replace(cfg, methods=grid_methods)
            grid_res, panel = evaluate_region(gcfg, region, zone, picked, v0_scorer, v0_px, out, progress)
            panels.append(panel)
        res = _v1_region(cfg, region, zone, picked, scorer, index, renderer, hw, progress)
        rows, per_query = _grid_rows(grid_res), {m: v for m, v in _grid_errors(grid_res).items()}
        rows.update(res.pop("rows"))
        per_query.update(res["per_query"])
        res["table"] = [{"method": m, "label": LABELS.get(m, m), **rows[m]} for m in _order(rows)]
        res["per_query"] = per_query
        if grid_res:
            res["grid_protocol"] = grid_res  # the v0 protocol's results of v0 and the baselines
        if cfg.figures:
            _figures(cfg, region, zone, picked, res, out)
        results["regions"][region.name] = res
    if panels and cfg.figures:
        from planet_nn.viz import plot_best_n

        title = f"Best N within distance d (v0 and baselines on the orbital grid) — zone {zone.zone}"
        plot_best_n(panels, out / "best_n.png", title=title)
    write_results(out, results, format_table(results))
    print(f"wrote {out / 'results.json'}, {out / 'table.md'}{' and figures' if cfg.figures else ''} in {out}")
    return results


def _order(rows: dict) -> list[str]:
    """Table order: v0, the v1 rows, then the baselines as the config lists them."""
    first = [m for m in ("v0", "v1_first", "v1_offset", "v1_hybrid") if m in rows]
    return first + [m for m in rows if m not in first]


def _grid_rows(grid_res: dict) -> dict[str, dict]:
    """Table rows of the v0 protocol's methods (the model is the v0 row): top-1 window centre."""
    from planet_nn.metrics import localisation_row

    rows = {}
    for method, m in grid_res.get("methods", {}).items():
        pq = grid_res["per_query"][method]
        d5 = m["distances_m"].index(5.0)
        best5 = [np.nan if b[d5] is None else b[d5] for b in pq["best_n"]]
        n = grid_res["n_candidates"]
        rows["v0" if method == "model" else method] = localisation_row(
            pq["top1_error_m"], best5, n, n, 0, m["seconds_per_query_mean"] or 0.0
        )
    return rows


def _grid_errors(grid_res: dict) -> dict[str, dict]:
    return {
        ("v0" if method == "model" else method): {"error_m": pq["top1_error_m"], "xy_m": pq["top1_xy_m"]}
        for method, pq in grid_res.get("per_query", {}).items()
    }


def run(args) -> int:
    """``planet-nn evaluate`` with a config that has a ``v1:`` section."""
    from planet_nn.evaluation import load_eval_config

    cfg = load_eval_config(args)
    scorer, v0_scorer = load_v1_models(args, cfg)
    evaluate_v1(cfg, scorer, v0_scorer, progress=not args.quiet)
    return 0


def load_v1_models(args, cfg: EvalConfig) -> tuple[Any, Any]:
    """(the v1 model of --checkpoint / --onnx, the v0 model of --v0-model or v0_model or None),
    each refused with one line when it is the other kind."""
    from planet_nn.search.adapters import load_model_as

    if args.checkpoint and args.onnx:
        raise InputError("give either --checkpoint or --onnx, not both")
    path = args.checkpoint or args.onnx
    if not path:
        raise InputError("a v1 evaluation needs the v1 model: pass --checkpoint CKPT or --onnx DIR")
    flag = "--checkpoint" if args.checkpoint else "--onnx"
    scorer = load_model_as(path, "v1", flag)
    v0_path = args.v0_model or cfg.v0_model
    v0 = load_model_as(v0_path, "v0", "--v0-model" if args.v0_model else "v0_model") if v0_path else None
    return scorer, v0


# ----------------------------------------------------------------------------- candidates


def _candidates(cfg: EvalConfig, zone, scorer, hw: tuple[int, int], out: Path, progress: bool):
    """(candidate views, their file, the model's map index of them, its file, the render cost)."""
    from planet_nn.search.candidates import candidate_index, candidate_spec, ensure_candidates

    path = Path(cfg.v1.candidates) if cfg.v1.candidates else out / f"candidates_{zone.zone}.npz"
    spec = candidate_spec(cfg.dataset, zone.zone, cfg.v1.step_m, hw)
    t0 = time.perf_counter()
    cands, rendered = ensure_candidates(path, spec, cfg.v1.part_size, progress, keys=VALIDITY)
    cost = {
        "rendered_now": rendered,
        "render_seconds": round(time.perf_counter() - t0, 2) if rendered else None,
    }
    if rendered:
        print(f"rendered {len(cands)} candidates into {path} in {cost['render_seconds']:.1f} s")
    index, index_path, built = candidate_index(scorer, cands, path, cfg.search.batch_size, progress)
    print(f"candidate index {index_path}: {len(index)} candidates ({'built' if built else 'reused'})")
    return cands, path, index, index_path, cost


# a candidate file made by hand (another step or region) is welcome; these must match
VALIDITY = ("zone", "yaw_deg", "input_hw", "twin_sha256")


class _Renderer:
    """The twin renderer of the hybrid search: (N, 2) metres -> (N, 4, H, W) float tensor,
    positions kept inside the search area (the rover is known to be in it)."""

    def __init__(self, root, zone: str, hw: tuple[int, int], yaw_rad: float) -> None:
        self.args, self.yaw_rad = (root, zone, hw), yaw_rad
        self.twin = None
        self.area: tuple[float, float, float, float] | None = None

    def __call__(self, xy_m: np.ndarray):
        import torch

        from planet_nn.data.twin_views import TwinViewRenderer

        if self.twin is None:
            self.twin = TwinViewRenderer(*self.args)
        x0, y0, x1, y1 = self.area
        xy = np.clip(np.asarray(xy_m, np.float64), [x0, y0], [x1, y1])
        views = self.twin.render(xy, self.yaw_rad)
        return torch.from_numpy(views.astype(np.float32) / 255.0)


# ----------------------------------------------------------------------------- one region


def _v1_region(cfg, region, zone, picked, scorer, index, renderer, hw, progress: bool) -> dict:
    """First pass, first pass + offset and hybrid search of the v1 model on the region's queries."""
    import torch
    from tqdm import tqdm

    from planet_nn.data.datasets import resize_stack
    from planet_nn.metrics import best_n, localisation_row
    from planet_nn.search.hybrid import hybrid_search

    bounds, grid, queries = picked
    area = (float(grid.x_m[0]), float(grid.y_m[-1]), float(grid.x_m[-1]), float(grid.y_m[0]))
    sub = _index_in(index, area, region.name)
    renderer.area = area
    truth = zone.xy_m[queries]
    n_hybrid = len(queries) if cfg.v1.hybrid_queries is None else min(cfg.v1.hybrid_queries, len(queries))
    found: dict[str, list] = {"v1_first": [], "v1_offset": []}  # (estimate, Best N @ 5 m, seconds)
    hybrid = []
    proj = torch.from_numpy(sub.proj)
    for k, q in enumerate(tqdm(queries, desc=f"{region.name} v1", disable=not progress)):
        query = torch.from_numpy(resize_stack(zone.views[q], hw).astype(np.float32) / 255.0)[None]
        t0 = time.perf_counter()
        with torch.inference_mode():
            f_q = scorer.encode_query(query)
            scores = scorer.score_projected(f_q, proj).float().numpy()
            top = int(np.argmax(scores))
            top_offset = scorer.offset_projected(f_q, proj[top : top + 1]).double().numpy()[0]
        seconds = time.perf_counter() - t0
        if not np.isfinite(scores).all() or not np.isfinite(top_offset).all():
            raise DataError("the v1 model gives non-finite scores or offsets; it is broken (a diverged run?)")
        found["v1_first"].append((sub.xy_m[top], best_n(scores, sub.xy_m, truth[k], [5.0])[0], seconds))
        corrected = offset_best_n(scorer, f_q, proj, scores, sub.xy_m, truth[k], 5.0)
        found["v1_offset"].append((sub.xy_m[top] + top_offset, corrected, seconds))
        if k < n_hybrid:
            hybrid.append(hybrid_search(scorer, query, renderer, cfg.v1.hybrid, index=sub))
    rows, per_query = {}, {}
    n = len(sub)
    for name, got in found.items():
        xy = np.array([g[0] for g in got]).reshape(-1, 2)
        err = np.hypot(*(xy - truth).T)
        rows[name] = localisation_row(err, [g[1] for g in got], n, n, 0, [g[2] for g in got])
        per_query[name] = {"error_m": err.tolist(), "xy_m": xy.tolist()}
    if hybrid:
        xy = np.array([h.xy_m for h in hybrid])
        err = np.hypot(*(xy - truth[: len(hybrid)]).T)
        best5 = [_first_within(h, t, 5.0) for h, t in zip(hybrid, truth, strict=False)]
        rows["v1_hybrid"] = localisation_row(
            err,
            best5,
            [len(h.tracks) for h in hybrid],
            [h.n_scored for h in hybrid],
            [h.n_rendered for h in hybrid],
            [h.seconds for h in hybrid],
        )
        per_query["v1_hybrid"] = {"error_m": err.tolist(), "xy_m": xy.tolist()}
    return {
        "bounds_m": [float(v) for v in bounds],
        "search_area_m": list(area),
        "query_ids": [int(zone.index[q]) for q in queries],
        "query_xy_m": truth.tolist(),
        "v1_candidates": n,
        "rows": rows,
        "per_query": per_query,
        "hybrid": [_hybrid_json(h) for h in hybrid],
    }


def offset_best_n(
    scorer,
    f_q,
    proj,
    scores: np.ndarray,
    xy_m: np.ndarray,
    truth_xy_m: np.ndarray,
    radius_m: float,
    chunk: int = 64,
) -> float:
    """Best N within ``radius_m`` of the offset-corrected candidates (candidate + its offset),
    ranked by score; NaN if none. The same number as ``best_n`` over every corrected candidate,
    but the offsets are computed best-scored first, ``chunk`` at a time, until one lands
    within the radius: a correlation offset head costs milliseconds per candidate."""
    import torch

    from planet_nn.metrics import ranks_of

    ranks = ranks_of(scores)
    order = np.argsort(-scores, kind="stable")
    for i in range(0, len(order), chunk):
        rows = order[i : i + chunk]
        with torch.inference_mode():
            off = scorer.offset_projected(f_q, proj[torch.from_numpy(rows)]).double().numpy()
        if not np.isfinite(off).all():
            raise DataError("the v1 model gives non-finite offsets; it is broken (a diverged run?)")
        near = np.hypot(*(xy_m[rows] + off - truth_xy_m).T) <= radius_m + 1e-9
        if near.any():
            return float(ranks[rows[near]].min())
    return math.nan


def _index_in(index, area, name: str):
    """The part of the candidate index inside ``area`` (x0, y0, x1, y1), as a MapIndex."""
    from planet_nn.search.index import MapIndex

    x0, y0, x1, y1 = area
    xy, tol = index.xy_m, 1e-6
    sel = np.flatnonzero(
        (xy[:, 0] >= x0 - tol) & (xy[:, 0] <= x1 + tol) & (xy[:, 1] >= y0 - tol) & (xy[:, 1] <= y1 + tol)
    )
    if not len(sel):
        raise DataError(
            f"region {name}: no pre-rendered candidate lies in its search area {list(area)}; "
            "render the candidates over the region (planet-nn candidates --region ...)"
        )
    meta = {**index.meta, "start": 0, "stop": len(sel), "total": len(sel)}
    return MapIndex(proj=index.proj[sel], xy_m=xy[sel], fingerprint=index.fingerprint, meta=meta)


def _first_within(result, truth: np.ndarray, radius_m: float) -> float:
    """Best N of a hybrid search: 1-based rank of the first refined candidate (best score
    first) whose estimate lies within ``radius_m`` of the truth; NaN when none does."""
    for k, t in enumerate(result.tracks):
        if np.hypot(*(t.estimate_xy_m - truth)) <= radius_m:
            return float(k + 1)
    return float("nan")


def _hybrid_json(h) -> dict:
    return {
        "xy_m": h.xy_m.tolist(),
        "spread_m": h.spread_m,
        "score": h.score,
        "n_scored": h.n_scored,
        "n_rendered": h.n_rendered,
        "seconds": h.seconds,
        "tracks": [
            {
                "path_xy_m": t.path_xy_m.tolist(),
                "path_scores": t.path_scores.tolist(),
                "offset_m": t.offset_m.tolist(),
                "estimate_xy_m": t.estimate_xy_m.tolist(),
            }
            for t in h.tracks
        ],
    }


def _figures(cfg, region, zone, picked, res: dict, out: Path) -> None:
    from planet_nn.evaluation import map_crop
    from planet_nn.viz import plot_error_cdf, plot_tracks

    _, grid, queries = picked
    crop, extent = map_crop(zone, grid)
    items = [
        {
            "truth_xy_m": res["query_xy_m"][k],
            "estimate_xy_m": h["xy_m"],
            "label": f"location {int(zone.index[queries[k]])}",
            "tracks": h["tracks"],
        }
        for k, h in enumerate(res["hybrid"][: cfg.v1.tracks_queries])
    ]
    if items:
        title = f"hybrid search, region {region.name}: start, steps and estimate of each refined candidate"
        x0, y0, x1, y1 = res["search_area_m"]  # where the queries and every candidate lie, + 5 m
        view = (x0 - 5.0, x1 + 5.0, y0 - 5.0, y1 + 5.0)
        plot_tracks(crop, extent, items, out / f"tracks_{region.name}.png", title=title, view_m=view)
    errors = {m["method"]: res["per_query"][m["method"]]["error_m"] for m in res["table"]}
    plot_error_cdf(
        errors, out / f"error_cdf_{region.name}.png", title=f"localisation error, region {region.name}"
    )


# ----------------------------------------------------------------------------- table


def _num(v: Any, fmt: str) -> str:
    return format(v, fmt) if v is not None and np.isfinite(v) else "-"


def format_table(results: dict) -> str:
    """One Markdown table per region: every method's top-1 accuracy, errors, Best N and cost."""
    c = results["candidates"]
    lines = []
    for name, r in results["regions"].items():
        lines += [
            f"Region {name} of zone {results['zone']}: {len(r['query_ids'])} queries; v1 first pass over "
            f"{r['v1_candidates']} pre-rendered candidates every {c['step_m']:g} m ({c['file']}), "
            f"grid methods over {r.get('grid_protocol', {}).get('n_candidates', '-')} orbital windows.",
            "",
            "| method | queries | top-1 <= 2 m | <= 5 m | <= 10 m | median error | p90 error | Best N @5 m "
            "| % cand. | scored / query | rendered / query | s / query |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for m in r["table"]:
            best = _num(m["best_n_5m"], ".1f")
            if m["best_n_5m_found"] < m["n_queries"]:
                best += f" ({m['best_n_5m_found']}/{m['n_queries']} found)"
            lines.append(
                f"| {m['label']} | {m['n_queries']} | {_num(m['within_2m'], '.0%')} | "
                f"{_num(m['within_5m'], '.0%')} | {_num(m['within_10m'], '.0%')} | "
                f"{_num(m['error_median_m'], '.1f')} m | {_num(m['error_p90_m'], '.1f')} m | {best} | "
                f"{_num(m['best_n_5m_pct'], '.1f')} | {_num(m['scored_per_query'], '.0f')} | "
                f"{_num(m['rendered_per_query'], '.0f')} | {_num(m['seconds_per_query'], '.3f')} |"
            )
        lines.append("")
    lines.append(
        "Grid methods (v0, baselines): top-1 window centre of the orbital grid. v1 first pass: best "
        "pre-rendered candidate; + offset: plus its predicted offset; hybrid: the refined estimate. "
        "Best N @5 m: rank of the first candidate (hybrid: refined candidate) within 5 m; % cand.: of "
        "the ranked list. Pre-rendering is done once (planet-nn candidates) and not counted per query."
    )
    return "\n".join(lines)
