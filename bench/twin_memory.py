"""Benchmark loading a generated zone's twin world: peak RSS and time of ``twin_raster``.

A generation worker (and a v1 candidate render) holds the zone's twin world whole: its
orbital-resolution layer (0.22 m/px over the zone and its margin) with heights resampled from
the 1 m twin DEM, and a 1 m far layer. Each zone is measured in its own process (peak RSS is
per process), so the numbers are what one worker pays before it renders anything. Prints one
JSON object; the sha256 of the layers shows that a change to the loading kept its numbers.

Run: ``python bench/twin_memory.py --dataset data/luna_cpu [--zones test,train]``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import resource
import subprocess
import sys
import time
from pathlib import Path


def peak_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # Linux: KiB


def measure(dataset: str, zone: str) -> dict:
    """One zone in this process: RSS after the zone files, peak after twin_raster, hash."""
    from planet_nn.data.twin_files import load_twin_products
    from planet_nn.world.twin import twin_raster

    products = load_twin_products(Path(dataset), zone)
    files_gb = peak_gb()
    t0 = time.perf_counter()
    stack = twin_raster(products)
    seconds = time.perf_counter() - t0
    peak = peak_gb()  # before hashing: the hash reads the layers in place, but keep it out
    h = hashlib.sha256()
    for layer in stack.layers:
        h.update(layer.height_m.contiguous().numpy())  # the buffer itself, no bytes copy
        h.update(layer.albedo.contiguous().numpy())
    return {
        "zone": zone,
        "near_layer_px": list(products.near_texture.shape),
        "rss_after_files_gb": round(files_gb, 3),
        "peak_rss_gb": round(peak, 3),
        "twin_raster_s": round(seconds, 2),
        "layers_sha256": h.hexdigest()[:16],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", required=True, help="a folder written by planet-nn generate")
    parser.add_argument("--zones", default="test,train", help="comma-separated zones (default: test,train)")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # internal: measure this zone here
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.dataset, args.one)))
        return
    rows = []
    for zone in args.zones.split(","):
        cmd = [sys.executable, __file__, "--dataset", args.dataset, "--one", zone]
        done = subprocess.run(cmd, capture_output=True, text=True, check=True)
        rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
    print(json.dumps({"dataset": args.dataset, "zones": rows}, indent=1))


if __name__ == "__main__":
    main()
