"""Rover cameras: pinhole intrinsics from field of view, Brown-Conrady distortion, mast poses.

Conventions
-----------
- World axes: x east, y north, z up (docs/design.md). Rover heading and camera yaw are measured
  clockwise from north, so a heading psi looks along (sin psi, cos psi, 0).
- Camera axes (OpenCV): x right, y down, z forward (the optical axis).
- Pixel coordinates (u, v) = (column, row) with pixel centres on integers, so the image spans
  [-0.5, W - 0.5]; the principal point of a centred lens is ((W - 1) / 2, (H - 1) / 2).
- A camera of azimuth psi (heading + view yaw) tilted down by theta has the world->camera
  rotation whose rows are the camera axes in world coordinates::

      x_c = ( cos psi,            -sin psi,            0      )
      y_c = (-sin theta sin psi,  -sin theta cos psi,  -cos theta)
      z_c = ( cos theta sin psi,   cos theta cos psi,  -sin theta)

  and a world point X maps to camera coordinates R (X - C), C the camera centre.
- Intrinsics: fx = W / (2 tan(hfov / 2)), fy = H / (2 tan(vfov / 2)). The thesis camera
  (90 x 50.6 deg at 16:9) has slightly non-square pixels; K carries fx and fy separately.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable

import torch
import torch.nn.functional as F

from planet_nn.base.rig_config import (
    DistortionConfig,
    RigConfig,
    ViewConfig,
    load_rig_config,
    pinhole_matrix,
    tilt_matrix,
)


def intrinsics(view: ViewConfig) -> torch.Tensor:
    """Pinhole matrix K (3, 3) float64 of a view from its field of view and size."""
    return torch.from_numpy(pinhole_matrix(view))


def world_to_camera(azimuth_rad: torch.Tensor, tilt_rad: torch.Tensor | float) -> torch.Tensor:
    """World->camera rotations (..., 3, 3) for azimuths clockwise from north and downward tilts."""
    psi = torch.as_tensor(azimuth_rad, dtype=torch.float64)
    th = torch.as_tensor(tilt_rad, dtype=torch.float64, device=psi.device).expand_as(psi)
    cp, sp, ct, st = torch.cos(psi), torch.sin(psi), torch.cos(th), torch.sin(th)
    zero = torch.zeros_like(psi)
    rows = [
        torch.stack([cp, -sp, zero], -1),
        torch.stack([-st * sp, -st * cp, -ct], -1),
        torch.stack([ct * sp, ct * cp, -st], -1),
    ]
    return torch.stack(rows, -2)


def tilt_rotation(tilt_rad: float) -> torch.Tensor:
    """Rotation (3, 3) float64 from level-camera to tilted-camera coordinates (about camera x)."""
    return torch.from_numpy(tilt_matrix(tilt_rad))


def distortion_vector(d: DistortionConfig) -> torch.Tensor:
    """The five coefficients in OpenCV/kornia order (k1, k2, p1, p2, k3), float64."""
    return torch.tensor(d.opencv(), dtype=torch.float64)


def pixel_grid(height_px: int, width_px: int, dtype=torch.float64) -> torch.Tensor:
    """Pixel centre coordinates (H, W, 2) as (u, v) = (column, row)."""
    v, u = torch.meshgrid(
        torch.arange(height_px, dtype=dtype), torch.arange(width_px, dtype=dtype), indexing="ij"
    )
    return torch.stack([u, v], -1)


def _to_grid(points_uv: torch.Tensor, height_px: int, width_px: int) -> torch.Tensor:
    """Pixel coordinates (..., 2) -> grid_sample coordinates for align_corners=True."""
    scale = torch.tensor([2.0 / (width_px - 1), 2.0 / (height_px - 1)], dtype=points_uv.dtype)
    return points_uv * scale.to(points_uv.device) - 1.0


def distortion_grids(
    K: torch.Tensor, dist: torch.Tensor, height_px: int, width_px: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Sampling grids (N, H, W, 2) for ``grid_sample(align_corners=True)``, with kornia.

    ``dist``: (5,) or (N, 5) coefficients (k1, k2, p1, p2, k3).
    Returns ``(to_distorted, to_pinhole)``: ``to_distorted`` samples a pinhole image to make
    the distorted image (for each distorted pixel, where its ray lands in the pinhole image);
    ``to_pinhole`` samples a distorted image to make the pinhole one.
    """
    from kornia.geometry.calibration import distort_points, undistort_points

    dist = dist.to(torch.float64).reshape(-1, 5)
    n = dist.shape[0]
    pts = pixel_grid(height_px, width_px).reshape(1, -1, 2).expand(n, -1, -1)
    Kb = K.to(torch.float64).expand(n, 3, 3)
    pinhole_of_distorted = undistort_points(pts, Kb, dist, num_iters=20)
    distorted_of_pinhole = distort_points(pts, Kb, dist)
    shape = (n, height_px, width_px, 2)
    return (
        _to_grid(pinhole_of_distorted, height_px, width_px).reshape(shape).float(),
        _to_grid(distorted_of_pinhole, height_px, width_px).reshape(shape).float(),
    )


def resample(images: torch.Tensor, grid: torch.Tensor, mode: str = "bilinear") -> torch.Tensor:
    """``grid_sample`` of (N, C, H, W) images on (N or 1, H, W, 2) grids; outside = 0."""
    grid = grid.to(images.device, images.dtype).expand(images.shape[0], -1, -1, -1)
    return F.grid_sample(images, grid, mode=mode, padding_mode="zeros", align_corners=True)


@dataclasses.dataclass
class Camera:
    """One calibrated view of the rig."""

    cfg: ViewConfig

    def __post_init__(self) -> None:
        self._grids: tuple[torch.Tensor, torch.Tensor] | None = None

    @property
    def name(self) -> str:
        return self.cfg.name

    @property
    def K(self) -> torch.Tensor:
        """Intrinsics (3, 3) float64."""
        return intrinsics(self.cfg)

    @property
    def yaw_rad(self) -> float:
        return math.radians(self.cfg.yaw_deg)

    @property
    def tilt_rad(self) -> float:
        return math.radians(self.cfg.tilt_deg)

    @property
    def size(self) -> tuple[int, int]:
        """(height_px, width_px)."""
        return self.cfg.height_px, self.cfg.width_px

    @property
    def distorted(self) -> bool:
        return not self.cfg.distortion.is_zero()

    def _distortion_grids(self) -> tuple[torch.Tensor, torch.Tensor]:
        if self._grids is None:
            self._grids = distortion_grids(self.K, distortion_vector(self.cfg.distortion), *self.size)
        return self._grids

    def distort_images(self, images: torch.Tensor, mode: str = "bilinear") -> torch.Tensor:
        """Pinhole renders (N, C, H, W) -> what this lens records (identity without distortion)."""
        if not self.distorted:
            return images
        return resample(images, self._distortion_grids()[0], mode)

    def undistort_images(self, images: torch.Tensor, mode: str = "bilinear") -> torch.Tensor:
        """Images recorded through this lens (N, C, H, W) -> pinhole images (identity without)."""
        if not self.distorted:
            return images
        return resample(images, self._distortion_grids()[1], mode)


@dataclasses.dataclass
class Rig:
    """The cameras on the rover's mast; view ``k`` of every output is ``cameras[k]``."""

    cfg: RigConfig

    def __post_init__(self) -> None:
        self.cameras = [Camera(v) for v in self.cfg.views]

    def __len__(self) -> int:
        return len(self.cameras)

    @property
    def size(self) -> tuple[int, int]:
        """(height_px, width_px), common to all views."""
        return self.cameras[0].size

    @property
    def mast_height_m(self) -> float:
        return self.cfg.mast_height_m

    def azimuths(self, heading_rad: torch.Tensor) -> torch.Tensor:
        """Optical-axis azimuths (B, V) clockwise from north for rover headings (B,)."""
        yaws = torch.tensor([c.yaw_rad for c in self.cameras], dtype=torch.float64, device=heading_rad.device)
        return heading_rad.to(torch.float64)[:, None] + yaws[None, :]

    def rotations(self, heading_rad: torch.Tensor) -> torch.Tensor:
        """World->camera rotations (B, V, 3, 3) float64 of every view for rover headings (B,)."""
        tilts = torch.tensor(
            [c.tilt_rad for c in self.cameras], dtype=torch.float64, device=heading_rad.device
        )
        az = self.azimuths(heading_rad)
        return world_to_camera(az, tilts.expand_as(az))

    def centres(self, heading_rad: torch.Tensor) -> torch.Tensor:
        """Camera centres (B, V, 3) float64 relative to the ground point under the rover, metres."""
        h = heading_rad.to(torch.float64)[:, None]
        off = torch.tensor([c.cfg.offset_m for c in self.cameras], dtype=torch.float64, device=h.device)
        right, fwd, up = off[None, :, 0], off[None, :, 1], off[None, :, 2]
        # rover right = (cos h, -sin h), forward = (sin h, cos h)
        x = right * torch.cos(h) + fwd * torch.sin(h)
        y = -right * torch.sin(h) + fwd * torch.cos(h)
        z = self.cfg.mast_height_m + up + 0 * h
        return torch.stack([x, y, z], -1)

    def intrinsics(self) -> torch.Tensor:
        """K of every view (V, 3, 3) float64."""
        return torch.stack([c.K for c in self.cameras])


def load_rig(path: str | os.PathLike, overrides: Iterable[str] = ()) -> Rig:
    """Load a rig YAML in which every field is stated (``base.rig_config.load_rig_config``)."""
    return Rig(load_rig_config(path, overrides))
