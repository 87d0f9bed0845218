"""Twin views from a window per block (``rover_blocks.twin_overlap_m``) against the whole twin.

The val zone resized to ``--zone-size`` (as ``bench/generate.py``'s sweep sizes it), its zone
files made in a temporary folder, then the first ``--locations`` locations' twin views
rendered from the zone's whole twin and from their block's window for each overlap. Prints
one JSON object per overlap: the share of pixels off by more than 0 / 1 / 4 grey levels, the
mean and largest difference, the image rows those off by more than 4 lie in (5th, 50th and
95th percentile), and the window's pixels (what a worker holds instead of the whole layer):

    python bench/twin_windows.py [--zone-size 1050] [--locations 8] [--overlaps 25,50,100,200]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from generate import make_val_zone_files, sized_config  # noqa: E402  (the sweep's zone sizing)

from planet_nn.data.plan import all_jobs  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(REPO / "configs/data/luna_cpu.yaml"))
    ap.add_argument("--zone-size", type=float, default=1050.0, help="val zone side, metres")
    ap.add_argument("--locations", type=int, default=8)
    ap.add_argument("--overlaps", default="25,50,100,200", help="twin_overlap_m values, metres")
    ap.add_argument("--block-side", type=float, default=100.0)
    ap.add_argument("--far-side", type=float, default=400.0)
    args = ap.parse_args()
    args.mode, args.twin_overlap = "blocks", None
    cfg = sized_config(args, args.zone_size)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "data"
        pipe = make_val_zone_files(cfg, root)
        job = all_jobs(cfg)[0]
        poses = [pipe.location_pose("val", i) for i in range(job.first_id, job.first_id + args.locations)]
        xy = np.array([p[:2] for p in poses])
        yaw = np.array([p[2] for p in poses])
        blocks_of = pipe._blocks_of("val", poses)
        sun = pipe.world_cfg.sun
        whole_twin = pipe.twin_for_block(root, "val", None)
        whole = pipe.render_api.twin(whole_twin, xy, yaw, sun).astype(np.int16)
        whole_px = whole_twin.layers[0].geo.width_px * whole_twin.layers[0].geo.height_px
        for overlap in [float(v) for v in args.overlaps.split(",")]:
            blocks = dataclasses.replace(cfg.rover_blocks, twin_overlap_m=overlap)
            pipe.cfg = dataclasses.replace(cfg, rover_blocks=blocks)
            pipe._twin_window = None
            views, window_px = [], []
            for k, block in enumerate(blocks_of):
                twin = pipe.twin_for_block(root, "val", block)
                views.append(pipe.render_api.twin(twin, xy[k : k + 1], yaw[k : k + 1], sun)[0])
                window_px.append(twin.layers[0].geo.width_px * twin.layers[0].geo.height_px)
            diff = np.abs(np.stack(views).astype(np.int16) - whole)
            rows = np.nonzero(diff > 4)[2]  # image row of each pixel off by more than 4 levels
            spread = [int(v) for v in np.percentile(rows, [5, 50, 95])] if len(rows) else None
            row = {
                "zone_m": args.zone_size,
                "twin_overlap_m": overlap,
                "views": int(diff.shape[0] * diff.shape[1]),
                "share_off_by_more_than_0": round(float((diff > 0).mean()), 5),
                "share_off_by_more_than_1": round(float((diff > 1).mean()), 5),
                "share_off_by_more_than_4": round(float((diff > 4).mean()), 5),
                "mean_abs_diff": round(float(diff.mean()), 4),
                "max_abs_diff": int(diff.max()),
                "rows_off_by_more_than_4_p5_p50_p95": spread,  # of image_rows; the horizon is near the top
                "image_rows": int(diff.shape[2]),
                "window_mpx": round(max(window_px) / 1e6, 2),
                "whole_layer_mpx": round(whole_px / 1e6, 2),
                "torch_threads": torch.get_num_threads(),
            }
            print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
