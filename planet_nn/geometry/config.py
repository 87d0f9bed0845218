"""Config dataclass of the reprojection of rover views onto the ground (thesis 4.3.1.2)."""

from __future__ import annotations

import dataclasses

from planet_nn.config import require


@dataclasses.dataclass
class ReprojectConfig:
    """Views -> top-down pseudo-aerial image on the local ground plane (thesis 4.3.1.2)."""

    square_m: float = 50.0  # side of the square around the rover, metres
    work_res_m: float = 0.05  # pixel size of the full-resolution top-down image, metres (1000 px)
    max_ahead_m: float = 25.0  # ground farther than this ahead of a camera is cut away, metres
    out_px: int = 224  # side of the output after area resizing (the model input)
    blend_power: float = 8.0  # views weighted by cos(angle off the optical axis)^p: smooth seams

    def __post_init__(self) -> None:
        require(self.square_m > 0, f"reproject.square_m must be positive, got {self.square_m}")
        require(self.work_res_m > 0, f"reproject.work_res_m must be positive, got {self.work_res_m}")
        require(self.max_ahead_m > 0, f"reproject.max_ahead_m must be positive, got {self.max_ahead_m}")
        require(self.out_px >= 8, f"reproject.out_px must be >= 8, got {self.out_px}")
        require(self.blend_power >= 0, f"reproject.blend_power must be >= 0, got {self.blend_power}")

    @property
    def work_px(self) -> int:
        return int(round(self.square_m / self.work_res_m))
