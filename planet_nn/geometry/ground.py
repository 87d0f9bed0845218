"""The maths of views -> ground plane (thesis 4.3.1.2) in numpy and OpenCV, never torch.

One implementation shared by the training side (``geometry/reproject.py``, which wraps it
in tensors and adds a kornia sampler for GPUs) and the rover runtime
(``runtime/rover_views.py``, which reads image files):

- :func:`ground_homographies`: top-down work pixel (j, i, 1) -> pinhole view pixel, per view;
- :func:`view_weights`: per view pixel, the blend weight cos(angle off the axis)^p and the
  kept-ground mask (rays meeting the ground within ``max_ahead_m`` of the camera);
- :func:`blend_views`: the OpenCV sampler (``cv2.warpPerspective`` of each view onto the work
  grid, weighted blend, area resize to ``out_px``);
- :func:`undistortion_maps`: ``cv2.remap`` maps from a recorded (distorted) view to its
  pinhole image.

Frames and units as in ``base/camera.py``: world x east, y north, z up, metres; headings and
yaws clockwise from north in radians; camera x right, y down, z forward; pixel centres on
integers. ``cfg`` is a ``geometry.config.ReprojectConfig`` (square_m, work_res_m,
max_ahead_m, blend_power, out_px, work_px).
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from planet_nn.base.rig_config import RigConfig, ViewConfig, pinhole_matrix, tilt_matrix


def world_to_camera(azimuth_rad: np.ndarray, tilt_rad: np.ndarray) -> np.ndarray:
    """World->camera rotations (..., 3, 3) for azimuths clockwise from north and downward tilts.

    The rows are the camera axes in world coordinates (``base/camera.py``).
    """
    psi = np.asarray(azimuth_rad, np.float64)
    th = np.broadcast_to(np.asarray(tilt_rad, np.float64), psi.shape)
    cp, sp, ct, st = np.cos(psi), np.sin(psi), np.cos(th), np.sin(th)
    zero = np.zeros_like(psi)
    rows = [
        np.stack([cp, -sp, zero], -1),
        np.stack([-st * sp, -st * cp, -ct], -1),
        np.stack([ct * sp, ct * cp, -st], -1),
    ]
    return np.stack(rows, -2)


def camera_heights_m(rig: RigConfig) -> np.ndarray:
    """(V,) height of each camera centre above the ground under the rover, metres."""
    return np.array([rig.mast_height_m + v.offset_m[2] for v in rig.views], np.float64)


def camera_centres(rig: RigConfig, heading_rad: np.ndarray) -> np.ndarray:
    """Camera centres (B, V, 3) float64 relative to the ground point under the rover, metres."""
    h = np.asarray(heading_rad, np.float64).reshape(-1, 1)
    off = np.array([v.offset_m for v in rig.views], np.float64)  # (V, 3): right, forward, up
    right, fwd = off[None, :, 0], off[None, :, 1]
    # rover right = (cos h, -sin h), forward = (sin h, cos h)
    x = right * np.cos(h) + fwd * np.sin(h)
    y = -right * np.sin(h) + fwd * np.cos(h)
    z = np.broadcast_to(camera_heights_m(rig)[None, :], x.shape)
    return np.stack([x, y, z], -1)


def ground_homographies(rig: RigConfig, cfg: Any, heading_rad: np.ndarray) -> np.ndarray:
    """(B, V, 3, 3) float64: top-down work pixel (j, i, 1) -> pinhole view pixel (u, v, w).

    ``heading_rad`` (B,): rover heading, clockwise from north. The work grid is ``cfg.work_px``
    square at ``cfg.work_res_m``, north up, the rover at its centre.
    """
    heading = np.asarray(heading_rad, np.float64).reshape(-1)
    yaws = np.array([math.radians(v.yaw_deg) for v in rig.views], np.float64)
    tilts = np.array([math.radians(v.tilt_deg) for v in rig.views], np.float64)
    az = heading[:, None] + yaws[None, :]  # (B, V) optical-axis azimuths
    R = world_to_camera(az, np.broadcast_to(tilts, az.shape))  # (B, V, 3, 3) world -> camera
    C = camera_centres(rig, heading)  # (B, V, 3)
    K = np.stack([pinhole_matrix(v) for v in rig.views])  # (V, 3, 3)
    res, half = cfg.work_res_m, cfg.square_m / 2.0
    # work pixel -> ground metres (east, north) relative to the rover
    A = np.array([[res, 0.0, 0.5 * res - half], [0.0, -res, half - 0.5 * res], [0.0, 0.0, 1.0]], np.float64)
    t = -np.einsum("bvij,bvj->bvi", R, C)  # (B, V, 3): camera coords of the world origin
    plane = np.stack([R[..., :, 0], R[..., :, 1], t], -1)  # (B, V, 3, 3): [r1 r2 t]
    # einsum sums in plain order, as torch's small matmuls do (np.matmul's BLAS may use FMA)
    return np.einsum("bvij,jk->bvik", np.einsum("vij,bvjk->bvik", K, plane), A)


def view_weights(rig: RigConfig, cfg: Any) -> np.ndarray:
    """(V, 2, H, W) float32 per view pixel: blend weight and kept-ground mask.

    A pixel is kept when its ray meets the ground plane no farther than ``cfg.max_ahead_m``
    ahead of the camera (the thesis cropped the rows beyond 25 m); its blend weight is
    cos(horizontal angle off the optical axis)^blend_power, so the quadrant seams are smooth.
    Independent of the heading: the rig turns with the rover.
    """
    out = []
    for view, height in zip(rig.views, camera_heights_m(rig).tolist(), strict=True):
        H, W = view.height_px, view.width_px
        v, u = np.meshgrid(np.arange(H, dtype=np.float64), np.arange(W, dtype=np.float64), indexing="ij")
        uv1 = np.stack([u, v, np.ones_like(u)], -1)  # (H, W, 3)
        d = (uv1 @ np.linalg.inv(pinhole_matrix(view)).T) @ tilt_matrix(math.radians(view.tilt_deg))
        down = d[..., 1]  # level y is down: > 0 meets the ground
        with np.errstate(divide="ignore"):
            ahead = np.where(down > 1e-9, height / np.maximum(down, 1e-9), np.inf)
        keep = (ahead <= cfg.max_ahead_m).astype(np.float64)
        cos_off = 1.0 / np.sqrt(1.0 + d[..., 0] ** 2)  # horizontal angle off the axis
        out.append(np.stack([keep * cos_off**cfg.blend_power, keep]))
    return np.stack(out).astype(np.float32)


def blend_views(
    src: np.ndarray, ground_from_view: np.ndarray, S: int, out_px: int
) -> tuple[np.ndarray, np.ndarray]:
    """The OpenCV sampler: one location's views blended on the ground, north up.

    ``src``: (V, H, W, 3) float32 channels (w I, w, keep) of each view; ``ground_from_view``:
    (V, 3, 3) float64 view pixel -> work pixel. Returns the top-down image and its coverage,
    (out_px, out_px) float32 each (area-resized from the S x S work grid).
    """
    num = np.zeros((S, S), np.float32)
    den = np.zeros((S, S), np.float32)
    cov = np.zeros((S, S), np.float32)
    for v in range(src.shape[0]):
        w = _warp(src[v], ground_from_view[v], S)
        num += w[..., 0]
        den += w[..., 1]
        np.maximum(cov, w[..., 2], out=cov)
    np.clip(cov, 0.0, 1.0, out=cov)
    return blended_top(num, den, cov, out_px), resized(cov, out_px)


def blended_top(num: np.ndarray, den: np.ndarray, cov: np.ndarray, out_px: int) -> np.ndarray:
    """(out_px, out_px) float32 top-down image from the work-grid sums (S, S) of w I and w and
    the coverage in [0, 1]; 0 where no view saw the ground."""
    top = np.where(den > 1e-6, num / np.maximum(den, 1e-6), 0.0).astype(np.float32) * cov
    return resized(top, out_px)


def resized(img: np.ndarray, out_px: int) -> np.ndarray:
    """(S, S) -> (out_px, out_px): area averaging when shrinking, bilinear when growing."""
    if out_px == img.shape[0]:
        return img
    interp = cv2.INTER_AREA if out_px < img.shape[0] else cv2.INTER_LINEAR
    return cv2.resize(img, (out_px, out_px), interpolation=interp)


def _warp(img: np.ndarray, M: np.ndarray, S: int) -> np.ndarray:
    """A view (H, W[, C]) onto the S x S work grid; outside the view = 0."""
    return cv2.warpPerspective(img, M, (S, S), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)


def undistortion_maps(view: ViewConfig) -> tuple[np.ndarray, np.ndarray] | None:
    """``cv2.remap`` maps (H, W) float32 x and y: for each pinhole pixel, where it lies in the
    image recorded through the view's lens; None for a lens without distortion."""
    if view.distortion.is_zero():
        return None
    K = pinhole_matrix(view)
    size = (view.width_px, view.height_px)
    dist = np.array(view.distortion.opencv(), np.float64)
    return cv2.initUndistortRectifyMap(K, dist, None, K, size, cv2.CV_32FC1)


class GroundProjector:
    """The whole reprojection of one rig in numpy + OpenCV (the rover runtime's sampler).

    Built once per (rig, cfg): each view's blend weight and kept-ground mask and its
    undistortion maps. Per heading (the last few kept): the homographies and what does not
    depend on the images, the blend weights and the coverage on the ground. Per query:
    undistort (``cv2.remap``), weight, warp the weighted views, :func:`blended_top`. The
    same maths and OpenCV sampler as the CPU path of ``geometry.reproject``, channel by
    channel (a one-channel warp gives the same floats as that channel of a three-channel
    one; a two-channel one does not); only the undistortion differs (``cv2.remap`` here,
    kornia's ``grid_sample`` there).
    """

    keep_headings = 4

    def __init__(self, rig: RigConfig, cfg: Any) -> None:
        self.rig, self.cfg = rig, cfg
        self.weights = view_weights(rig, cfg)  # (V, 2, H, W) float32
        self.undistort = [undistortion_maps(v) for v in rig.views]
        self._ground: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}

    def ground_side(self, heading_rad: float) -> tuple[tuple[np.ndarray, ...], bool]:
        """((view -> work pixel (V, 3, 3), weight sum (S, S), coverage (S, S), coverage
        (out_px, out_px)), built now) at a heading."""
        key = float(heading_rad)
        if key in self._ground:
            return self._ground[key], False
        S = self.cfg.work_px
        M = np.linalg.inv(ground_homographies(self.rig, self.cfg, np.array([key]))[0])
        den = np.zeros((S, S), np.float32)
        cov = np.zeros((S, S), np.float32)
        for v in range(len(self.rig.views)):
            # one channel at a time: OpenCV's two-channel warp rounds differently
            den += _warp(self.weights[v, 0], M[v], S)
            np.maximum(cov, _warp(self.weights[v, 1], M[v], S), out=cov)
        np.clip(cov, 0.0, 1.0, out=cov)
        if len(self._ground) >= self.keep_headings:
            self._ground.pop(next(iter(self._ground)))
        self._ground[key] = (M, den, cov, resized(cov, self.cfg.out_px))
        return self._ground[key], True

    def __call__(self, views: np.ndarray, heading_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """``views`` (V, H, W) float32 in [0, 1], as the lenses recorded them, in the rig's order;
        ``heading_rad``: the front view's azimuth, clockwise from north. Returns the north-up
        top-down image and its coverage, (out_px, out_px) float32 each."""
        (M, den, cov, cov_out), _ = self.ground_side(heading_rad)
        num = np.zeros_like(den)
        for v, (img, maps) in enumerate(zip(views.astype(np.float32), self.undistort, strict=True)):
            if maps is not None:
                img = cv2.remap(img, *maps, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
            num += _warp(self.weights[v, 0] * img, M[v], self.cfg.work_px)
        return blended_top(num, den, cov, self.cfg.out_px), cov_out


_PROJECTORS: dict[str, GroundProjector] = {}


def cached_projector(rig: RigConfig, cfg: Any) -> tuple[GroundProjector, bool]:
    """The projector of (rig, cfg), built on first use; ``(projector, built_now)``."""
    key = repr((rig, cfg))
    if key in _PROJECTORS:
        return _PROJECTORS[key], False
    if len(_PROJECTORS) >= 8:
        _PROJECTORS.clear()
    _PROJECTORS[key] = GroundProjector(rig, cfg)
    return _PROJECTORS[key], True
