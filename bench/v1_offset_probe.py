"""How much of v1's offset the pixels carry, with no network: a linear probe.

For each matching pair (the rover's 4 views against a twin render within 4.5 m, the pairs v1
trains on, ``data.twin_offsets`` of ``configs/model/v1_tiny.yaml``) every view is cut into
4 row bands x 4 column blocks; each cell of the rover's gradient image is found in the twin
render's by ``cv2.matchTemplate`` (normalised correlation, shifts of up to 24 px across and
3 px up or down), giving the cell's expected shift (a soft-argmax) and its peak: 192 numbers
a pair. A ridge regression from them to (dx, dy) is fitted on the train zones of some
worlds and scored on the val zones of others. Prints one JSON object per ridge weight:

    python bench/v1_offset_probe.py [--data data/luna_worlds_onesun_tiny] [--train w000,w001]
                                    [--val w002,w003] [--locations 400]

``offset_err_m`` against ``zero_err_m`` (the mean true offset) says whether the offset is in
the views at all; a learned head should do at least as well.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import yaml

from planet_nn.data.datasets import resize_stack
from planet_nn.data.shards import load_zone
from planet_nn.data.twin_offsets import TwinOffsetConfig, ensure_twin_offsets

REPO = Path(__file__).resolve().parents[1]
BANDS = ((18, 30), (30, 42), (42, 54), (54, 66))  # image rows of the ground, 72-row views
BLOCK_PX, MAX_U, MAX_V = 32, 24, 3


def gradient(view: np.ndarray) -> np.ndarray:
    """(H, W) uint8 -> float32 sum of the horizontal and vertical Sobel derivatives."""
    v = view.astype(np.float32)
    return cv2.Sobel(v, cv2.CV_32F, 1, 0, ksize=3) + cv2.Sobel(v, cv2.CV_32F, 0, 1, ksize=3)


def cell_shifts(rover: np.ndarray, twin: np.ndarray, temperature: float = 0.05) -> list[float]:
    """(4, H, W) uint8 views of each side -> per cell (expected u, expected v, peak), flattened."""
    vv, uu = np.mgrid[-MAX_V : MAX_V + 1, -MAX_U : MAX_U + 1]
    out: list[float] = []
    for a, b in zip(rover, twin, strict=True):
        ga = gradient(a)
        gb = cv2.copyMakeBorder(gradient(b), MAX_V, MAX_V, MAX_U, MAX_U, cv2.BORDER_CONSTANT, value=0)
        for r0, r1 in BANDS:
            for c0 in range(0, a.shape[1], BLOCK_PX):
                cell = ga[r0:r1, c0 : c0 + BLOCK_PX]
                if cell.std() < 1e-3:  # sky or a flat patch: nothing to find
                    out += [0.0, 0.0, 0.0]
                    continue
                window = gb[r0 : r1 + 2 * MAX_V, c0 : c0 + BLOCK_PX + 2 * MAX_U]
                corr = np.nan_to_num(cv2.matchTemplate(window, cell, cv2.TM_CCOEFF_NORMED))
                p = np.exp((corr - corr.max()) / temperature)
                p /= p.sum()
                out += [float((p * uu).sum()), float((p * vv).sum()), float(corr.max())]
    return out


def probe_pairs(
    root: Path, zone_name: str, cfg: TwinOffsetConfig, locations: int
) -> tuple[np.ndarray, np.ndarray]:
    """Features (N, 192) and true offsets (N, 2) of the matching pairs of one world's zone."""
    zone = load_zone(root, zone_name)
    offsets = ensure_twin_offsets(root, zone, cfg, (72, 128), progress=False)
    feats, truth = [], []
    for i in range(min(locations, len(zone))):
        rover = resize_stack(zone.views[i], (72, 128))
        for k in range(cfg.positives):
            feats.append(cell_shifts(rover, offsets.views[i, k]))
            truth.append(offsets.offset_m[i, k])
    return np.array(feats), np.array(truth)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default="data/luna_worlds_onesun_tiny")
    ap.add_argument("--train", default="w000,w001", help="worlds whose train zones fit the probe")
    ap.add_argument("--val", default="w002,w003", help="worlds whose val zones score it")
    ap.add_argument("--locations", type=int, default=400, help="train locations per world")
    args = ap.parse_args()
    # the pairs of configs/model/v1_tiny.yaml (the same cache files its training reads)
    recipe = yaml.safe_load((REPO / "configs" / "model" / "v1_tiny.yaml").read_text())
    cfg = TwinOffsetConfig(**recipe["data"]["twin_offsets"])
    data = Path(args.data)
    fit = [probe_pairs(data / w, "train", cfg, args.locations) for w in args.train.split(",")]
    score = [probe_pairs(data / w, "val", cfg, 10**9) for w in args.val.split(",")]
    x_fit, y_fit = (np.concatenate(a) for a in zip(*fit, strict=True))
    x_val, y_val = (np.concatenate(a) for a in zip(*score, strict=True))
    design = lambda x: np.concatenate([x, np.ones((len(x), 1))], axis=1)  # noqa: E731
    a = design(x_fit)
    for ridge in (1.0, 100.0, 1000.0):
        w = np.linalg.solve(a.T @ a + ridge * np.eye(a.shape[1]), a.T @ y_fit)
        err = np.linalg.norm(design(x_val) @ w - y_val, axis=1).mean()
        zero = np.linalg.norm(y_val, axis=1).mean()
        row = {
            "ridge": ridge,
            "fit_pairs": len(y_fit),
            "val_pairs": len(y_val),
            "offset_err_m": round(float(err), 3),
            "zero_err_m": round(float(zero), 3),
            "ratio": round(float(err / zero), 3),
        }
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
