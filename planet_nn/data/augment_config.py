"""The ``data.augment`` section of a run config (no torch: a config loads before torch is
imported); what each key does is in :mod:`planet_nn.data.augment`."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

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
    # v0: turn both sides (and the mined negative) by one angle drawn from [-a, a] deg per pair,
    # about their centres (base/image_turn.py): the light turns with them, so a stays small
    paired_rotation_deg: float = 0.0

    # added after configs were saved: left out of the saved config while at their default
    LATER_DEFAULTS: ClassVar[dict[str, Any]] = {"paired_rotation_deg": 0.0}

    def __post_init__(self) -> None:
        require(0 <= self.brightness <= 1, "data.augment.brightness must be in [0, 1]")
        require(0 <= self.contrast < 1, "data.augment.contrast must be in [0, 1)")
        require(0 <= self.gamma < 1, "data.augment.gamma must be in [0, 1)")
        require(0 <= self.blur_probability <= 1, "data.augment.blur_probability must be in [0, 1]")
        require(self.blur_sigma_px >= 0.3, "data.augment.blur_sigma_px must be >= 0.3")
        require(self.noise_std >= 0, "data.augment.noise_std must be >= 0")
        require(
            0.0 <= self.paired_rotation_deg <= 45.0,
            f"data.augment.paired_rotation_deg must be in [0, 45] (0 = off), got {self.paired_rotation_deg}",
        )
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
