"""An index over a map larger than memory: a 20,000 x 20,000 px GeoTIFF read by tiles.

    nice python bench/index_large_map.py [--size 20000] [--step-m 50] [--out runs/bench_large_map]

Writes (once) a uint8 GeoTIFF of ``--size`` px square at 0.5 m/px (a 10 km LROC NAC-like
mosaic in the Moon's equirectangular CRS, 512 px tiles, its north-east quarter no-data) in
a child process, then builds the rover runtime's map index over it with the shipped model
(``planet_nn.runtime.map_input`` + ``localise.cached_index``, what ``planet-nn localise``
runs), onnxruntime on ``--threads`` threads. Prints one JSON object: map size, strips and
boxes read, windows (scored and skipped), seconds, and this process's peak RSS against the
map's size as float32.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
RES_M = 0.5


def write_map(path: Path, size: int) -> None:
    """The GeoTIFF, written 512 rows at a time (blurred noise; the NE quarter is no-data)."""
    import cv2
    import rasterio
    from rasterio.transform import from_origin

    rng = np.random.default_rng(0)
    profile = {
        "driver": "GTiff", "width": size, "height": size, "count": 1, "dtype": "uint8", "nodata": 0,
        "crs": "IAU_2015:30110", "transform": from_origin(0.0, size * RES_M, RES_M, RES_M),
        "tiled": True, "blockxsize": 512, "blockysize": 512, "BIGTIFF": "IF_SAFER",
    }  # fmt: skip
    tmp = path.with_suffix(".tmp.tif")
    with rasterio.open(tmp, "w", **profile) as f:
        for i0 in range(0, size, 512):
            h = min(512, size - i0)
            strip = cv2.GaussianBlur(rng.random((h, size), dtype=np.float32), (0, 0), 2.0)
            strip = np.clip((strip - 0.5) * 8.0 * 254 + 128, 1, 255).astype(np.uint8)
            strip[: max(0, min(h, size // 2 - i0)), size // 2 :] = 0  # rows north of the middle
            f.write(strip, 1, window=rasterio.windows.Window(0, i0, size, h))
    os.replace(tmp, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=20000, help="map side, px (0.5 m/px)")
    parser.add_argument("--window-m", type=float, default=50.0)
    parser.add_argument("--step-m", type=float, default=50.0)
    parser.add_argument("--model", default=str(REPO / "models" / "v0_tiny"))
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default=str(REPO / "runs" / "bench_large_map"))
    parser.add_argument("--write-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    map_path = out / f"map_{args.size}.tif"
    if args.write_only:
        write_map(map_path, args.size)
        return
    t0 = time.perf_counter()
    if not map_path.is_file():  # in a child, so its memory is not this process's peak
        subprocess.run(
            [sys.executable, __file__, "--size", str(args.size), "--out", str(out), "--write-only"],
            check=True,
        )
    t_write = time.perf_counter() - t0

    from planet_nn.runtime.localise import cached_index
    from planet_nn.runtime.map_input import map_candidates
    from planet_nn.search.ensemble import open_exported

    scorer = open_exported(args.model, threads=args.threads)
    t0 = time.perf_counter()
    maps = map_candidates(map_path, None, args.window_m, args.step_m, scorer.input_hw)
    t_scan = time.perf_counter() - t0
    boxes = [0]
    read = maps.raster.read

    def counted(*a):
        boxes[0] += 1
        return read(*a)

    maps.raster.read = counted
    for old in out.glob("index_*.npz"):
        old.unlink()  # always build
    meta = {"grid": maps.grid, "model": args.model, "map": str(map_path)}
    proj, _, built, t_index = cached_index(
        scorer, out, maps.pixels, maps.grid, maps.xy_m, maps.windows, meta, batch_size=64
    )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB
    h, w = maps.raster.shape
    print(
        json.dumps(
            {
                "map_px": [h, w],
                "map_m": [h * RES_M, w * RES_M],
                "map_uint8_mb": round(h * w / 2**20, 1),
                "map_float32_mb": round(4 * h * w / 2**20, 1),
                "window_m": args.window_m,
                "step_m": args.step_m,
                "windows": int(maps.cand.shape[0] * maps.cand.shape[1]),
                "scored": len(proj),
                "skipped_nodata": maps.skipped,
                "strips_scanned": -(-h // 256),
                "boxes_read": boxes[0],
                "built": built,
                "write_seconds": round(t_write, 1),
                "scan_seconds": round(t_scan, 1),
                "index_seconds": round(t_index, 1),
                "peak_rss_mb": round(peak / 2**20, 1),
                "peak_rss_over_float32_map": round(peak / (4 * h * w), 3),
                "threads": args.threads,
                "machine": platform.processor() or platform.machine(),
            }
        )
    )


if __name__ == "__main__":
    main()
