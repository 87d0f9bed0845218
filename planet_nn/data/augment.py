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

import dataclasses

import kornia
import torch

from planet_nn.config import require


@dataclasses.dataclass
class AugmentConfig:
    """Photometric augmentation of training images (the ``data.augment`` section)."""

    enabled: bool = True  # augment training pairs (validation is never augmented)
    brightness: float = 0.1  # additive brightness shift drawn from [-b, b] (image in [0, 1])
    contrast: float = 0.2  # contrast factor drawn from [1 - c, 1 + c]
    gamma: float = 0.2  # gamma drawn from [1 - g, 1 + g]
    blur_probability: float = 0.3  # chance of a Gaussian blur
    blur_sigma_px: float = 1.0  # blur sigma drawn from [0.3, this], pixels
    noise_std: float = 0.02  # Gaussian noise std drawn from [0, this]
    map_side: bool = True  # also augment the map-side image (independently of the query)
    paired_dihedral: bool = False  # v0: turn/mirror query and map together (8 ways): sun azimuth variety
    paired_crop: float = 1.0  # v0: cut the same random square (side >= this x the image) from both sides
    paired_mirror_deg: float | None = None  # v0: mirror both sides, p = 0.5, across this sun's line (90: N-S)

    def __post_init__(self) -> None:
        require(0 <= self.brightness <= 1, "data.augment.brightness must be in [0, 1]")
        require(0 <= self.contrast < 1, "data.augment.contrast must be in [0, 1)")
        require(0 <= self.gamma < 1, "data.augment.gamma must be in [0, 1)")
        require(0 <= self.blur_probability <= 1, "data.augment.blur_probability must be in [0, 1]")
        require(self.blur_sigma_px >= 0.3, "data.augment.blur_sigma_px must be >= 0.3")
        require(self.noise_std >= 0, "data.augment.noise_std must be >= 0")
        require(0.5 <= self.paired_crop <= 1.0, "data.augment.paired_crop must be in [0.5, 1] (1 = no crop)")
        require(
            self.paired_mirror_deg is None or float(self.paired_mirror_deg) % 90.0 == 0.0,
            "data.augment.paired_mirror_deg must be 0, 90, 180 or 270 (the training sun's azimuth: "
            f"a square mirrors onto itself only across those lines), got {self.paired_mirror_deg}",
        )
        require(
            not (self.paired_dihedral and self.paired_mirror_deg is not None),
            "data.augment.paired_dihedral already mirrors (and turns the light); use one of it and "
            "paired_mirror_deg",
        )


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
