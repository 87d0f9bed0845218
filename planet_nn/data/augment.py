"""Photometric augmentation with kornia: brightness, contrast, gamma, blur, noise.

Geometry: the rover's heading is known and the maps are north up, so rotating or flipping one
side alone would teach the network an invariance it must not have. ``paired_dihedral``
instead turns *both* sides of a v0 pair by the same one of the 8 rotations / mirrorings of
the square: the pair stays a true pair, and the light in it now comes from another
azimuth, so a model trained under suns from the east also sees them from the west (the
rover rig's 4 views are symmetric under quarter turns). ``paired_crop`` cuts the same random
square from both sides (a small shift and zoom of a true pair), against memorising the few
query images of a small dataset. ``paired_mirror_deg`` mirrors both sides, half the time,
across the line to that sun azimuth (``base/sun_mirror.py``): unlike ``paired_dihedral``
the light stays where it was, so the pair is one more of the same sun. Every parameter is
drawn from a ``torch.Generator`` the caller seeds (the dataset seeds one per sample from
``(seed, epoch, index, side)``), so an augmented sample is the same bytes in any worker.
Pixels that are exactly 0 (the unseen square of a top-down image, the black sky of a view)
stay 0: they carry "not imaged", not brightness.
"""

from __future__ import annotations

import kornia
import torch

from planet_nn.data.augment_config import AugmentConfig


def _uniform(g: torch.Generator, lo: float, hi: float) -> float:
    return lo + (hi - lo) * float(torch.rand((), generator=g))


def photometric(image: torch.Tensor, cfg: AugmentConfig, g: torch.Generator) -> torch.Tensor:
    """Augment one image (C, H, W) float in [0, 1]; all C channels share the parameters."""
    black = image == 0
    x = image[None]  # (1, C, H, W)
    x = kornia.enhance.adjust_contrast(x, _uniform(g, 1 - cfg.contrast, 1 + cfg.contrast))
    x = kornia.enhance.adjust_brightness(x, _uniform(g, -cfg.brightness, cfg.brightness))
    x = kornia.enhance.adjust_gamma(x.clamp(0, 1), _uniform(g, 1 - cfg.gamma, 1 + cfg.gamma))
    if float(torch.rand((), generator=g)) < cfg.blur_probability:
        sigma = _uniform(g, 0.3, cfg.blur_sigma_px)
        k = 2 * int(3 * sigma) + 1
        x = kornia.filters.gaussian_blur2d(x, (k, k), (sigma, sigma), border_type="reflect")
    std = _uniform(g, 0.0, cfg.noise_std)
    if std > 0:
        x = x + std * torch.randn(x.shape, generator=g)
    out = x[0].clamp(0, 1)
    return out.masked_fill(black, 0.0)


def dihedral(image: torch.Tensor, k: int) -> torch.Tensor:
    """(C, H, W) square image under the ``k``-th (0-7) element of the square's symmetry group:
    ``k % 4`` quarter turns counter-clockwise, then a left-right mirror when ``k >= 4``."""
    out = torch.rot90(image, k % 4, dims=(-2, -1))
    return out.flip(-1) if k >= 4 else out


def draw_dihedral(g: torch.Generator) -> int:
    """One of the 8 symmetries, uniformly."""
    return int(torch.randint(0, 8, (), generator=g))
