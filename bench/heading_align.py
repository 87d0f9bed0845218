"""Benchmark of heading alignment in the rover's search (onnxruntime + numpy, no torch);
prints one JSON object.

    python bench/heading_align.py [--model models/v0_tiny_distil48_mirror] [--repeats 5] [--threads 1]

On luna_tiny's test zone map (220 m, the demo's 1,156 windows of 50 m every 5 m) with the
default model, as ``planet-nn localise`` does it:
- ``windows_plain_s`` / ``windows_turned_s``: cutting every window as model inputs, plain
  crops against windows resampled turned by 30 deg (``search/sun_rotation.py``), median;
- ``index_plain_s`` / ``index_turned_s``: the whole map index (windows cut and encoded), the
  cost of each new heading, median;
- ``query_reproject_s``: the query reprojected at a new heading (the rover's views, 1 view
  set of ``data/luna_tiny``), median.
Needs ``data/luna_tiny`` (its test zone map and views).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ZONE = ROOT / "data" / "luna_tiny" / "zones" / "test_orbital"
SHARD = ROOT / "data" / "luna_tiny" / "test" / "shard_00000.npz"


def median_seconds(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return round(statistics.median(times), 4)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(ROOT / "models" / "v0_tiny_distil48_mirror"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1, help="onnxruntime and OpenCV threads")
    ap.add_argument("--turn-deg", type=float, default=30.0)
    args = ap.parse_args()
    if not SHARD.is_file():
        raise SystemExit(f"{SHARD} is missing: generate data/luna_tiny's test zone first (README)")
    cv2.setNumThreads(args.threads)

    from planet_nn.base.pixels import read_map
    from planet_nn.base.rig_config import load_rig_config
    from planet_nn.runtime.rover_views import reproject_rover_views
    from planet_nn.search.ensemble import open_exported
    from planet_nn.search.grid import make_grid, orbital_windows
    from planet_nn.search.index import project_index
    from planet_nn.search.sun_rotation import turned_orbital_windows

    scorer = open_exported(args.model, threads=args.threads)
    image, geo = read_map(ZONE.with_suffix(".png"), ZONE.with_suffix(".json"))
    grid = make_grid(geo, scorer.window_m, 5.0)
    ids = np.arange(len(grid))
    plain = orbital_windows(image, grid, scorer.input_hw)
    turned = turned_orbital_windows(image, grid, scorer.input_hw, args.turn_deg)

    def index(source):
        return project_index(scorer, source, grid.xy_m, "bench", batch_size=64, progress=False)

    with np.load(SHARD) as z:
        views, yaw = z["views"][0].astype(np.float32) / 255.0, float(z["yaw_rad"][0])
    rig = load_rig_config(ROOT / "data" / "luna_tiny" / "rig.yaml")
    headings = iter(yaw - math.radians(k + 0.5) for k in range(args.repeats + 1))  # a new heading each time
    reproject_rover_views(views, rig, next(headings), scorer.window_m)  # the rig's maps built once
    result = {
        "bench": "heading_align",
        "model": args.model,
        "map_px": list(image.shape),
        "windows": len(grid),
        "turn_deg": args.turn_deg,
        "threads": args.threads,
        "windows_plain_s": median_seconds(lambda: plain(ids), args.repeats),
        "windows_turned_s": median_seconds(lambda: turned(ids), args.repeats),
        "index_plain_s": median_seconds(lambda: index(plain), args.repeats),
        "index_turned_s": median_seconds(lambda: index(turned), args.repeats),
        "query_reproject_s": median_seconds(
            lambda: reproject_rover_views(views, rig, next(headings), scorer.window_m), args.repeats
        ),
        "machine": platform.processor() or platform.machine(),
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
