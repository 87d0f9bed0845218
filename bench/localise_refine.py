"""What sub-cell refinement costs the rover: ``planet-nn localise`` query time with and without.

    planet-nn demo                      # writes demo_out/orbital_test.png and query_topdown.png
    python bench/localise_refine.py [--model models/v0_tiny_distil48_mirror] [--map M --query Q]

The runtime's own call (``planet_nn.runtime.localise.localise``, onnxruntime + numpy) on one
map and query: the index is built once, then each setting of ``--refine-top`` (0 = plain, and
``--k``) is called ``--repeat`` times with the index cached. ``query_seconds`` is what
``localise.json`` reports: encode the query, score every candidate and, refined, read, encode
and score the top K cells' sub-cell windows. Prints one JSON object (median and minimum).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
from pathlib import Path

from planet_nn.runtime.localise import localise

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=str(REPO / "models" / "v0_tiny_distil48_mirror"))
    parser.add_argument("--map", default="demo_out/orbital_test.png", help="map with its .json sidecar")
    parser.add_argument("--query", default="demo_out/query_topdown.png")
    parser.add_argument("--k", type=int, default=5, help="refined cells (default 5)")
    parser.add_argument("--repeat", type=int, default=6)
    parser.add_argument("--threads", type=int, default=1, help="onnxruntime threads (default 1)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as out:
        run = dict(top=5, out_dir=out, threads=args.threads)
        first = localise(args.model, args.map, args.query, refine_top=0, **run)  # builds the index
        times = {}
        for k in (0, args.k):
            seconds = [
                localise(args.model, args.map, args.query, refine_top=k, **run)["query_seconds"]
                for _ in range(args.repeat)
            ]
            times[f"refine_top_{k}"] = {
                "median_ms": round(1e3 * statistics.median(seconds), 2),
                "min_ms": round(1e3 * min(seconds), 2),
            }
    print(
        json.dumps(
            {
                "bench": "localise_refine",
                "model": args.model,
                "map": args.map,
                "candidates": first["candidates"],
                "mirror": first["mirror"] is not None,
                "threads": args.threads,
                "repeat": args.repeat,
                "query_seconds": times,
                "index_seconds": first["index_seconds"],
                "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()},
            }
        )
    )


if __name__ == "__main__":
    main()
