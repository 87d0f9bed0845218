"""``planet-nn evaluate``: the thesis's Best-N protocol (4.3.2.2) for a model and the baselines.

For every region of the config (default: a 300 m sub-region and the whole test zone), the
candidates are the 50 m windows every 5 m of the zone's orbital map; the queries are test
locations whose true window lies in the region, each given as its top-down reprojection
(v0). The model ranks all candidates through a map index (one query forward + one small
product); SAD, SSD, NCC and random through OpenCV loops. Writes::

    OUT/config.yaml          the resolved EvalConfig
    OUT/results.json         metrics per region and method (see planet_nn.metrics.summarise)
    OUT/best_n.png           Best N against d, shaded spread, one panel per region (fig. 4.10)
    OUT/overlay_<region>.png query, truth and top N on the map for a few queries (fig. 4.9)
    OUT/heatmap_<region>.png the first query's score map
    OUT/top1_<region>.png    the map with every query's truth and each method's top-1
    OUT/scores_<region>.npz  every method's (Q, N) scores, with the query ids and the
                             candidates' and truths' xy (metres): rankings can be redone and
                             pooled without the model (``planet_nn.stored_scores``;
                             ``keep_scores: false`` leaves them out)
    OUT/index/<region>_model.npz  the map index (reused while model, map and grid match)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.config import load_config, save_config, to_dict
from planet_nn.errors import InputError
from planet_nn.fileio import atomic_open, check_out_dir, write_json_atomic
from planet_nn.search.config import EvalConfig, RegionConfig
from planet_nn.search.grid import select_queries, zone_region
from planet_nn.search.scorer import SiameseScorer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, help="evaluation YAML, e.g. configs/search/eval_tiny.yaml")
    parser.add_argument("--checkpoint", help="training checkpoint (.pt) of the model to evaluate")
    parser.add_argument("--onnx", help="folder of an exported ONNX model (instead of --checkpoint)")
    parser.add_argument(
        "--v0-model",
        "--v0-onnx",
        dest="v0_model",
        help="v1 configs: a v0 checkpoint (.pt) or exported folder for the v0 row (overrides v0_model)",
    )
    parser.add_argument("--out", help="output folder (overrides the config's out)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument(
        "overrides", nargs="*", help="config overrides key=value, e.g. regions[0].num_queries=5"
    )


def load_eval_config(args: argparse.Namespace) -> EvalConfig:
    """The EvalConfig of ``--config`` with the overrides and ``--out``, its out checked."""
    overrides = list(args.overrides)
    if args.out:
        overrides.append(f"out={args.out}")
    cfg = load_config(EvalConfig, args.config, overrides)
    check_out_dir(cfg.out, "out")  # the config's out when --out is not given
    return cfg


def run(args: argparse.Namespace) -> int:
    cfg = load_eval_config(args)
    if cfg.v1 is not None:
        raise InputError("this config has a v1 section; planet_nn.evaluation_v1.run evaluates it")
    if args.v0_model or cfg.v0_model:
        raise InputError(
            "--v0-model / v0_model name the v0 row of a v1 evaluation (a config with a v1 section, "
            "e.g. configs/search/eval_v1_tiny.yaml); here the model is --checkpoint or --onnx"
        )
    scorer = load_scorer(args, cfg.methods)
    evaluate(cfg, scorer=scorer, progress=not args.quiet, model_source=model_source(args, scorer))
    return 0


def model_source(args: argparse.Namespace, scorer: SiameseScorer | None) -> str | None:
    """The --checkpoint / --onnx path the scorer came from (None without a model)."""
    return None if scorer is None else str(args.checkpoint or args.onnx)


def model_record(scorer: SiameseScorer | None, source: str | None) -> dict[str, str] | None:
    """``results.json``'s ``model``: where the evaluated model came from and the sha256 of what
    its scores depend on (``scorer_hash``: the graphs of an export, the weights of a checkpoint),
    so a results folder says which model made it."""
    if scorer is None:
        return None
    from planet_nn.search.torch_index import scorer_hash

    return {"source": source or "given in memory", "fingerprint": scorer_hash(scorer)}


def load_scorer(args: argparse.Namespace, methods: list[str]) -> SiameseScorer | None:
    """The model named by --checkpoint / --onnx (None when ``methods`` leave the model out)."""
    if args.checkpoint and args.onnx:
        raise InputError("give either --checkpoint or --onnx, not both")
    scorer = None
    if "model" in methods:
        from planet_nn.search.adapters import load_model, model_version, torch_api

        if args.checkpoint:
            if Path(args.checkpoint).is_dir():
                raise InputError(
                    f"--checkpoint takes a .pt file; give the exported folder {args.checkpoint} with --onnx"
                )
            scorer = load_model(args.checkpoint)
        elif args.onnx:
            if not Path(args.onnx).is_dir():
                raise InputError(f"ONNX model folder {args.onnx} does not exist")
            scorer = torch_api(load_model(args.onnx))
        else:
            raise InputError(
                "methods include 'model': pass --checkpoint CKPT or --onnx DIR, "
                "or evaluate the baselines only with methods=[sad,ssd,ncc,random]"
            )
        if model_version(scorer) == "v1":
            raise InputError(
                f"{args.checkpoint or args.onnx} is a v1 model (4 views vs twin-world views); this config "
                "evaluates v0: use a config with a v1 section, e.g. configs/search/eval_v1_tiny.yaml"
            )
    return scorer


# ----------------------------------------------------------------------------- model input


def model_input_px(scorer: SiameseScorer, default: int) -> int:
    """The side of the square v0 input of ``scorer`` (``default`` when it does not say)."""
    cfg = getattr(scorer, "cfg", None)
    hw = tuple(getattr(cfg, "input_hw", ()) or getattr(scorer, "input_hw", ()) or ())
    if hw and hw[0] != hw[1]:
        raise InputError(f"v0 evaluation needs a square model input, the model takes {hw}")
    if getattr(cfg, "in_channels", getattr(scorer, "in_channels", 1)) != 1:
        raise InputError("v0 evaluation feeds one grey top-down image; this model takes 4 views (v1)")
    return int(hw[0]) if hw else default


# ----------------------------------------------------------------------------- protocol


def region_bounds(zone_bounds: tuple[float, float, float, float], size_m: float | None):
    """A square of ``size_m`` centred on the zone (the zone itself for None)."""
    if size_m is None:
        return zone_bounds
    x0, y0, x1, y1 = zone_bounds
    if size_m > min(x1 - x0, y1 - y0) + 1e-6:
        raise InputError(
            f"sub-region of {size_m:g} m does not fit the {x1 - x0:.0f} m x {y1 - y0:.0f} m zone; "
            "lower regions[].size_m or use null for the whole zone"
        )
    from planet_nn.data.blocks import centred_square

    return centred_square(zone_bounds, size_m)


def _dataset_margin(cfg: EvalConfig) -> float:
    if cfg.zone_margin_m is not None:
        return cfg.zone_margin_m
    from planet_nn.search.candidates import dataset_margins

    return dataset_margins(cfg.dataset)[0]


def check_window(cfg: EvalConfig, zone: Any) -> None:
    """InputError unless the dataset's query squares are the grid's windows."""
    if abs(zone.square_m - cfg.grid.window_m) > 1e-6:
        raise InputError(
            f"the dataset's queries cover {zone.square_m:g} m but grid.window_m is "
            f"{cfg.grid.window_m:g}; make them equal"
        )


def zone_bounds_of(cfg: EvalConfig, zone: Any) -> tuple[float, float, float, float]:
    """The zone proper of the config's dataset (its orbital map less the margin)."""
    return zone_region(zone.orbital_geo, _dataset_margin(cfg))


def region_queries(cfg: EvalConfig, region: RegionConfig, zone: Any, zone_bounds):
    """(region bounds, its candidate grid, the query rows of ``zone``): what every method of a
    region is evaluated on (v0, v1 and the baselines share the queries)."""
    from planet_nn.search.grid import make_grid

    bounds = region_bounds(zone_bounds, region.size_m)
    grid = make_grid(zone.orbital_geo, cfg.grid.window_m, region.step_m or cfg.grid.step_m, bounds)
    queries = select_queries(zone.xy_m, grid.region, cfg.grid.window_m, region.num_queries, cfg.seed)
    if len(queries) < region.num_queries:  # said, not silent: the figures are over fewer queries
        print(
            f"warning: region {region.name}: num_queries={region.num_queries} but only {len(queries)} of "
            f"the {len(zone)} {zone.zone} locations have their {cfg.grid.window_m:g} m window inside the "
            f"region; evaluating {len(queries)}",
            file=sys.stderr,
        )
    return bounds, grid, queries


def evaluate(
    cfg: EvalConfig,
    scorer: SiameseScorer | None = None,
    zone: Any = None,
    progress: bool = True,
    model_source: str | None = None,
) -> dict:
    """Run the protocol and write the outputs; returns the results dict (also in results.json).

    ``zone`` is a :class:`ZoneArrays`; by default the config's dataset zone is loaded.
    ``model_source``: the path the scorer was loaded from, recorded in ``results["model"]``.
    """
    if zone is None:
        from planet_nn.data.shards import load_zone

        zone = load_zone(cfg.dataset, cfg.zone)
    if "model" in cfg.methods and scorer is None:
        raise InputError("methods include 'model' but no model was given")
    check_window(cfg, zone)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    save_config(cfg, out / "config.yaml")
    input_px = model_input_px(scorer, cfg.input_px) if scorer is not None else cfg.input_px
    zone_bounds = zone_bounds_of(cfg, zone)
    results: dict[str, Any] = {"config": to_dict(cfg), "zone": zone.zone, "regions": {}}
    if scorer is not None:  # before sun alignment wraps it
        results["model"] = model_record(scorer, model_source)
    from planet_nn.search.sun_align import map_sun_azimuth

    sidecar = Path(cfg.dataset) / "zones" / f"{zone.zone}_orbital.json"
    # the orbital map's sun, where its sidecar records one: what the rover's sun is offset from
    results["map_sun_azimuth_deg"] = map_sun_azimuth(sidecar)
    if cfg.rotation_looks_deg and scorer is not None:  # innermost: turned in the model's frame
        from planet_nn.search.looks import with_rotation_looks

        scorer, results["rotation_looks"] = with_rotation_looks(scorer, cfg.rotation_looks_deg)
    if cfg.mirror and scorer is not None:  # inside the sun alignment: mirrored in the model's frame
        from planet_nn.search.mirrored import mirrored_for_model

        scorer, results["mirror"] = mirrored_for_model(scorer, cfg.model_sun_azimuth_deg)
    turned = None  # queries and windows turned per location: exact or heading alignment
    if scorer is not None and (cfg.sun_align or cfg.heading_align):
        scorer, turned, results = _turn_for_model(cfg, scorer, zone, results, f"zone {zone.zone} ({sidecar})")
    panels = []
    for region in cfg.regions:
        picked = region_queries(cfg, region, zone, zone_bounds)
        res, panel = evaluate_region(cfg, region, zone, picked, scorer, input_px, out, progress, turned)
        results["regions"][region.name] = res
        panels.append(panel)
    if cfg.figures:
        from planet_nn.viz import plot_best_n

        plot_best_n(panels, out / "best_n.png", title=f"Best N within distance d — zone {zone.zone}")
    write_json_atomic(out / "results.json", results)
    print(format_table(results))
    print(f"wrote {out / 'results.json'}{' and figures' if cfg.figures else ''} in {out}")
    return results


def _turn_for_model(cfg: EvalConfig, scorer: Any, zone: Any, results: dict, what: str):
    """The scorer, the ``TurnedZone`` (None for plain quarter turns, which wrap the scorer) and
    the results with the turn recorded, for ``sun_align`` / ``heading_align``."""
    from planet_nn.search.sun_align import align, known_azimuths

    map_az = results["map_sun_azimuth_deg"]
    if cfg.sun_align and cfg.sun_align_rotation == "quarter" and not cfg.heading_align:
        scorer, turn = align(scorer, map_az, cfg.model_sun_azimuth_deg, what)
        results["sun_align"] = turn
        print(
            f"sun alignment: map sun from {turn['map_sun_azimuth_deg']:g} deg, {turn['quarter_turns']} "
            f"quarter turn(s) -> {turn['seen_sun_azimuth_deg']:g} deg "
            f"(model: {turn['model_sun_azimuth_deg']:g} deg)"
        )
        return scorer, None, results
    from planet_nn.search.sun_rotation import TurnedZone, dataset_projector, exact_turn, query_turns_deg

    rotation, model_az = "none", None
    if cfg.sun_align:
        rotation = cfg.sun_align_rotation
        map_az, model_az = known_azimuths(scorer, map_az, cfg.model_sun_azimuth_deg, what)
        if rotation == "exact":
            results["sun_align"] = exact_turn(scorer, map_az, model_az, what)
        else:  # quarter turns chosen per query, after its heading's turn
            results["sun_align"] = {
                "rotation": "heading",
                "map_sun_azimuth_deg": map_az,
                "model_sun_azimuth_deg": model_az,
            }
    turns = query_turns_deg(zone.yaw_rad, cfg.heading_align, rotation, map_az, model_az, cfg.heading_step_deg)
    turned = TurnedZone(zone, turns, dataset_projector(cfg.dataset))
    if cfg.heading_align:
        results["heading_align"] = {
            "turn_range_deg": [float(turns.min()), float(turns.max())],
            "step_deg": cfg.heading_step_deg,
            "turns": len(turned.groups(np.arange(len(turns)))),  # one map index each
        }
    print(
        f"queries and windows turned {turns.min():g} to {turns.max():g} deg "
        f"({'heading' if cfg.heading_align else 'exact sun'} alignment)"
    )
    return scorer, turned, results


def evaluate_region(
    cfg, region: RegionConfig, zone, picked, scorer, input_px: int, out: Path, progress: bool, turned=None
) -> tuple[dict, dict]:
    """The v0 protocol on one region: (results of each method, Best-N panel); figures written.

    ``picked`` is :func:`region_queries`'s (bounds, grid, queries). ``turned``: a
    ``search.sun_rotation.TurnedZone`` whose windows and queries the model sees instead of the
    zone's own (exact sun or heading alignment; the pixel baselines keep the zone's).
    """
    from tqdm import tqdm

    from planet_nn.metrics import best_n_batch, summarise, top1_error
    from planet_nn.search.baselines import opencv_scores
    from planet_nn.search.ranking import rank, select_top

    bounds, grid, queries = picked
    cand_xy = grid.xy_m
    truth = zone.xy_m[queries]
    scores: dict[str, np.ndarray] = {}
    seconds: dict[str, list[float]] = {}
    if "model" in cfg.methods:
        scores["model"], seconds["model"], features, fine_grid, fine_scores = _coarse_model_scores(
            cfg, region, zone, grid, scorer, queries, input_px, out, progress, turned
        )
        if cfg.refine_top:
            scores["model"], refined_xy, refine_record, extra = _refined_model_scores(
                cfg, zone, grid, fine_grid, scorer, scores["model"], features, queries, fine_scores, progress
            )
            seconds["model"] = [a + b for a, b in zip(seconds["model"], extra, strict=True)]
    for method in [m for m in cfg.methods if m != "model"]:
        rows, times = [], []
        for k, q in enumerate(tqdm(queries, desc=f"{region.name} {method}", disable=not progress)):
            t0 = time.perf_counter()
            rows.append(opencv_scores(method, zone.topdown[q], zone.orbital_map, grid, seed=cfg.seed + k))
            times.append(time.perf_counter() - t0)
        scores[method], seconds[method] = np.stack(rows), times
    if cfg.keep_scores:
        save_scores(out / f"scores_{region.name}.npz", scores, zone.index[queries], cand_xy, truth)
    summary, curves, per_query = {}, {}, {}
    for method, s in scores.items():
        best = best_n_batch(s, cand_xy, truth, cfg.distances_m)
        err = top1_error(s, cand_xy, truth)
        summary[method] = summarise(best, cfg.distances_m, len(grid), err, seconds[method])
        curves[method] = summary[method]
        # per query, in query_ids order, so results can be pooled over datasets or sliced
        per_query[method] = {
            "best_n": [[None if np.isnan(v) else float(v) for v in row] for row in best],
            "top1_error_m": [float(v) for v in err],
            "top1_xy_m": cand_xy[np.argmax(s, axis=1)].tolist(),  # where the top-1 candidate lies
        }
        if method == "model" and cfg.refine_top:  # the best sub-cell window of the top-1 cell
            per_query[method]["top1_refined_xy_m"] = refined_xy.tolist()
    x0, y0, x1, y1 = grid.region
    res = {
        "bounds_m": [float(v) for v in bounds],
        "grid_shape": list(grid.shape),
        "n_candidates": len(grid),
        "query_ids": [int(zone.index[q]) for q in queries],
        "query_xy_m": zone.xy_m[queries].tolist(),  # the truth of each query, metres
        # the rover's sun of each query, degrees (None for datasets made before shards stored it)
        "query_sun_elevation_deg": [
            None if zone.sun_rad is None else float(np.degrees(zone.sun_rad[q, 0])) for q in queries
        ],
        "query_sun_azimuth_deg": [
            None if zone.sun_rad is None else float(np.degrees(zone.sun_rad[q, 1])) for q in queries
        ],
        "query_heading_deg": [float(np.degrees(zone.yaw_rad[q])) for q in queries],
        "methods": summary,
        "per_query": per_query,
    }
    if "model" in scores and cfg.refine_top:
        res["refine"] = refine_record
    if "model" in scores and turned is not None:  # the model's turn of each query, degrees
        res["query_turn_deg"] = [float(turned.turns_deg[q]) for q in queries]
    panel = {
        "title": f"region {region.name}",
        "region_length_m": x1 - x0,
        "n_candidates": len(grid),
        "curves": curves,
    }
    if cfg.figures:
        _figures(cfg, region, zone, grid, queries, scores, out)
    # Keep what a reader needs to redo the ranking of the overlay queries.
    shown = "model" if "model" in scores else next(iter(scores))
    res["overlay_method"] = shown
    res["overlay_top_xy_m"] = [
        cand_xy[
            select_top(rank(scores[shown][k]), cand_xy, cfg.overlay_top_n, cfg.search.nms_radius_m)
        ].tolist()
        for k in range(min(cfg.overlay_queries, len(queries)))
    ]
    return res, panel


def save_scores(
    path: Path, scores: dict[str, np.ndarray], query_ids: np.ndarray, cand_xy: np.ndarray, truth: np.ndarray
) -> None:
    """One region's score matrices: ``scores_<method>`` (Q, N) as computed (the model's float32:
    rankings redone from them match bit for bit), ``query_ids`` (Q,), ``candidate_xy_m`` (N, 2)
    and ``truth_xy_m`` (Q, 2), metres; written atomically."""
    arrays = {f"scores_{m}": np.asarray(s) for m, s in scores.items()}
    with atomic_open(path, "wb") as f:
        np.savez(
            f, query_ids=np.asarray(query_ids, np.int64), candidate_xy_m=cand_xy, truth_xy_m=truth, **arrays
        )


def _model_index(
    cfg, region, zone, grid, scorer, input_px, out, progress, name: str = "model", turned=None, turn=0.0
):
    """The map index of the grid's windows (turned by ``turn`` deg when ``turned`` is given),
    built or reused from the index folder."""
    from planet_nn.search.index import array_hash, load_or_build, make_fingerprint
    from planet_nn.search.torch_index import build_index, orbital_candidates, scorer_hash, tensor_source

    input_shape = (1, input_px, input_px)
    params = grid.params() if turned is None else {**grid.params(), "turn_deg": turn}
    fp = make_fingerprint(scorer_hash(scorer), array_hash(zone.orbital_map), params, input_shape)
    if turned is None:
        candidates = orbital_candidates(zone.orbital_map, grid, input_px)
    else:
        candidates = tensor_source(turned.windows(grid, input_px, turn))
    index_dir = Path(cfg.index_dir) if cfg.index_dir else out / "index"
    path = index_dir / f"{region.name}_{name}.npz"

    def build():
        t0 = time.perf_counter()
        idx = build_index(
            scorer,
            candidates,
            grid.xy_m,
            fp,
            meta={"grid": grid.params(), "zone": zone.zone},
            batch_size=cfg.search.batch_size,
            progress=progress,
        )
        idx.meta["build_seconds"] = time.perf_counter() - t0
        return idx

    index, built = load_or_build(path, fp, build)
    print(f"map index {path}: {len(index)} candidates ({'built' if built else 'reused'})")
    return index


def _model_scores(cfg, scorer, index, query_of, queries, input_px, progress):
    """The model's (Q, N) scores, each query's seconds and its encoded features (1, Dq);
    ``query_of(q)`` is location row ``q``'s (S, S) uint8 top-down query."""
    from tqdm import tqdm

    from planet_nn.search.sliding import sliding_search
    from planet_nn.search.torch_index import to_model_input

    rows, times, features = [], [], []
    for q in tqdm(queries, desc="model queries", disable=not progress):
        query = to_model_input(query_of(q)[None], input_px)
        r = sliding_search(scorer, query, index, top_n=1, chunk_rows=cfg.search.chunk_rows)
        rows.append(r.all_scores)
        times.append(r.seconds)
        features.append(r.query_features)
    return np.stack(rows), times, features


def _coarse_model_scores(cfg, region, zone, grid, scorer, queries, input_px, out, progress, turned):
    """The model's (Q, N) scores on the grid, each query's seconds, its encoded features, and
    for the refinement the fine grid and ``fine_scores(k, f_query, ids)``: query ``k``'s scores
    of fine windows ``ids``.

    One map index serves every query, unless ``turned`` turns the queries by different angles
    (heading alignment): then each turn's queries get an index of windows turned as they are,
    built in memory, and fine windows are turned and encoded when a query asks for them.
    """
    import torch

    from planet_nn.search.grid import make_grid
    from planet_nn.search.sliding import score_all
    from planet_nn.search.torch_index import build_index, tensor_source

    fine_grid = make_grid(zone.orbital_geo, grid.window_m, grid.step_m / cfg.refine_divisions, grid.region)
    groups = {0.0: np.arange(len(queries))} if turned is None else turned.groups(queries)
    query_of = (lambda q: zone.topdown[q]) if turned is None else turned.query
    if len(groups) == 1:
        turn = next(iter(groups))
        index = _model_index(
            cfg, region, zone, grid, scorer, input_px, out, progress, turned=turned, turn=turn
        )
        coarse, seconds, features = _model_scores(cfg, scorer, index, query_of, queries, input_px, progress)
        fine_proj = None
        if cfg.refine_top:
            fine = _model_index(
                cfg, region, zone, fine_grid, scorer, input_px, out, progress, "model_fine", turned, turn
            )
            fine_proj = torch.from_numpy(fine.proj)

        def fine_scores(k, f_query, ids):
            return score_all(scorer, f_query, fine_proj[torch.from_numpy(ids)], cfg.search.chunk_rows).numpy()

        return coarse, seconds, features, fine_grid, fine_scores
    from tqdm import tqdm

    coarse = np.empty((len(queries), len(grid)), np.float32)
    seconds, features = [0.0] * len(queries), [None] * len(queries)
    turn_of = np.empty(len(queries))
    for turn, ks in tqdm(groups.items(), desc="model, per turn", disable=not progress):
        source = tensor_source(turned.windows(grid, input_px, turn))
        index = build_index(scorer, source, grid.xy_m, f"in memory, turned {turn:g} deg", progress=False)
        rows, times, feats = _model_scores(cfg, scorer, index, query_of, queries[ks], input_px, False)
        coarse[ks] = rows
        turn_of[ks] = turn
        for j, k in enumerate(ks):
            seconds[k], features[k] = times[j], feats[j]

    def fine_scores(k, f_query, ids):
        windows = tensor_source(turned.windows(fine_grid, input_px, turn_of[k]))(ids)
        with torch.inference_mode():
            proj = scorer.project_map(scorer.encode_map(windows))
        return score_all(scorer, f_query, proj, cfg.search.chunk_rows).numpy()

    return coarse, seconds, features, fine_grid, fine_scores


def _refined_model_scores(
    cfg, zone, grid, fine_grid, scorer, coarse, features, queries, fine_scores, progress
):
    """The model's (Q, N) ``coarse`` scores with each query's top ``cfg.refine_top`` re-ranked by
    the best window of their cells (``planet_nn.search.refine``), scored with the query
    ``features`` the coarse pass encoded and ``fine_scores(k, f_query, ids)``; returns those
    scores, the (Q, 2) position of each query's refined top-1 window, what results.json records
    of the refinement, and each query's refinement seconds (the fine windows scored, the
    re-ranking), which the model's seconds per query then include."""
    import torch
    from tqdm import tqdm

    from planet_nn.models.modes import eval_mode
    from planet_nn.search.refine import cell_members, refine_top

    members = cell_members(grid.shape, fine_grid.shape, cfg.refine_divisions)
    rows, top1_xy, seconds = [], [], []
    with eval_mode(scorer), torch.inference_mode():
        for k, f_query in enumerate(tqdm(features, desc="model refine", disable=not progress)):
            t0 = time.perf_counter()

            def fine_scores_of(ids, k=k, f_query=f_query):
                return fine_scores(k, f_query, ids)

            refined, best_fine = refine_top(coarse[k], members, fine_scores_of, cfg.refine_top)
            rows.append(refined)
            top1_xy.append(fine_grid.xy_m[best_fine[np.argmax(refined)]])
            seconds.append(time.perf_counter() - t0)
    refined_xy = np.asarray(top1_xy, np.float64).reshape(-1, 2)
    err = np.hypot(*(refined_xy - zone.xy_m[queries]).T)
    record = {
        "top_k": cfg.refine_top,
        "divisions": cfg.refine_divisions,
        "fine_step_m": fine_grid.step_m,
        "fine_candidates": len(fine_grid),
        "median_refined_top1_error_m": float(np.median(err)),
    }
    return np.stack(rows), refined_xy, record, seconds


def map_crop(zone: Any, grid: Any) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """(the zone's orbital map under the grid's region, its extent (x0, x1, y0, y1) in metres)."""
    x0, y0, x1, y1 = grid.region
    geo = zone.orbital_geo
    i0, j0 = (int(round(v)) for v in (np.array(geo.xy_to_ij(x0, y1)) + 0.5))
    i1, j1 = (int(round(v)) for v in (np.array(geo.xy_to_ij(x1, y0)) + 0.5))
    return zone.orbital_map[max(i0, 0) : i1, max(j0, 0) : j1], (x0, x1, y0, y1)


def _figures(cfg, region, zone, grid, queries, scores, out: Path) -> None:
    from planet_nn.search.ranking import rank, select_top
    from planet_nn.viz import plot_heatmap, plot_top1_map, plot_topn_overlay

    shown = "model" if "model" in scores else next(iter(scores))
    cand_xy = grid.xy_m
    x0, y0, x1, y1 = grid.region
    crop, _ = map_crop(zone, grid)
    items = []
    for k in range(min(cfg.overlay_queries, len(queries))):
        q = queries[k]
        top = select_top(rank(scores[shown][k]), cand_xy, cfg.overlay_top_n, cfg.search.nms_radius_m)
        items.append(
            {
                "query": zone.topdown[q],
                "truth_crop": zone.orbital[q],
                "truth_xy_m": zone.xy_m[q],
                "top_xy_m": cand_xy[top],
                "label": int(zone.index[q]),
            }
        )
    if items:
        plot_topn_overlay(
            items,
            crop,
            (x0, x1, y0, y1),
            cfg.grid.window_m,
            out / f"overlay_{region.name}.png",
            title=f"{shown}: top {cfg.overlay_top_n} of {len(grid)} candidates, region {region.name}",
        )
    plot_top1_map(
        crop,
        (x0, x1, y0, y1),
        zone.xy_m[queries],
        {method: cand_xy[np.argmax(s, axis=1)] for method, s in scores.items()},
        out / f"top1_{region.name}.png",
        title=f"truth (cyan) and top-1 of {len(grid)} candidates, region {region.name}",
    )
    top = select_top(rank(scores[shown][0]), cand_xy, cfg.overlay_top_n, cfg.search.nms_radius_m)
    plot_heatmap(
        scores[shown][0].reshape(grid.shape),
        grid.x_m,
        grid.y_m,
        out / f"heatmap_{region.name}.png",
        truth_xy_m=zone.xy_m[queries[0]],
        top_xy_m=cand_xy[top],
        title=f"{shown} scores of location {int(zone.index[queries[0]])}, region {region.name}",
    )


def format_table(results: dict) -> str:
    """A fixed-width table: one row per region and method."""
    head = (
        f"{'region':<8} {'method':<7} {'cands':>6} {'BestN@5m':>9} {'BestN@10m':>9} "
        f"{'R@1 5m':>7} {'R@5 5m':>7} {'R@10 10m':>8} {'med err':>8} {'p95 err':>8} {'s/query':>8}"
    )
    lines = [head, "-" * len(head)]

    def num(v, fmt):
        return format(v, fmt) if v is not None else "-"

    for rname, region in results["regions"].items():
        for method, m in region["methods"].items():
            d = m["distances_m"]
            b5 = m["best_n_mean"][d.index(5.0)] if 5.0 in d else None
            b10 = m["best_n_mean"][d.index(10.0)] if 10.0 in d else None
            lines.append(
                f"{rname:<8} {method:<7} {m['n_candidates']:>6} {num(b5, '9.1f')} {num(b10, '9.1f')} "
                f"{num(m.get('recall@1_5m'), '7.2f')} {num(m.get('recall@5_5m'), '7.2f')} "
                f"{num(m.get('recall@10_10m'), '8.2f')} {num(m['top1_error_median_m'], '8.1f')} "
                f"{num(m['top1_error_p95_m'], '8.1f')} {num(m['seconds_per_query_mean'], '8.4f')}"
            )
    return "\n".join(lines)
