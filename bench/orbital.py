"""Benchmark the orbital map of a zone: render time and peak RSS against the zone's size.

Each zone size renders in its own process (peak RSS is per process): the tiny world's
terrain, its test zone grown to ``S`` metres (the world grown to hold it), the zone's map
(zone + ``zone_map_margin_m``, 0.22 m/px) rendered in tiles of ``orbital.tile_px`` as
``planet-nn world`` and ``planet-nn generate`` render it. Prints one JSON object.

Run: ``python bench/orbital.py [--zone-sizes 120,500,1050] [--threads 1] [--tile-px 2048]``.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def world_overrides(zone_m: float) -> list[str]:
    """tiny.yaml with val and test zones of ``zone_m`` and a world just large enough."""
    size = max(640.0, 2 * 60.0 + 2 * zone_m + 20.0 + 100.0, 2 * 60.0 + 250.0 + 20.0 + zone_m + 100.0)
    return [f"size_m={size}", f"zones.val_m={zone_m}", f"zones.test_m={zone_m}"]


def rss_mb() -> float:
    """Resident set size of this process now, MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def one(zone_m: float, threads: int, tile_px: int | None) -> dict:
    import torch

    from planet_nn.config import load_config
    from planet_nn.world.build import zone_map_geo
    from planet_nn.world.config import WorldConfig
    from planet_nn.world.orbital import render_orbital
    from planet_nn.world.terrain import World

    torch.set_num_threads(threads)
    extra = [f"orbital.tile_px={tile_px}"] if tile_px else []
    cfg = load_config(WorldConfig, ROOT / "configs/world/tiny.yaml", world_overrides(zone_m) + extra)
    world = World(cfg)
    geo = zone_map_geo(cfg, world.zones["test"])
    tp = cfg.orbital.tile_px
    before = rss_mb()
    t0 = time.perf_counter()
    img = render_orbital(world, geo, cfg.sun, cfg.orbital, cfg.seed, cfg.photometry, progress=True)
    dt = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "zone_m": zone_m,
        "map_px": [geo.height_px, geo.width_px],
        "map_mpx": round(img.size / 1e6, 2),
        "tile_px": tp,
        "tiles": math.ceil(geo.height_px / tp) * math.ceil(geo.width_px / tp),
        "seconds": round(dt, 1),
        "mpx_per_s": round(img.size / 1e6 / dt, 3),
        "rss_before_render_mb": round(before, 1),
        "image_mb": round(img.nbytes / 2**20, 1),
        "peak_rss_mb": round(peak, 1),
        "peak_less_image_mb": round(peak - img.nbytes / 2**20, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--zone-sizes", default="120,500,1050", help="zone sides in metres, comma separated")
    ap.add_argument("--threads", type=int, default=1, help="torch threads per render")
    ap.add_argument("--tile-px", type=int, default=None, help="orbital.tile_px (default: the config's)")
    ap.add_argument("--one", type=float, default=None, help=argparse.SUPPRESS)  # a child: one size
    args = ap.parse_args()
    if args.one is not None:
        print(json.dumps(one(args.one, args.threads, args.tile_px)))
        return
    rows = []
    for size in (float(s) for s in args.zone_sizes.split(",")):
        cmd = [sys.executable, __file__, "--one", str(size), "--threads", str(args.threads)]
        if args.tile_px:
            cmd += ["--tile-px", str(args.tile_px)]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        print(json.dumps(rows[-1]), file=sys.stderr)
    print(json.dumps({"threads": args.threads, "zones": rows}))


if __name__ == "__main__":
    main()
