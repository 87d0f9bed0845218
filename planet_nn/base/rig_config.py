"""Config dataclasses of the rover's camera rig: lens distortion, the views and the mast.

Degrees appear only in field names ending ``_deg``; the code converts to radians. Also the
rig's reader (:func:`load_rig_config`) and the two matrices every user of a view needs
(pinhole K, tilt rotation), in numpy so the torch-free runtime shares them with
``base/camera.py``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable

import numpy as np

from planet_nn.config import load_config, read_yaml, require
from planet_nn.errors import ConfigError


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
        names = [v.name for v in self.views]
        require(len(set(names)) == len(names), f"rig view names must be unique, got {names}")
        sizes = {(v.height_px, v.width_px) for v in self.views}
        require(len(sizes) == 1, f"all rig views must have one image size to be stacked, got {sorted(sizes)}")
        for v in self.views:
            require(
                self.mast_height_m + v.offset_m[2] > 0,
                f"view {v.name}: camera centre below the ground (mast_height_m + offset_m[2] <= 0)",
            )


def pinhole_matrix(view: ViewConfig) -> np.ndarray:
    """Pinhole matrix K (3, 3) float64 from the view's field of view and size.

    fx = W / (2 tan(hfov / 2)), fy = H / (2 tan(vfov / 2)), principal point at the image
    centre ((W - 1) / 2, (H - 1) / 2) with pixel centres on integers.
    """
    fx = view.width_px / (2.0 * math.tan(math.radians(view.hfov_deg) / 2.0))
    fy = view.height_px / (2.0 * math.tan(math.radians(view.vfov_deg) / 2.0))
    cx = (view.width_px - 1) / 2.0
    cy = (view.height_px - 1) / 2.0
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], dtype=np.float64)


def tilt_matrix(tilt_rad: float) -> np.ndarray:
    """Rotation (3, 3) float64 from level-camera to tilted-camera coordinates (about camera x)."""
    c, s = math.cos(tilt_rad), math.sin(tilt_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]], dtype=np.float64)


def load_rig_config(path: str | os.PathLike, overrides: Iterable[str] = ()) -> RigConfig:
    """Read a rig YAML in which every field is stated (a calibration must not silently default).

    A missing field, an unknown one, a non-finite number or a value out of range is a
    ConfigError naming it.
    """
    data = read_yaml(path)
    _require_fields(RigConfig, data, str(path), "")
    return load_config(RigConfig, path, overrides)


def _require_fields(cls: type, data: dict, source: str, prefix: str) -> None:
    """Every init field of dataclass ``cls`` must appear in ``data`` (recursively, into views)."""
    for f in dataclasses.fields(cls):
        if f.name not in data:
            raise ConfigError(
                f"{source}: rig field '{prefix}{f.name}' is missing; a rig file must state every "
                f"field (see configs/rig/thesis.yaml)"
            )
    if cls is RigConfig:
        views = data["views"]
        if not isinstance(views, list) or not views:
            raise ConfigError(f"{source}: rig field 'views' must be a non-empty list of cameras")
        for i, v in enumerate(views):
            if not isinstance(v, dict):
                raise ConfigError(f"{source}: views[{i}] must be a mapping of camera fields")
            _require_fields(ViewConfig, v, source, f"views[{i}].")
    if cls is ViewConfig:
        d = data["distortion"]
        if not isinstance(d, dict):
            raise ConfigError(f"{source}: {prefix}distortion must be a mapping of k1, k2, k3, p1, p2")
        _require_fields(DistortionConfig, d, source, f"{prefix}distortion.")
