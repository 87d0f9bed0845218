"""Config dataclasses of the rover's camera rig: lens distortion, the views and the mast.

Degrees appear only in field names ending ``_deg``; the code converts to radians.
"""

from __future__ import annotations

import dataclasses

from planet_nn.config import require


@dataclasses.dataclass
class DistortionConfig:
    """Brown-Conrady lens distortion on normalised image coordinates (OpenCV's model)."""

    k1: float = 0.0  # radial coefficient of r^2
    k2: float = 0.0  # radial coefficient of r^4
    k3: float = 0.0  # radial coefficient of r^6
    p1: float = 0.0  # tangential (decentring) coefficient 1
    p2: float = 0.0  # tangential (decentring) coefficient 2

    def is_zero(self) -> bool:
        return not any((self.k1, self.k2, self.k3, self.p1, self.p2))

    def opencv(self) -> tuple[float, float, float, float, float]:
        """The coefficients in OpenCV's order (k1, k2, p1, p2, k3)."""
        return (self.k1, self.k2, self.p1, self.p2, self.k3)


@dataclasses.dataclass
class ViewConfig:
    """One camera of the rig: pinhole intrinsics, distortion and pose on the mast."""

    name: str = "front"  # label of the view (front, right, rear, left)
    yaw_deg: float = 0.0  # optical axis azimuth, degrees clockwise from the rover's heading
    tilt_deg: float = 15.0  # optical axis below the horizontal, degrees (down positive)
    hfov_deg: float = 90.0  # horizontal field of view, degrees, in (0, 170)
    vfov_deg: float = 50.6  # vertical field of view, degrees, in (0, 170)
    width_px: int = 256  # image columns
    height_px: int = 144  # image rows
    offset_m: tuple[float, float, float] = (
        0.0,
        0.0,
        0.0,
    )  # camera centre from the mast head, rover frame (right, forward, up), metres
    distortion: DistortionConfig = dataclasses.field(default_factory=DistortionConfig)  # lens distortion

    def __post_init__(self) -> None:
        require(
            0 < self.hfov_deg < 170, f"view {self.name}: hfov_deg must be in (0, 170), got {self.hfov_deg}"
        )
        require(
            0 < self.vfov_deg < 170, f"view {self.name}: vfov_deg must be in (0, 170), got {self.vfov_deg}"
        )
        require(
            self.width_px >= 2 and self.height_px >= 2, f"view {self.name}: image must be at least 2x2 px"
        )
        lowest_deg = self.tilt_deg + self.vfov_deg / 2
        require(
            lowest_deg > 0.5,
            f"view {self.name}: tilt_deg={self.tilt_deg} with vfov_deg={self.vfov_deg} sees no ground "
            f"(the lowest ray is {lowest_deg:.1f} deg below the horizon); tilt the camera down",
        )
        require(
            abs(self.tilt_deg) + self.vfov_deg / 2 < 85.0,
            f"view {self.name}: |tilt_deg| + vfov_deg/2 must stay below 85 deg (the renderer cannot "
            f"look straight down or up), got {abs(self.tilt_deg) + self.vfov_deg / 2:.1f}",
        )


def _default_views() -> list[ViewConfig]:
    return [
        ViewConfig(name=n, yaw_deg=y)
        for n, y in (("front", 0.0), ("right", 90.0), ("rear", 180.0), ("left", 270.0))
    ]


@dataclasses.dataclass
class RigConfig:
    """The rover's camera rig: a mast and the views on it (thesis: 4 views 90 deg apart)."""

    mast_height_m: float = 2.0  # height of the mast head above the ground under the rover, metres
    views: list[ViewConfig] = dataclasses.field(
        default_factory=_default_views
    )  # the cameras, in output order

    def __post_init__(self) -> None:
        require(self.mast_height_m > 0, f"rig.mast_height_m must be positive, got {self.mast_height_m}")
        require(len(self.views) >= 1, "rig.views must hold at least one camera")
        sizes = {(v.height_px, v.width_px) for v in self.views}
        require(len(sizes) == 1, f"all rig views must have one image size to be stacked, got {sorted(sizes)}")
        for v in self.views:
            require(
                self.mast_height_m + v.offset_m[2] > 0,
                f"view {v.name}: camera centre below the ground (mast_height_m + offset_m[2] <= 0)",
            )
