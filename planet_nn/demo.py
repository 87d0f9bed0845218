"""``planet-nn demo``: from a fresh clone to a localised rover, with the shipped model.

1. make the tiny virtual Moon (``configs/data/luna_tiny.yaml``: its world and rover rig);
2. render the orbital map of the test zone (never seen in training) and write it with its
   georeference sidecar;
3. put a rover at a random place in the test zone, render its 4 camera views (with the
   camera artefacts of the dataset) and reproject them onto the ground (the v0 query);
4. localise it with the rover runtime (``planet_nn.runtime``: onnxruntime + numpy only)
   and the ONNX model shipped in ``models/``: the top N places on the map;
5. print how far each of the top N is from the truth and draw them on the map.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from planet_nn.errors import InputError

REPO = Path(__file__).resolve().parents[1]
DEFAULT_MODEL = REPO / "models" / "v0_tiny"
DEFAULT_DATA_CONFIG = REPO / "configs" / "data" / "luna_tiny.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", default="demo_out", help="folder for the map, views, results (default demo_out)"
    )
    parser.add_argument(
        "--model", default=str(DEFAULT_MODEL), help="exported v0 model folder (planet-nn export)"
    )
    parser.add_argument(
        "--config", default=str(DEFAULT_DATA_CONFIG), help="data config: world, rig, artefacts"
    )
    parser.add_argument("--seed", type=int, default=1, help="seed of the rover's position (default 1)")
    parser.add_argument("--top", type=int, default=5, help="how many places to return (default 5)")
    parser.add_argument("--step-m", type=float, default=5.0, help="candidate spacing on the map, metres")
    parser.add_argument("--nms-m", type=float, default=10.0, help="top N at least this far apart, metres")
    parser.add_argument("--zone", default="test", help="zone to drop the rover in (default test)")
    parser.add_argument(
        "overrides",
        nargs="*",
        metavar="key=value",
        help="data config overrides, e.g. seed=3",
    )


def run(args: argparse.Namespace) -> int:
    import torch

    from planet_nn.config import load_config
    from planet_nn.data.config import DataConfig
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.fileio import save_image_atomic
    from planet_nn.render.surface import prepare_terrain
    from planet_nn.runtime.localise import check_search_flags, localise
    from planet_nn.search.onnx_scorer import OnnxScorer

    # every flag and the model before any work: building the world takes 10-25 s
    check_search_flags(top=args.top, step_m=args.step_m, nms_m=args.nms_m)
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    model = Path(args.model)
    if not (model / "query_tower.onnx").is_file():
        raise InputError(f"{model} holds no exported model (query_tower.onnx); run planet-nn export first")
    OnnxScorer(model, threads=1)  # a corrupt graph or model card is refused here
    torch.set_num_threads(1)  # small renders: one thread avoids oversubscription on 2 cores
    out = Path(args.out)
    t_start = time.perf_counter()

    pipe = LunaPipeline.from_config(load_config(DataConfig, args.config, args.overrides))
    pipe.check_zones([args.zone])
    zone = pipe.world.zones[args.zone]
    print(
        f"[1/4] world {pipe.world_path.name}: {pipe.world_cfg.size_m:g} m square, "
        f"{args.zone} zone {zone.size_m:g} m"
    )

    geo = pipe.orbital_geo(args.zone)
    map_path = out / f"orbital_{args.zone}.png"
    orbital = pipe.render_orbital(geo)
    save_image_atomic(map_path, orbital)
    geo.save(map_path.with_suffix(".json"), {"zone": args.zone})
    print(f"[2/4] orbital map {geo.width_px} x {geo.height_px} px at {geo.res_m:.3f} m/px -> {map_path}")

    rng = np.random.default_rng(args.seed)
    (x, y), yaw = zone.sample_positions(1, rng, pipe.cfg.location_margin_m)[0], 0.0
    x, y = float(x), float(y)
    terrain = prepare_terrain(pipe.world.rover_terrain(x, y), pipe.world_cfg.sun, pipe.render_api.rover_cfg)
    views, topdown, _ = pipe.render_api.rover(terrain, x, y, yaw, args.seed, pipe.world_cfg.sun)
    for name, view in zip(("front", "right", "rear", "left"), views, strict=True):
        save_image_atomic(out / f"view_{name}.png", view)
    query_path = save_image_atomic(out / "query_topdown.png", topdown)
    print(f"[3/4] rover at ({x:.1f}, {y:.1f}) m: 4 views rendered and reprojected -> {query_path}")

    result = localise(
        model, map_path, query_path, top=args.top, step_m=args.step_m, out_dir=out, nms_m=args.nms_m
    )
    print(
        f"[4/4] {result['candidates']} candidates, index {result['index_seconds']:.2f} s "
        f"({'built' if result['index_built'] else 'cached'}), query {result['query_seconds'] * 1e3:.1f} ms"
    )
    print("\n  rank   x (m)    y (m)    score   distance to truth (m)")
    for row in result["top"]:
        d = math.hypot(row["x_m"] - x, row["y_m"] - y)
        print(f"  {row['rank']:>4}  {row['x_m']:7.1f}  {row['y_m']:7.1f}  {row['score']:7.2f}   {d:6.1f}")
    figure = _draw(out, orbital, geo, topdown, (x, y), result)
    best = min(math.hypot(r["x_m"] - x, r["y_m"] - y) for r in result["top"])
    print(
        f"\nclosest of the top {len(result['top'])}: {best:.1f} m from the truth; "
        f"figure {figure}; total {time.perf_counter() - t_start:.1f} s"
    )
    return 0


def _draw(out: Path, orbital: np.ndarray, geo, topdown: np.ndarray, truth_xy, result) -> Path:
    from planet_nn.viz import plot_topn_overlay

    truth_crop = geo.crop(orbital, truth_xy[0], truth_xy[1], result["window_m"])
    x0, y0, x1, y1 = geo.bounds
    item = {
        "query": topdown,
        "truth_crop": truth_crop,
        "truth_xy_m": np.asarray(truth_xy),
        "top_xy_m": np.array([[r["x_m"], r["y_m"]] for r in result["top"]]),
        "label": "rover",
    }
    return plot_topn_overlay(
        [item], orbital, (x0, x1, y0, y1), result["window_m"], out / "localised.png", title="planet-nn demo"
    )
