"""Benchmark ``planet-nn generate`` on luna_tiny: locations/s with 1 and 2 workers, bytes/location.

Prints one JSON object. A short run (``--locations`` in the val zone) is enough: every
location costs the same; the zone files (orbital map + twin world) are made once per
dataset and timed separately.

    python bench/generate.py [--locations 24] [--config configs/data/luna_tiny.yaml]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
from pathlib import Path

import torch

from planet_nn.config import load_config
from planet_nn.data.config import DataConfig
from planet_nn.data.generate import generate

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(REPO / "configs/data/luna_tiny.yaml"))
    ap.add_argument("--locations", type=int, default=24, help="locations per run (val zone)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    n = args.locations
    overrides = [f"zones={{val: {n}}}", f"shard_size={max(1, n // 6)}"]
    cfg = load_config(DataConfig, args.config, overrides)
    result: dict = {
        "config": Path(args.config).name,
        "locations": n,
        "shard_size": cfg.shard_size,
        "torch_threads": torch.get_num_threads(),
        "machine": platform.processor() or platform.machine(),
        "python": sys.version.split()[0],
    }
    with tempfile.TemporaryDirectory() as tmp:
        for w in args.workers:
            out = Path(tmp) / f"w{w}"
            s = generate(cfg, out, workers=w, progress=False)
            result[f"locations_per_s_{w}_worker{'s' if w > 1 else ''}"] = round(n / s["render_seconds"], 3)
            result[f"render_seconds_{w}"] = round(s["render_seconds"], 2)
            result.setdefault("zone_files_seconds", round(s["zone_seconds"], 2))
        shard_bytes = sum(p.stat().st_size for p in out.glob("val/shard_*.npz"))
        zone_bytes = sum(p.stat().st_size for p in (out / "zones").iterdir())
        result["bytes_per_location"] = int(shard_bytes / n)
        result["zone_files_bytes_val"] = int(zone_bytes)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
