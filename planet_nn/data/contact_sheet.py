"""A PNG to eyeball a generated zone: rover views beside twin views, top-down beside orbital."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def label(image: np.ndarray, text: str) -> np.ndarray:
    """``image`` (H, W) uint8 with a black strip above it holding ``text``."""
    import cv2

    strip = np.zeros((22, image.shape[1]), np.uint8)
    cv2.putText(strip, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, 255, 1, cv2.LINE_AA)
    return np.vstack([strip, image])


def contact_sheet(root: str | Path, zone: str, out_png: str | Path, count: int = 3) -> Path:
    """A PNG comparing, at ``count`` locations of a zone, the rover's views (top row of each
    block) with the twin world's views at the same place (bottom row), and the top-down
    reprojection beside its orbital crop."""
    import cv2

    from planet_nn.data.shards import load_zone
    from planet_nn.fileio import save_image_atomic

    za = load_zone(root, zone)
    picks = np.linspace(0, len(za) - 1, min(count, len(za))).round().astype(int)
    names = ("front", "right", "rear", "left")
    blocks = []
    for k in picks:
        hv = za.views.shape[2]
        rover = np.hstack([label(v, f"rover {n}") for v, n in zip(za.views[k], names, strict=False)])
        twin = np.hstack([label(v, f"twin {n}") for v, n in zip(za.twin_views[k], names, strict=False)])
        side = 2 * hv + 22
        top = cv2.resize(za.topdown[k], (side, side), interpolation=cv2.INTER_AREA)
        orb = cv2.resize(za.orbital[k], (side, side), interpolation=cv2.INTER_AREA)
        right = np.hstack([label(top, "top-down (query v0)"), label(orb, "orbital crop 50 m")])
        left = np.vstack([rover, twin])
        pad = np.zeros((right.shape[0] - left.shape[0], left.shape[1]), np.uint8)
        x, y = za.xy_m[k]
        head = label(
            np.zeros((0, left.shape[1] + right.shape[1] + 8), np.uint8),
            f"{zone} location {za.index[k]}: x={x:.1f} m, y={y:.1f} m, "
            f"heading {np.degrees(za.yaw_rad[k]):.0f} deg",
        )
        body = np.hstack([np.vstack([left, pad]), np.zeros((right.shape[0], 8), np.uint8), right])
        blocks.append(np.vstack([head, body, np.full((6, body.shape[1]), 80, np.uint8)]))
    return save_image_atomic(out_png, np.vstack(blocks))
