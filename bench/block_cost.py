"""Benchmark one rover block of a data config: its layers' pixels, seconds and peak RSS.

Prepares the block (and its shared far square) of a zone that ``generate`` would prepare,
in this process, and prints one JSON object, beside what the whole-zone fine layer of
that zone would hold (what ``rover_blocks`` avoids):

    python bench/block_cost.py --config configs/data/luna.yaml --zone train device=cpu
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from generate import _status_kb  # noqa: E402  (the sweep's RSS reader)

from planet_nn.config import load_config  # noqa: E402
from planet_nn.data.config import DataConfig  # noqa: E402
from planet_nn.data.pipeline import LunaPipeline  # noqa: E402
from planet_nn.data.plan import rover_sun  # noqa: E402
from planet_nn.errors import ConfigError  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--zone", default="train")
    ap.add_argument("--block", default="5,5", help="block (column, row) of the zone")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("overrides", nargs="*", help="config overrides, key=value")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = load_config(DataConfig, args.config, args.overrides)
    if cfg.rover_blocks is None:
        raise ConfigError(f"{args.config} has no rover_blocks: a zone's terrain is prepared whole")
    pipe = LunaPipeline.from_config(cfg)
    pipe.progress = False
    sun = rover_sun(cfg, pipe.world_cfg.sun, args.zone, 0)
    block = tuple(int(v) for v in args.block.split(","))
    Path("/proc/self/clear_refs").write_text("5")  # the peak from here
    t0 = time.perf_counter()
    shaded = pipe.rover_block(args.zone, sun, block)
    seconds = time.perf_counter() - t0
    rover = pipe.world_cfg.rover
    x0, y0, x1, y1 = pipe.location_area(args.zone)
    whole_px = ((x1 - x0 + 2 * rover.near_half_m) / rover.near_res_m) * (
        (y1 - y0 + 2 * rover.near_half_m) / rover.near_res_m
    )
    row = {
        "config": Path(args.config).name,
        "zone": args.zone,
        "block": list(block),
        "near_layer_mpx": round(shaded.layers[0].geo.width_px * shaded.layers[0].geo.height_px / 1e6, 2),
        "far_layer_mpx": round(shaded.layers[1].geo.width_px * shaded.layers[1].geo.height_px / 1e6, 2),
        "seconds": round(seconds, 1),
        "peak_rss_gb": round(_status_kb("VmHWM") / 2**20, 2),
        "whole_zone_near_layer_gpx": round(whole_px / 1e9, 2),
        "threads": args.threads,
        "machine": platform.processor() or platform.machine(),
    }
    print(json.dumps(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
