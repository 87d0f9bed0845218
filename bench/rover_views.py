"""Benchmark of the rover's own reprojection (numpy + cv2, no torch); prints one JSON object.

    python bench/rover_views.py [--repeats 20] [--threads 1] [--no-training-side]

For the tiny rig (4 views of 256 x 144 px -> a 50 m square at 0.05 m/px, area-resized to
224 px), with and without lens distortion:
- ``first_call_s``: the first query of a rig in a process: weights, masks and undistortion
  maps built, then the reprojection;
- ``new_heading_s``: median of later queries at a heading not seen before (the rig's maps
  reused, the heading's homographies, weights and coverage on the ground built);
- ``cached_s``: median of queries at a heading seen before (everything reused);
- ``training_side_s``: ``geometry.reproject.reproject_to_ground`` (torch, CPU) on the same
  views, median, for comparison (imported last, so the runtime figures are torch-free).
The views are ``data/luna_tiny`` test views when that dataset is present, else random.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / "configs" / "rig" / "tiny.yaml"
SHARD = ROOT / "data" / "luna_tiny" / "test" / "shard_00000.npz"


def views_to_time() -> tuple[np.ndarray, str]:
    if SHARD.is_file():
        with np.load(SHARD) as z:
            return z["views"][0].astype(np.float32) / 255.0, str(SHARD.relative_to(ROOT))
    rng = np.random.default_rng(0)
    return cv2.GaussianBlur(rng.random((4, 144, 256), dtype=np.float32), (0, 0), 2), "random"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", type=int, default=1, help="cv2.setNumThreads (0 = OpenCV's default)")
    ap.add_argument("--no-training-side", action="store_true")
    args = ap.parse_args()
    cv2.setNumThreads(args.threads)

    from planet_nn.base.rig_config import load_rig_config
    from planet_nn.runtime.rover_views import reproject_rover_views

    views, source = views_to_time()
    distorted = yaml.safe_load(RIG.read_text())
    for v in distorted["views"]:
        v["distortion"].update(k1=-0.15, k2=0.02)
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "rig.yaml").write_text(yaml.safe_dump(distorted))
        rigs = {"pinhole": load_rig_config(RIG), "distorted": load_rig_config(Path(tmp) / "rig.yaml")}
    headings = np.linspace(0.0, 2 * np.pi, args.repeats, endpoint=False)
    result: dict = {
        "bench": "rover_views",
        "machine": platform.processor() or platform.machine(),
        "cv2_threads": cv2.getNumThreads(),
        "views": source,
        "view_px": list(views.shape[1:]),
        "out_px": 224,
        "work_px": 1000,
        "repeats": args.repeats,
    }
    for name, rig in rigs.items():
        t0 = time.perf_counter()
        _, built = reproject_rover_views(views, rig, 0.0, window_m=50.0)
        first = time.perf_counter() - t0
        assert built["rig_maps_built"], "the first call of a rig builds its maps"
        new_heading, cached = [], []
        for h in headings[1:]:
            for times in (new_heading, cached):  # a heading first seen, then the same again
                t0 = time.perf_counter()
                reproject_rover_views(views, rig, float(h), window_m=50.0)
                times.append(time.perf_counter() - t0)
        result[name] = {
            "first_call_s": round(first, 4),
            "new_heading_s": round(statistics.median(new_heading), 4),
            "cached_s": round(statistics.median(cached), 4),
        }
    if not args.no_training_side:
        import torch

        from planet_nn.base.camera import Rig
        from planet_nn.geometry.config import ReprojectConfig
        from planet_nn.geometry.reproject import reproject_to_ground

        torch.set_num_threads(max(args.threads, 1))
        x = torch.from_numpy(views)[None]
        for name, rig in rigs.items():
            r = Rig(rig)
            reproject_to_ground(x, r, ReprojectConfig(), heading_rad=0.0)  # weights cached, as in generate
            times = []
            for h in headings:
                t0 = time.perf_counter()
                reproject_to_ground(x, r, ReprojectConfig(), heading_rad=float(h))
                times.append(time.perf_counter() - t0)
            result[name]["training_side_s"] = round(statistics.median(times), 4)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
