"""Turning images by any angle about their centres, numpy or torch (OpenCV underneath).

Used twice, as ``base/sun_mirror.py`` is: the search's rotation looks (``search/looks.py``)
and training's paired rotation (``data.augment.paired_rotation_deg``), so a pair is turned the
same way in both. Counter-clockwise for positive angles, as ``np.rot90``: a turn by 90 k deg
reproduces ``np.rot90(x, k)`` exactly. Bilinear; the corners a turn brings in from outside
the image are mirrored from inside it (``cv2.BORDER_REFLECT_101``), not black.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def rotated(images: Any, angle_deg: float) -> Any:
    """``images`` (..., H, W), numpy or torch, each turned counter-clockwise by ``angle_deg``
    about its centre; the same type and dtype back (a torch tensor on its own device)."""
    import cv2

    if type(images).__module__.startswith("torch"):
        import torch  # only reached with torch tensors: the rover's numpy path never imports it

        turned = rotated(images.detach().cpu().numpy(), angle_deg)
        return torch.from_numpy(turned).to(images.device, images.dtype)
    x = np.asarray(images)
    h, w = x.shape[-2:]
    m = cv2.getRotationMatrix2D(((w - 1) / 2.0, (h - 1) / 2.0), float(angle_deg), 1.0)
    flat = np.ascontiguousarray(x.reshape(-1, h, w), dtype=np.float32)
    out = np.empty_like(flat)
    for k, image in enumerate(flat):
        out[k] = cv2.warpAffine(image, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    return out.reshape(x.shape).astype(x.dtype, copy=False)
