"""Benchmark the world: make the tiny world, render one 1 km^2 orbital map, rover layers.

Prints one JSON object. Run: ``python bench/world.py [--skip-km2] [--threads N]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from planet_nn.base.mapgeo import MapGeo
from planet_nn.config import load_config
from planet_nn.world.build import build_world
from planet_nn.world.config import WorldConfig
from planet_nn.world.orbital import render_orbital
from planet_nn.world.terrain import World

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-km2", action="store_true", help="skip the 1 km^2 orbital map")
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    ap.add_argument("--locations", type=int, default=20, help="rover_terrain calls to time")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    res: dict = {"torch_threads": torch.get_num_threads()}

    cfg = load_config(WorldConfig, ROOT / "configs/world/tiny.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        build_world(cfg, Path(tmp) / "w", progress=False)
        dt = time.perf_counter() - t0
        mpx = (
            sum(
                (int(np.ceil((z + 2 * cfg.zone_map_margin_m) / cfg.orbital.res_m)) ** 2)
                for z in (cfg.zones.train_m, cfg.zones.val_m, cfg.zones.test_m)
            )
            / 1e6
        )
        mpx += (cfg.size_m / cfg.dem_res_m) ** 2 / 1e6 + (cfg.size_m / cfg.preview_res_m) ** 2 / 1e6
    res["tiny_world_s"] = round(dt, 2)
    res["tiny_world_mpx"] = round(mpx, 2)
    res["tiny_world_mpx_per_s"] = round(mpx / dt, 3)

    world = World(cfg)
    z = world.zones["train"]
    rng = np.random.default_rng(0)
    pts = z.sample_positions(args.locations, rng, margin_m=25.0)
    t0 = time.perf_counter()
    world.rover_terrain(*pts[0])
    res["rover_terrain_first_call_s"] = round(time.perf_counter() - t0, 2)
    # A traverse: 1 m steps east; most tiles come from the cache.
    t0 = time.perf_counter()
    for k in range(args.locations):
        world.rover_terrain(pts[0][0] + k + 1.0, pts[0][1])
    res["rover_terrain_traverse_1m_steps_ms"] = round(1000 * (time.perf_counter() - t0) / args.locations, 1)
    t0 = time.perf_counter()
    for _ in range(args.locations):
        world.rover_terrain(pts[0][0] + args.locations, pts[0][1])
    res["rover_terrain_same_place_ms"] = round(1000 * (time.perf_counter() - t0) / args.locations, 1)
    t0 = time.perf_counter()
    for p in pts[1:]:
        world.rover_terrain(*p)
    res["rover_terrain_random_in_zone_ms"] = round(
        1000 * (time.perf_counter() - t0) / max(1, len(pts) - 1), 1
    )

    if not args.skip_km2:
        big = load_config(WorldConfig, ROOT / "configs/world/tiny.yaml", ["size_m=1100"])
        w = World(big)
        geo = MapGeo(x_min_m=50.0, y_max_m=1050.0, res_m=0.22, width_px=4545, height_px=4545)
        t0 = time.perf_counter()
        img = render_orbital(w, geo, big.sun, big.orbital, 0, big.photometry, progress=True)
        dt = time.perf_counter() - t0
        res["orbital_1km2_s"] = round(dt, 2)
        res["orbital_1km2_mpx_per_s"] = round(img.size / 1e6 / dt, 3)
    print(json.dumps(res))


if __name__ == "__main__":
    main()
