"""Contact sheet: the rig's views over the reprojection beside its orbital crop, as one PNG."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from planet_nn.fileio import save_image_atomic


def _u8(img) -> np.ndarray:
    a = img.detach().cpu().float().numpy() if hasattr(img, "detach") else np.asarray(img, dtype=np.float32)
    if a.dtype != np.uint8:
        a = (
            np.clip(a * 255.0 + 0.5, 0, 255).astype(np.uint8)
            if a.max() <= 1.0 + 1e-6
            else np.clip(a, 0, 255).astype(np.uint8)
        )
    return a


def _label(img: np.ndarray, text: str) -> np.ndarray:
    out = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    cv2.putText(out, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (80, 220, 255), 1, cv2.LINE_AA)
    return out


def contact_sheet(
    views,
    names: Sequence[str],
    top_down,
    orbital,
    view_scale: float = 1.0,
    panel_px: int = 448,
    title: str = "",
) -> np.ndarray:
    """A (rows, cols, 3) uint8 BGR sheet.

    ``views``: (V, H, W) in [0, 1] (or uint8); ``top_down`` and ``orbital``: (S, S) images of
    the same square, shown side by side at ``panel_px``; views in a row above at ``view_scale``.
    """
    tiles = []
    for v, name in zip(views, names, strict=True):
        a = _u8(v)
        if view_scale != 1.0:
            a = cv2.resize(a, None, fx=view_scale, fy=view_scale, interpolation=cv2.INTER_AREA)
        tiles.append(_label(a, name))
    row1 = np.concatenate([np.pad(t, ((2, 2), (2, 2), (0, 0)), constant_values=40) for t in tiles], 1)
    panels = []
    for img, name in ((top_down, "reprojection (50 m, north up)"), (orbital, "orbital crop (50 m)")):
        a = cv2.resize(_u8(img), (panel_px, panel_px), interpolation=cv2.INTER_NEAREST)
        panels.append(np.pad(_label(a, name), ((2, 2), (2, 2), (0, 0)), constant_values=40))
    row2 = np.concatenate(panels, 1)
    width = max(row1.shape[1], row2.shape[1])
    rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0)), constant_values=40) for r in (row1, row2)]
    if title:
        bar = np.full((28, width, 3), 40, np.uint8)
        cv2.putText(bar, title, (6, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
        rows.insert(0, bar)
    return np.concatenate(rows, 0)


def save_contact_sheet(path: str | os.PathLike, *args, **kwargs) -> Path:
    """:func:`contact_sheet` written atomically as a PNG."""
    return save_image_atomic(path, contact_sheet(*args, **kwargs))
