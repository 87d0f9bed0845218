"""The v0 query made on the rover from its camera images and its rig YAML; numpy + cv2 only.

A rover sends one image per view of its rig (in the rig file's order: front, right, rear,
left for ``configs/rig/*.yaml``) and its heading. ``planet-nn localise --map MAP --rig
RIG.yaml --views F R B L [--yaw-deg H]`` reads them, reprojects them onto the ground with
``geometry.ground.GroundProjector`` (north up, the rover at the centre, ``window_m`` wide,
``out_px`` = 224 px like the training data), rounds the result to uint8 like the dataset's
``topdown`` array, writes it as ``OUT/query_topdown.png`` and localises it as ``--query`` would.

The rig YAML is the training side's format (``base/rig_config.py``, every field stated):
``mast_height_m`` and per view ``name``, ``yaw_deg``, ``tilt_deg``, ``hfov_deg``,
``vfov_deg``, ``width_px``, ``height_px``, ``offset_m``, ``distortion``. Each image must be
``width_px`` x ``height_px`` of its view. The weights, masks and undistortion maps of a rig
are built on the first query and cached in the process (``ground.cached_projector``), and
what does not depend on the images at a heading (homographies, blend weights and coverage
on the ground) for the last 4 headings.

Parity with the training side (``geometry.reproject.reproject_to_ground`` on CPU; tests in
``tests/test_runtime_rover_views.py``), in grey levels of 255 on the uint8 224 px image: the
same numpy maths and OpenCV sampler, so without lens distortion every pixel is the same
(bound max 0.5; measured max 0 on rendered views and on ``data/luna_tiny`` views). With
distortion only the undistortion differs (``cv2.remap`` here, kornia's ``grid_sample``
there): bound max 1, mean 0.05; measured 0 (0.0007 before rounding). Against the kornia
sampler the training side uses off CPU: bound max 5.1, mean 0.5; measured max 2, mean 0.22.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.base.pixels import read_grey, to_uint8
from planet_nn.base.rig_config import RigConfig, load_rig_config
from planet_nn.errors import InputError
from planet_nn.fileio import save_image_atomic
from planet_nn.geometry.config import ReprojectConfig
from planet_nn.geometry.ground import cached_projector
from planet_nn.search.sun_rotation import turned_heading_rad

QUERY_FILE = "query_topdown.png"


def check_rover_flags(args: Any) -> None:
    """InputError for a combination of ``localise`` flags that mixes the v0 rover path up."""
    if args.rig is None:
        raise InputError("--yaw-deg is the heading of the views given with --rig RIG.yaml --views ... (v0)")
    if args.views is None:
        raise InputError(f"--rig {args.rig} needs --views: one image per view of the rig, in its order")
    if args.query is not None:
        raise InputError("give either --query (a ready top-down image) or --rig with --views, not both")
    if args.candidates is not None:
        raise InputError(
            "--rig reprojects the views for a v0 model on --map; --candidates is for v1: give one of them"
        )
    if args.map is None:
        raise InputError("--rig with --views localises on an orbital map: give --map MAP.png")


def read_rover_views(paths: Sequence[str | Path], rig: RigConfig, rig_path: str | Path) -> np.ndarray:
    """(V, H, W) float32 in [0, 1]: one grey image per view of the rig, in the rig's order."""
    names = [v.name for v in rig.views]
    if len(paths) != len(names):
        raise InputError(
            f"--views gives {len(paths)} images but the rig {rig_path} has {len(names)} views "
            f"({', '.join(names)}); give one image per view, in that order"
        )
    images = []
    for path, view in zip(paths, rig.views, strict=True):
        img = read_grey(path, f"{view.name} view")
        if img.shape != (view.height_px, view.width_px):
            raise InputError(
                f"the {view.name} view {path} is {img.shape[1]} x {img.shape[0]} px but the rig {rig_path} "
                f"calibrates it at {view.width_px} x {view.height_px} px (width_px x height_px); "
                "send the image as the camera recorded it, or fix the rig"
            )
        images.append(img)
    return np.stack(images)


def reproject_rover_views(
    views: np.ndarray, rig: RigConfig, heading_rad: float, window_m: float, out_px: int = 224
) -> tuple[np.ndarray, dict[str, Any]]:
    """The rig's views (V, H, W) float32 in [0, 1] at a heading -> top-down (out_px, out_px)
    uint8, and ``{"rig_maps_built", "heading_maps_built", "seconds"}``: what was built now."""
    t0 = time.perf_counter()
    projector, rig_built = cached_projector(rig, ReprojectConfig(square_m=float(window_m), out_px=out_px))
    _, heading_built = projector.ground_side(heading_rad)
    top, _ = projector(views, heading_rad)
    seconds = round(time.perf_counter() - t0, 4)
    return to_uint8(top), {
        "rig_maps_built": rig_built,
        "heading_maps_built": heading_built,
        "seconds": seconds,
    }


@dataclasses.dataclass(frozen=True)
class RoverQuery:
    """The rover's checked views, rig and heading; called as ``query(window_m, turn_deg=0) ->
    (image, info)``.

    ``image`` (224, 224) float32 in [0, 1] goes where ``--query``'s image would, turned
    counter-clockwise by ``turn_deg`` (reprojected at the heading ``yaw - turn``: heading
    alignment, ``search/sun_rotation.py``) and saved as ``OUT/query.png``; ``info`` holds the
    inputs and timings for ``localise.json``.
    """

    views: np.ndarray  # (V, H, W) float32 in [0, 1], in the rig's order
    rig: RigConfig
    view_paths: tuple[str, ...]
    rig_path: str
    yaw_deg: float  # the rover's heading, degrees clockwise from north
    out_dir: Path

    def __call__(self, window_m: float, turn_deg: float = 0.0) -> tuple[np.ndarray, dict[str, Any]]:
        heading = turned_heading_rad(math.radians(self.yaw_deg), turn_deg)
        top, timing = reproject_rover_views(self.views, self.rig, heading, window_m)
        query_path = self.out_dir / QUERY_FILE
        save_image_atomic(query_path, top)
        info = {
            "query": str(query_path),
            "views": list(self.view_paths),
            "rig": self.rig_path,
            "yaw_deg": float(self.yaw_deg),
            "reproject_maps_built": timing["rig_maps_built"],
            "reproject_seconds": timing["seconds"],
        }
        return top.astype(np.float32) / 255.0, info


def make_rover_query(
    view_paths: Sequence[str], rig_path: str | Path, yaw_deg: float, out_dir: str | Path
) -> RoverQuery:
    """Check the rig, the images and the heading now (an InputError names what is wrong)."""
    if not math.isfinite(yaw_deg):
        raise InputError(f"--yaw-deg must be a finite heading in degrees clockwise from north, got {yaw_deg}")
    rig = load_rig_config(rig_path)
    views = read_rover_views(view_paths, rig, rig_path)
    return RoverQuery(
        views, rig, tuple(str(p) for p in view_paths), str(rig_path), float(yaw_deg), Path(out_dir)
    )
