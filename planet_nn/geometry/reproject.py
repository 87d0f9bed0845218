"""Rover views -> a north-up top-down image on the local ground plane (thesis 4.3.1.2).

Each view is warped onto the plane ``z = 0`` under the rover (the camera at its mast height
above it) with its ground-plane homography and ``kornia.geometry.warp_perspective``. Ground
farther than ``max_ahead_m`` ahead of a camera is cut away; the views are blended with
weights ``cos(angle off the optical axis)^p`` so the quadrant seams are smooth, and what no
view sees (the square around the rover below the lowest rays) stays black. The result is
``square_m`` wide at ``work_res_m`` (50 m at 0.05 m/px = 1000 px), north up, rover at the
centre, then area-resized to ``out_px`` (224 by default).

Each view pixel is kept when its ray meets the plane within ``max_ahead_m`` ahead (the
thesis cropped those image rows) and weighted by cos(angle off the optical axis)^p; weight
and mask are warped with the image, so nothing is computed per ground pixel but the blend.

The maths (homographies, weights) and the OpenCV sampler of the CPU path are numpy code in
``geometry/ground.py``, shared with the torch-free rover runtime; this module wraps them in
tensors, undistorts with kornia and adds the kornia sampler for other devices.

The output grid is that of ``MapGeo.crop(orbital, x, y, square_m)`` for a rover at (x, y):
pixel (i, j) centre lies at x + (j + 0.5) res - square_m / 2 east and
y + square_m / 2 - (i + 0.5) res north.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from planet_nn.base.camera import Rig
from planet_nn.base.rig_config import RigConfig
from planet_nn.errors import InputError
from planet_nn.geometry import ground
from planet_nn.geometry.config import ReprojectConfig


def ground_homographies(rig: Rig, cfg: ReprojectConfig, heading_rad: torch.Tensor) -> torch.Tensor:
    """(B, V, 3, 3) float64: top-down work pixel (j, i, 1) -> pinhole view pixel (u, v, w)."""
    return torch.from_numpy(ground.ground_homographies(rig.cfg, cfg, heading_rad.double().cpu().numpy()))


def view_weights(rig: Rig, cfg: ReprojectConfig) -> torch.Tensor:
    """(V, 2, H, W) float32 per view pixel: blend weight and kept-ground mask (``ground.view_weights``)."""
    return torch.from_numpy(ground.view_weights(rig.cfg, cfg))


def reproject_to_ground(
    views: torch.Tensor,
    rig: Rig | RigConfig,
    cfg: ReprojectConfig,
    heading_rad: torch.Tensor | float | None = None,
    return_weight: bool = False,
) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
    """Blend the rig's views (B, V, H, W) into a north-up top-down image (B, out_px, out_px).

    ``heading_rad``: rover heading clockwise from north, float or (B,); default 0.
    Views are in [0, 1] as the rig's lenses recorded them (distortion is removed here).
    With ``return_weight`` also returns the coverage (B, out_px, out_px) in [0, 1]: the
    fraction of each output pixel that some view saw (0 in the unseen square).
    """
    rig = rig if isinstance(rig, Rig) else Rig(rig)
    if views.dim() != 4 or views.shape[1] != len(rig) or tuple(views.shape[-2:]) != rig.size:
        raise InputError(
            f"views must be (B, {len(rig)}, {rig.size[0]}, {rig.size[1]}) for this rig, "
            f"got {tuple(views.shape)}"
        )
    B, V, H, W = views.shape
    device = views.device
    heading = _headings(heading_rad, B)
    S = cfg.work_px
    x = views.float()
    if any(c.distorted for c in rig.cameras):
        x = torch.stack([c.undistort_images(x[:, v, None])[:, 0] for v, c in enumerate(rig.cameras)], 1)
    wk = _cached_view_weights(rig, cfg).to(device)  # (V, 2, H, W)
    src = torch.stack([wk[None, :, 0] * x, wk[None, :, 0].expand_as(x), wk[None, :, 1].expand_as(x)], 2)
    view_from_ground = ground_homographies(rig, cfg, heading)  # (B, V, 3, 3)
    ground_from_view = torch.linalg.inv(view_from_ground)  # (B, V, 3, 3) for warps view -> ground
    if device.type == "cpu":
        top, coverage = _blend_cpu(src, ground_from_view, S, cfg.out_px)
    else:
        top, coverage = _blend_torch(src, ground_from_view, S, cfg.out_px)
    if return_weight:
        return top, coverage
    return top


_WEIGHTS: dict[tuple, torch.Tensor] = {}


def _cached_view_weights(rig: Rig, cfg: ReprojectConfig) -> torch.Tensor:
    key = (repr(rig.cfg), cfg.max_ahead_m, cfg.blend_power)
    if key not in _WEIGHTS:
        if len(_WEIGHTS) > 16:
            _WEIGHTS.clear()
        _WEIGHTS[key] = view_weights(rig, cfg)
    return _WEIGHTS[key]


def _blend_cpu(src: torch.Tensor, M: torch.Tensor, S: int, out_px: int) -> tuple[torch.Tensor, torch.Tensor]:
    """OpenCV path, one location at a time (keeps memory at a few work images).

    ``src``: (B, V, 3, H, W) channels (w I, w, keep); ``M``: (B, V, 3, 3) view -> work pixel.
    Returns top-down images and coverage (B, out_px, out_px).
    """
    arr = src.detach().float().permute(0, 1, 3, 4, 2).contiguous().numpy()  # (B, V, H, W, 3)
    Mn = M.double().numpy()
    tops, covs = zip(
        *(ground.blend_views(arr[b], Mn[b], S, out_px) for b in range(arr.shape[0])), strict=True
    )
    return torch.from_numpy(np.stack(tops)), torch.from_numpy(np.stack(covs))


def _blend_torch(
    src: torch.Tensor, M: torch.Tensor, S: int, out_px: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """kornia path for CUDA and other devices; same inputs and outputs as :func:`_blend_cpu`."""
    from kornia.geometry.transform import warp_perspective

    B, V, C, H, W = src.shape
    warped = warp_perspective(
        src.reshape(B * V, C, H, W),
        M.reshape(B * V, 3, 3).to(src),
        (S, S),
        mode="bilinear",
        padding_mode="zeros",
        align_corners=True,
    ).reshape(B, V, C, S, S)
    num = warped[:, :, 0].sum(1)
    den = warped[:, :, 1].sum(1)
    cov = warped[:, :, 2].amax(1).clamp(0.0, 1.0)
    top = torch.where(den > 1e-6, num / den.clamp_min(1e-6), torch.zeros_like(num)) * cov
    return _resize(top, out_px), _resize(cov, out_px)


def _resize(img: torch.Tensor, out_px: int) -> torch.Tensor:
    """(B, S, S) -> (B, out_px, out_px) by area averaging (antialiased downsampling)."""
    if img.shape[-1] == out_px:
        return img
    mode = "area" if out_px < img.shape[-1] else "bilinear"
    kw = {} if mode == "area" else {"align_corners": False}
    return F.interpolate(img[:, None], size=(out_px, out_px), mode=mode, **kw)[:, 0]


def _headings(heading_rad: torch.Tensor | float | None, B: int) -> torch.Tensor:
    if heading_rad is None:
        return torch.zeros(B, dtype=torch.float64)
    h = torch.as_tensor(heading_rad, dtype=torch.float64).reshape(-1).cpu()
    if h.numel() == 1:
        h = h.expand(B)
    if h.numel() != B or not bool(torch.isfinite(h).all()):
        raise InputError(f"heading_rad must be a finite float or ({B},) tensor, got shape {tuple(h.shape)}")
    return h.contiguous()
