"""Search speed: naive Siamese search vs the map index, index build, one query-tower forward.

    python bench/search.py [--preset v0|v0_tiny] [--candidates 40401] [--no-baselines]
    python bench/search.py --model models/v0_cpu --dataset data/luna_cpu [--zone test] [--mirror]

With ``--model`` (an exported folder) and ``--dataset``: the real trained model on the real
map, the index built over every 50 m window every 5 m of the zone (40,401 for luna_cpu's
1.05 km test zone) and timed whole, then each test location's top-down square searched over
it (the median and minimum over ``--queries`` of them); ``--mirror`` with the test-time mirror
(``planet_nn.search.mirrored``: two looks at each window and query).

Prints one JSON object. Naive search (every (query, candidate) pair through the whole
network) and the index build over 40,401 candidates are extrapolated from a measured batch;
the index search itself is measured in full over 40,401 projected rows. The baselines are
measured over 40,401 windows of a 1.05 km map at 0.22 m/px (OpenCV routes of docs/design.md).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np
import torch

from planet_nn.base.mapgeo import MapGeo
from planet_nn.models.config import preset
from planet_nn.models.registry import build_model
from planet_nn.search.baselines import opencv_scores
from planet_nn.search.grid import make_grid
from planet_nn.search.index import MapIndex
from planet_nn.search.sliding import sliding_search

MINIMA: dict[str, float] = {}


def timed(fn, repeat: int, name: str | None = None) -> float:
    """Median seconds of ``repeat`` calls after one warm-up call (the minimum kept in MINIMA).

    On a machine shared with other work the minimum is the better estimate of the cost.
    """
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    if name:
        MINIMA[name] = min(times)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="v0", help="model preset (v0 = thesis ResNet-50 at 224 px)")
    ap.add_argument("--candidates", type=int, default=40_401, help="candidates per query")
    ap.add_argument("--batch-size", type=int, default=16, help="batch of the measured naive / build sample")
    ap.add_argument("--repeat", type=int, default=5, help="timed repetitions (median)")
    ap.add_argument("--no-baselines", action="store_true", help="skip the OpenCV baselines")
    ap.add_argument("--ncc-window", action="store_true", help="also time NCC as a per-window loop (~40 s)")
    ap.add_argument("--model", default=None, help="instead: an exported model folder, with --dataset")
    ap.add_argument("--dataset", default=None, help="with --model: the dataset whose zone map is searched")
    ap.add_argument("--zone", default="test", help="with --model: the zone (default test)")
    ap.add_argument("--queries", type=int, default=50, help="with --model: queries timed")
    ap.add_argument("--mirror", action="store_true", help="with --model: the test-time mirror on")
    args = ap.parse_args()
    if args.model or args.dataset:
        if not (args.model and args.dataset):
            ap.error("--model and --dataset go together")
        print(json.dumps(real_model(args), indent=1))
        return

    torch.manual_seed(0)
    model = build_model(preset(args.preset)).eval()
    c, (h, w) = model.cfg.in_channels, model.cfg.input_hw
    g = torch.Generator().manual_seed(0)
    query = torch.rand(1, c, h, w, generator=g)
    batch = torch.rand(args.batch_size, c, h, w, generator=g)
    n = args.candidates

    with torch.inference_mode():
        query_forward_s = timed(lambda: model.encode_query(query), 4 * args.repeat, "query_tower_forward_s")
        pair_batch_s = timed(
            lambda: model(query.expand(args.batch_size, -1, -1, -1), batch), max(2, args.repeat // 2)
        )
        build_batch_s = timed(lambda: model.project_map(model.encode_map(batch)), max(2, args.repeat // 2))
    proj = torch.randn(n, model.projected_dim, generator=g).numpy().astype(np.float32)
    xy = np.zeros((n, 2))
    index = MapIndex(proj=proj, xy_m=xy, fingerprint="bench", meta={"input_shape": [c, h, w]})
    index_search_s = timed(
        lambda: sliding_search(model, query, index, top_n=100), 4 * args.repeat, "index_search_s_per_query"
    )
    p_t = torch.from_numpy(proj)
    with torch.inference_mode():
        f_q = model.encode_query(query)
        score_only_s = timed(lambda: model.score_projected(f_q, p_t), 4 * args.repeat, "index_score_only_s")

    naive_s = pair_batch_s / args.batch_size * n
    out = {
        "preset": args.preset,
        "input": [c, h, w],
        "candidates": n,
        "projected_dim": model.projected_dim,
        "torch_threads": torch.get_num_threads(),
        "cpu": platform.processor() or platform.machine(),
        "query_tower_forward_s": query_forward_s,
        "index_search_s_per_query": index_search_s,
        "index_score_only_s": score_only_s,
        "index_search_over_query_forward": index_search_s / query_forward_s,
        "naive_s_per_query_extrapolated": naive_s,
        "naive_measured_pairs": args.batch_size,
        "speedup": naive_s / index_search_s,
        "index_build_s_extrapolated": build_batch_s / args.batch_size * n,
        "index_build_measured_windows": args.batch_size,
        "minimum_s": dict(MINIMA),
        "index_search_over_query_forward_min": MINIMA["index_search_s_per_query"]
        / MINIMA["query_tower_forward_s"],
        "load_average_1min": os.getloadavg()[0],
    }
    if not args.no_baselines:
        side = 4773  # 1.05 km at 0.22 m/px
        geo = MapGeo(x_min_m=0.0, y_max_m=side * 0.22, res_m=0.22, width_px=side, height_px=side)
        rng = np.random.default_rng(0)
        map_image = rng.integers(0, 256, (side, side), dtype=np.uint8)
        grid = make_grid(geo, 50.0, 5.0)
        q = map_image[1000:1227, 1000:1227]
        out["baseline_candidates"] = len(grid)
        for kind in ("sad", "ssd"):
            out[f"{kind}_s_per_query"] = timed(lambda k=kind: opencv_scores(k, q, map_image, grid), 1)
        for route in ("window", "map") if args.ncc_window else ("map",):
            out[f"ncc_{route}_s_per_query"] = timed(
                lambda r=route: opencv_scores("ncc", q, map_image, grid, ncc_route=r), 1
            )
    print(json.dumps(out, indent=1))


def real_model(args: argparse.Namespace) -> dict:
    """Index build over the whole zone and query time, with a trained model on a real map."""
    from planet_nn.config import load_config
    from planet_nn.data.shards import load_zone
    from planet_nn.evaluation import model_input_px, zone_bounds_of
    from planet_nn.search.adapters import load_model, torch_api
    from planet_nn.search.config import EvalConfig
    from planet_nn.search.torch_index import build_index, orbital_candidates, to_model_input

    # the evaluation's grid (50 m windows every 5 m) over the evaluation's zone proper
    cfg = load_config(EvalConfig, None, [f"dataset={args.dataset}", f"zone={args.zone}"])
    scorer = torch_api(load_model(args.model))
    if args.mirror:
        from planet_nn.search.mirrored import mirrored_for_model

        scorer, _ = mirrored_for_model(scorer)
    px = model_input_px(scorer, cfg.input_px)
    zone = load_zone(args.dataset, args.zone, skip=("views", "twin_views"))
    grid = make_grid(zone.orbital_geo, cfg.grid.window_m, cfg.grid.step_m, zone_bounds_of(cfg, zone))
    t0 = time.perf_counter()
    windows = orbital_candidates(zone.orbital_map, grid, px)
    index = build_index(scorer, windows, grid.xy_m, "bench", batch_size=64, progress=False)
    build_s = time.perf_counter() - t0
    times = []
    for q in range(min(args.queries, len(zone))):
        query = to_model_input(zone.topdown[q : q + 1], px)
        t0 = time.perf_counter()
        sliding_search(scorer, query, index, top_n=100)
        times.append(time.perf_counter() - t0)
    return {
        "model": args.model,
        "dataset": args.dataset,
        "zone": args.zone,
        "candidates": len(grid),
        "mirror": bool(args.mirror),
        "input_px": px,
        "index_build_s": build_s,
        "index_build_ms_per_window": 1e3 * build_s / len(grid),
        "query_s_median": statistics.median(times),
        "query_s_min": min(times),
        "queries": len(times),
        "torch_threads": torch.get_num_threads(),
        "cpu": platform.processor() or platform.machine(),
        "load_average_1min": os.getloadavg()[0],
    }


if __name__ == "__main__":
    main()
