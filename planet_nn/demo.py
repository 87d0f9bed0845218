"""``planet-nn demo``: from a fresh clone to a localised rover, with the shipped model.

1. make the tiny virtual Moon (``configs/data/luna_tiny.yaml``: its world and rover rig);
2. render the orbital map of the test zone (never seen in training) and write it with its
   georeference sidecar;
3. put a rover at a random place in the test zone, render its 4 camera views (with the
   camera artefacts of the dataset) and reproject them onto the ground (the v0 query);
4. localise it with the rover runtime (``planet_nn.runtime``: onnxruntime + numpy only)
   and the ONNX model shipped in ``models/``: the top N places on the map;
5. print how far each of the top N is from the truth and draw them on the map.

A v1 model (``--model`` of a MatchOffsetNet export) takes the v1 path after step 1
(``planet_nn.demo_v1``): twin-world candidates pre-rendered over the zone, the rover's 4
views matched against them, the error before and after the offset correction.

``--world-seed``, ``--crater-density`` and the sun options put the rover on a world (and
under a light) of the user's choosing; they are checked before any rendering starts.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from planet_nn.errors import InputError

REPO = Path(__file__).resolve().parents[1]
# the shipped model chosen by the written rule on the selection families, never on held-out sets
# (README "Where issue 10 stands")
DEFAULT_MODEL = REPO / "models" / "v0_tiny_finetune_anyheading16"
DEFAULT_DATA_CONFIG = REPO / "configs" / "data" / "luna_tiny.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from planet_nn.search.looks import add_rotation_looks_argument

    parser.add_argument(
        "--out", default="demo_out", help="folder for the map, views, results (default demo_out)"
    )
    parser.add_argument(
        "--model",
        default=str(DEFAULT_MODEL),
        help="exported model folder (planet-nn export): v0 (default, searches the orbital map) or v1 "
        "(the rover's views against twin-world candidates pre-rendered here, with the offset correction)",
    )
    parser.add_argument(
        "--config", default=str(DEFAULT_DATA_CONFIG), help="data config: world, rig, artefacts"
    )
    parser.add_argument("--seed", type=int, default=1, help="seed of the rover's position (default 1)")
    parser.add_argument("--top", type=int, default=5, help="how many places to return (default 5)")
    parser.add_argument(
        "--step-m", type=float, default=5.0, help="candidate spacing, metres (v0: on the map; v1: twin grid)"
    )
    parser.add_argument("--nms-m", type=float, default=10.0, help="top N at least this far apart, metres")
    parser.add_argument("--zone", default="test", help="zone to drop the rover in (default test)")
    parser.add_argument(
        "--yaw-deg",
        type=float,
        default=None,
        help="v0: the rover's heading, degrees clockwise from north; localised from its views with the "
        "heading alignment (README 'Rovers that do not face north'; default: facing north, as in training)",
    )
    parser.add_argument(
        "--mirror",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="v0: also score every pair mirrored across the model's sun line, rank by the mean "
        "(default: as the model card's held-out results were measured)",
    )
    add_rotation_looks_argument(parser)
    parser.add_argument(
        "--refine-top",
        type=int,
        default=None,
        metavar="K",
        help="v0: re-rank the top K cells by their best sub-cell window (0 = off; default: as the model "
        "card's held-out results were measured)",
    )
    parser.add_argument(
        "overrides",
        nargs="*",
        metavar="key=value",
        help="data config overrides, e.g. seed=3",
    )
    world = parser.add_argument_group("world and light (default: the data config's own)")
    world.add_argument("--world-seed", type=int, default=None, help="seed of another procedural world")
    world.add_argument(
        "--crater-density", type=float, default=None, help="crater density as a multiple of the config's K"
    )
    world.add_argument(
        "--sun-elevation", type=float, default=None, help="the rover's sun elevation, degrees in (0, 90]"
    )
    world.add_argument(
        "--sun-azimuth",
        type=float,
        default=None,
        help="the rover's sun azimuth, degrees from north",
    )
    world.add_argument(
        "--orbital-sun-elevation", type=float, default=None, help="the orbital image's sun elevation, degrees"
    )
    world.add_argument(
        "--orbital-sun-azimuth", type=float, default=None, help="the orbital image's sun azimuth, degrees"
    )


def world_overrides(args: argparse.Namespace, base_k: float) -> list[str]:
    """World-config overrides for the demo's world options; InputError on a value out of range."""
    over = []
    if args.world_seed is not None:
        if args.world_seed < 0:
            raise InputError(f"--world-seed must be >= 0, got {args.world_seed}")
        over.append(f"seed={args.world_seed}")
    if args.crater_density is not None:
        if not 0 < args.crater_density <= 10:
            raise InputError(
                f"--crater-density must be in (0, 10] (x the config's K), got {args.crater_density}"
            )
        over.append(f"craters.K={base_k * args.crater_density!r}")
    for name in ("sun_elevation", "orbital_sun_elevation"):
        v = getattr(args, name)
        if v is not None and not 0 < v <= 90:
            raise InputError(f"--{name.replace('_', '-')} must be in (0, 90] degrees, got {v}")
    for name in ("sun_azimuth", "orbital_sun_azimuth"):
        v = getattr(args, name)
        if v is not None and not math.isfinite(v):
            raise InputError(f"--{name.replace('_', '-')} must be a finite angle in degrees, got {v}")
    if args.orbital_sun_elevation is not None:
        over.append(f"sun.elevation_deg={args.orbital_sun_elevation!r}")
    if args.orbital_sun_azimuth is not None:
        over.append(f"sun.azimuth_deg={args.orbital_sun_azimuth % 360.0!r}")
    return over


def rover_sun(args: argparse.Namespace, orbital_sun):
    """The rover's sun: the orbital one unless --sun-elevation / --sun-azimuth say otherwise."""
    sun = orbital_sun
    if args.sun_elevation is not None:
        sun = dataclasses.replace(sun, elevation_deg=float(args.sun_elevation))
    if args.sun_azimuth is not None:
        sun = dataclasses.replace(sun, azimuth_deg=float(args.sun_azimuth) % 360.0)
    return sun


def run(args: argparse.Namespace) -> int:
    from planet_nn.config import load_config
    from planet_nn.data.config import DataConfig, resolve_path
    from planet_nn.runtime.localise import check_search_flags
    from planet_nn.world.config import WorldConfig

    # every flag and the model before any work: building the world takes 10-25 s
    check_search_flags(top=args.top, step_m=args.step_m, nms_m=args.nms_m, refine_top=args.refine_top)
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    model = Path(args.model)
    if not (model / "model_card.json").is_file():
        raise InputError(f"{model} holds no exported model (model_card.json); run planet-nn export first")
    cfg = load_config(DataConfig, args.config, args.overrides)
    base = load_config(WorldConfig, resolve_path(cfg.world, "world config"), cfg.world_overrides)
    extra = world_overrides(args, base.craters.K)  # the world and sun options, before the slow imports
    if args.yaw_deg is not None and not math.isfinite(args.yaw_deg):
        raise InputError(f"--yaw-deg must be a finite heading in degrees from north, not {args.yaw_deg}")
    cfg = dataclasses.replace(cfg, world_overrides=[*cfg.world_overrides, *extra])

    import torch

    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.fileio import save_image_atomic
    from planet_nn.render.surface import prepare_terrain
    from planet_nn.runtime.localise import localise, model_kind
    from planet_nn.search.ensemble import open_exported

    v1 = model_kind(open_exported(model, threads=1).card) == "v1"  # a corrupt graph or card is refused here
    if v1 and args.mirror:
        raise InputError("--mirror mirrors orbital windows (v0); a v1 model searches twin-world views")
    if v1 and args.yaw_deg is not None:
        raise InputError("--yaw-deg turns a v0 rover's query; the v1 demo's twin candidates face north")
    if v1 and args.rotation_looks_deg is not None:
        raise InputError("--rotation-looks-deg turns orbital windows (v0); a v1 model searches twin views")
    if v1 and args.refine_top:
        raise InputError("--refine-top re-ranks orbital windows (v0); a v1 model searches twin-world views")
    torch.set_num_threads(1)  # small renders: one thread avoids oversubscription on 2 cores
    out = Path(args.out)
    t_start = time.perf_counter()

    pipe = LunaPipeline.from_config(cfg)
    sun = rover_sun(args, pipe.world_cfg.sun)
    pipe.check_zones([args.zone])
    zone = pipe.world.zones[args.zone]
    o = pipe.world_cfg.sun
    print(
        f"[1/{5 if v1 else 4}] world {pipe.world_path.name} (seed {pipe.world_cfg.seed}, craters K "
        f"{pipe.world_cfg.craters.K:.3g}): {pipe.world_cfg.size_m:g} m square, {args.zone} zone "
        f"{zone.size_m:g} m; orbital sun {o.elevation_deg:g}/{o.azimuth_deg:g} deg, rover sun "
        f"{sun.elevation_deg:g}/{sun.azimuth_deg:g} deg (elevation/azimuth)"
    )
    if v1:
        from planet_nn.demo_v1 import run_v1

        return run_v1(args, pipe, model, sun, out, t_start)

    geo = pipe.orbital_geo(args.zone)
    map_path = out / f"orbital_{args.zone}.png"
    orbital = pipe.render_orbital(geo)
    save_image_atomic(map_path, orbital)
    # the orbital sun in the sidecar lets localise turn the search toward the model's sun
    geo.save(map_path.with_suffix(".json"), {"zone": args.zone, "sun": dataclasses.asdict(o)})
    print(f"[2/4] orbital map {geo.width_px} x {geo.height_px} px at {geo.res_m:.3f} m/px -> {map_path}")

    rng = np.random.default_rng(args.seed)
    yaw_deg = 0.0 if args.yaw_deg is None else float(args.yaw_deg)
    (x, y) = zone.sample_positions(1, rng, pipe.cfg.location_margin_m)[0]
    x, y = float(x), float(y)
    terrain = prepare_terrain(pipe.world.rover_terrain(x, y), sun, pipe.render_api.rover_cfg)
    views, topdown, _ = pipe.render_api.rover(terrain, x, y, math.radians(yaw_deg), args.seed, sun)
    view_paths = [
        str(save_image_atomic(out / f"view_{name}.png", view))
        for name, view in zip(("front", "right", "rear", "left"), views, strict=True)
    ]
    query_path = save_image_atomic(out / "query_topdown.png", topdown)
    print(
        f"[3/4] rover at ({x:.1f}, {y:.1f}) m heading {yaw_deg:g} deg: 4 views rendered and reprojected "
        f"-> {query_path}"
    )
    rover_query = None  # with --yaw-deg the runtime reprojects the views itself, turned as it needs
    if args.yaw_deg is not None:
        from planet_nn.runtime.rover_views import make_rover_query

        rover_query = make_rover_query(view_paths, resolve_path(cfg.rig, "rig config"), yaw_deg, out)

    result = localise(
        model,
        map_path,
        query_path,
        rover_query=rover_query,
        top=args.top,
        step_m=args.step_m,
        out_dir=out,
        nms_m=args.nms_m,
        mirror=args.mirror,
        rotation_looks_deg=args.rotation_looks_deg,
        refine_top=args.refine_top,
    )
    turns, heading = result["sun_align"].get("quarter_turns", 0), result["heading_align"]
    if heading["applied"]:
        print(
            f"      heading alignment: query and windows turned {heading['turn_deg']:g} deg, the cameras "
            "on the image axes as in training"
        )
    elif turns:
        print(
            f"      sun alignment: the map's sun ({o.azimuth_deg:g} deg) is turned {turns} quarter turn(s) "
            f"toward the model's ({result['sun_align']['model_sun_azimuth_deg']:g} deg)"
        )
    if result["mirror"]:
        m = result["mirror"]
        line = f"{m['across_deg']:g} deg: two looks, chosen by {m['chosen_by']}"
        print(f"      test-time mirror across the line to {line}")
    if result["rotation_looks"]:
        from planet_nn.search.looks import turns_text

        looks = result["rotation_looks"]
        turns = turns_text(looks)
        print(f"      rotation looks: each pair also turned {turns} deg, chosen by {looks['chosen_by']}")
    if result["refine"]:
        r = result["refine"]
        print(
            f"      sub-cell refinement: the top {r['top_k']} cells re-ranked by their best of "
            f"{r['divisions']} x {r['divisions']} windows, chosen by {r['chosen_by']}"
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
        [item],
        orbital,
        (x0, x1, y0, y1),
        result["window_m"],
        out / "localised.png",
        title="planet-nn demo",
        frame="world frame",
    )
