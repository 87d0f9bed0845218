"""Benchmark of rover views + reprojection on the tiny rig; prints one JSON object.

    python bench/render.py [--device cpu|cuda] [--batch-size 8] [--repeats 3] [--sheet PNG]

Two figures:
- ``locations_per_s``: 4 shaded views of 256 x 144 + the 224 px reprojection per location,
  rendered from a terrain prepared once (normals, cast shadows) as dataset generation does
  for a region: a 0.05 m near layer of 50 m around the locations over the whole world at
  0.5 m. ``breakdown_s_per_location`` says where the time goes.
- ``world_per_location_s``: one location rendered straight from the World, which fetches
  its rover layers (``World.rover_terrain``) and prepares them (normals + cast shadows of
  both layers) per location: the ``terrain`` entry is that fetch + prepare.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def tune_malloc() -> bool:
    """glibc: no mmap for big blocks and no trimming; page faults otherwise dominate (docs/design.md)."""
    try:
        libc = ctypes.CDLL("libc.so.6")
        m_trim_threshold, m_mmap_max = -1, -4
        return bool(libc.mallopt(m_mmap_max, 0)) and bool(libc.mallopt(m_trim_threshold, 1 << 40))
    except OSError:
        return False


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--batch-size", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument(
        "--work-res-m", type=float, default=0.05, help="reprojection work pixel (0.05 m = 1000 px)"
    )
    ap.add_argument("--sheet", default=None, help="also write the contact sheet PNG here")
    ap.add_argument("--no-malloc-tuning", action="store_true")
    args = ap.parse_args()
    tuned = False if args.no_malloc_tuning else tune_malloc()

    import torch

    from planet_nn.base.camera import load_rig
    from planet_nn.base.mapgeo import MapGeo
    from planet_nn.base.raster import RasterStack
    from planet_nn.config import load_config
    from planet_nn.geometry.config import ReprojectConfig
    from planet_nn.geometry.reproject import reproject_to_ground
    from planet_nn.render.config import SurfaceRenderConfig
    from planet_nn.render.surface import prepare_terrain, render_views
    from planet_nn.world.config import WorldConfig
    from planet_nn.world.terrain import World

    world = World(load_config(WorldConfig, ROOT / "configs" / "world" / "tiny.yaml"))
    sun = world.cfg.sun
    rig = load_rig(ROOT / "configs" / "rig" / "tiny.yaml")
    cfg = SurfaceRenderConfig(device=args.device, photometry=world.cfg.photometry)
    rcfg = ReprojectConfig(work_res_m=args.work_res_m)
    zone = world.zones["train"]
    cx, cy = zone.x_min_m + zone.size_m / 2, zone.y_min_m + zone.size_m / 2

    t0 = time.perf_counter()
    near_m, near_res = 50.0, world.cfg.rover.near_res_m
    n = int(round(near_m / near_res))
    near = world.raster(MapGeo(cx - near_m / 2, cy + near_m / 2, near_res, n, n))
    far_res = world.cfg.rover.far_res_m
    nf = int(round(world.cfg.size_m / far_res))
    far = world.raster(MapGeo(0.0, world.cfg.size_m, far_res, nf, nf))
    t_world = time.perf_counter() - t0
    t0 = time.perf_counter()
    shaded = prepare_terrain(RasterStack([near, far]), sun, cfg)
    t_prepare = time.perf_counter() - t0

    g = torch.Generator().manual_seed(0)
    B = args.batch_size

    def batch():
        pos = torch.stack(
            [cx + 10 * (2 * torch.rand(B, generator=g) - 1), cy + 10 * (2 * torch.rand(B, generator=g) - 1)],
            1,
        )
        heading = 2 * math.pi * torch.rand(B, generator=g, dtype=torch.float64)
        return pos, heading

    def one(timings):
        pos, heading = batch()
        out = render_views(shaded, pos, rig, sun, cfg, heading_rad=heading, timings=timings)
        if torch.device(args.device).type == "cuda":
            torch.cuda.synchronize()
        t = time.perf_counter()
        top = reproject_to_ground(out["image"], rig, rcfg, heading_rad=heading)
        if torch.device(args.device).type == "cuda":
            torch.cuda.synchronize()
        timings["reprojection"] = timings.get("reprojection", 0.0) + time.perf_counter() - t
        return out, top, pos, heading

    one({})  # warm-up
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    for _ in range(args.repeats):
        out, top, pos, heading = one(timings)
    total = time.perf_counter() - t0
    n_loc = B * args.repeats

    # Per-location terrain: render_views on the World itself fetches its rover layers
    # (World.rover_terrain) and prepares them (normals, cast shadows) for every location.
    world_t: dict[str, float] = {}
    for k in range(2):  # the first call fills the World's tile cache
        render_views(world, torch.tensor([[cx + 3.0 * k, cy]]), rig, sun, cfg, timings=world_t if k else None)

    result = {
        "device": args.device if args.device != "cpu" else f"cpu ({torch.get_num_threads()} threads)",
        "machine": platform.processor() or platform.machine(),
        "rig": "configs/rig/tiny.yaml (4 x 256 x 144)",
        "reprojection": f"{rcfg.work_px} px work image at {rcfg.work_res_m} m/px -> {rcfg.out_px} px",
        "batch": B,
        "locations": n_loc,
        "locations_per_s": n_loc / total,
        "breakdown_s_per_location": {k: v / n_loc for k, v in sorted(timings.items())},
        "world_per_location_s": {k: v for k, v in sorted(world_t.items())},
        "region_world_raster_s": t_world,
        "region_prepare_s": t_prepare,
        "malloc_tuned": tuned,
    }
    print(json.dumps(result))

    if args.sheet:
        from planet_nn.render.sheet import save_contact_sheet
        from planet_nn.world.orbital import render_orbital

        x, y = float(pos[0, 0]), float(pos[0, 1])
        crop_geo = MapGeo(
            x - rcfg.square_m / 2,
            y + rcfg.square_m / 2,
            rcfg.square_m / rcfg.out_px,
            rcfg.out_px,
            rcfg.out_px,
        )
        orbital = render_orbital(
            world, crop_geo, sun, world.cfg.orbital, world.seed, world.cfg.photometry, progress=False
        )
        save_contact_sheet(
            args.sheet,
            out["image"][0],
            [c.name for c in rig.cameras],
            top[0],
            orbital,
            title=f"tiny world, rover at ({x:.1f}, {y:.1f}) m, heading {math.degrees(float(heading[0])):.0f}"
            " deg,"
            f" sun {sun.elevation_deg:g} deg from {sun.azimuth_deg:g} deg",
        )
        print(f"contact sheet: {args.sheet}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
