"""Turns of the query and every map window by any angle, not only by quarter turns (numpy
and OpenCV; no torch, so the rover runtime can use it): heading alignment, and exact sun
alignment.

Quarter turns (``search/sun_align.py``) keep the rig's camera square on the image axes and
lose no pixel. Any other turn needs pixels from beyond a square's corners, so neither side is
turned after it was cut:

- a map window is sampled from the map itself, the window's square turned about its centre
  (``cv2.warpAffine``, bilinear, at the map's own resolution), then shrunk to the model input
  as every window is (``grid.model_inputs``);
- the rover's query is reprojected from its views again with the ground square turned by the
  same angle, which is the reprojection at the heading ``yaw - psi``
  (``geometry.ground.GroundProjector``). The views see a square around the rover that turns
  with it, so a turned query shows that square turned, its corners outside it black.

Heading alignment (``query_turns_deg`` with ``heading_align``) turns each query by its rover's
heading modulo 90 deg, so that square lies on the image axes as in every training set (rovers
facing north). Exact sun alignment turns every query by the map's sun azimuth minus the
model's; it is worse than quarter turns for the tiny models (README, "Rovers that do not face
north").

Turning counter-clockwise by ``psi`` moves light from azimuth ``a`` to ``a - psi`` (azimuths
clockwise from north, degrees), as ``np.rot90(w, k)`` does for ``psi = 90 k``; at those angles
both sides equal the quarter turns' (to one grey level of the query, which is reprojected from
the stored uint8 views). Candidate positions and the ranking are untouched.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from planet_nn.base.pixels import to_uint8
from planet_nn.errors import DataError, InputError
from planet_nn.search.config import is_heading_step
from planet_nn.search.grid import CandidateGrid, model_inputs, window_pixels
from planet_nn.search.sun_align import known_azimuths, quarter_turns


def alignment_angle_deg(light_azimuth_deg: float, model_azimuth_deg: float) -> float:
    """The counter-clockwise turn ``psi`` in [-180, 180) degrees that brings light from
    ``light_azimuth_deg`` onto ``model_azimuth_deg`` (degrees clockwise from north)."""
    for name, v in (("map sun azimuth", light_azimuth_deg), ("model sun azimuth", model_azimuth_deg)):
        if not math.isfinite(v):
            raise InputError(f"the {name} must be a finite number of degrees, got {v}")
    return (light_azimuth_deg - model_azimuth_deg + 180.0) % 360.0 - 180.0


def window_turn(centre_ij: tuple[float, float], side_px: int, angle_deg: float) -> np.ndarray:
    """(2, 3) affine map image -> window for ``cv2.warpAffine``: the ``side_px`` square about
    the map pixel ``centre_ij`` (row, column; pixel centres at integers) turned
    counter-clockwise by ``angle_deg``, its centre at the window's ``(side_px - 1) / 2``."""
    ci, cj = centre_ij
    m = cv2.getRotationMatrix2D((float(cj), float(ci)), float(angle_deg), 1.0)
    half = (side_px - 1) / 2.0
    m[:, 2] += (half - cj, half - ci)
    return m


def turned_half_extent(half_px: float, angle_deg: float) -> float:
    """Half the side of the axis-aligned box around a square of half side ``half_px`` turned
    by ``angle_deg``, pixels."""
    a = math.radians(angle_deg)
    return half_px * (abs(math.cos(a)) + abs(math.sin(a)))


def turned_crops(image: np.ndarray, grid: CandidateGrid, indices: np.ndarray, angle_deg: float) -> np.ndarray:
    """(k, n, n) windows of a (H, W) map at candidates ``indices``, each turned
    counter-clockwise by ``angle_deg`` about its centre, at the map's resolution.

    The centres are those of ``grid.crop_windows`` (its rounded top-left corner plus half a
    side), so angle 0 gives its crops exactly. Where a turned square reaches beyond the map
    the map is mirrored at its edge (``cv2.BORDER_REFLECT_101``); :func:`windows_beyond_map`
    counts such windows.
    """
    if image.shape[:2] != (grid.geo.height_px, grid.geo.width_px):
        raise InputError(
            f"map image is {image.shape[:2]} but its georeference says "
            f"{(grid.geo.height_px, grid.geo.width_px)}; use the map's own sidecar"
        )
    i0, j0, n = window_pixels(grid)
    half = (n - 1) / 2.0
    out = np.empty((len(indices), n, n), image.dtype)
    for k, c in enumerate(np.asarray(indices, np.int64)):
        m = window_turn((i0[c] + half, j0[c] + half), n, angle_deg)
        out[k] = cv2.warpAffine(image, m, (n, n), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    return out


def turned_raster_crops(
    raster: Any, grid: CandidateGrid, indices: np.ndarray, angle_deg: float
) -> tuple[np.ndarray, np.ndarray]:
    """(k, n, n) float32 windows of a map read by tiles (``base.georaster.GeoRaster``) at
    candidates ``indices``, each turned counter-clockwise by ``angle_deg`` about the centre
    ``turned_crops`` uses, and their (k,) no-data fractions.

    Each window reads the box its turned square reaches (clipped to the raster); what lies
    beyond the raster or is no-data reads as 0 and counts as no-data, as a window at the edge
    of such a map does unturned."""
    i0, j0, n = window_pixels(grid)
    half = (n - 1) / 2.0
    reach = int(math.ceil(turned_half_extent(half, angle_deg))) + 2  # a margin for the sampler
    height, width = raster.shape
    crops = np.empty((len(indices), n, n), np.float32)
    nodata = np.empty(len(indices), np.float64)
    for k, c in enumerate(np.asarray(indices, np.int64)):
        ci, cj = i0[c] + half, j0[c] + half
        r0, c0 = int(math.floor(ci)) - reach, int(math.floor(cj)) - reach
        side = 2 * reach + 2
        box = np.zeros((side, side), np.float32)
        valid = np.zeros((side, side), np.float32)
        rr0, cc0 = max(r0, 0), max(c0, 0)
        rr1, cc1 = min(r0 + side, height), min(c0 + side, width)
        if rr1 > rr0 and cc1 > cc0:
            pixels, ok = raster.read(rr0, cc0, rr1 - rr0, cc1 - cc0)
            box[rr0 - r0 : rr1 - r0, cc0 - c0 : cc1 - c0] = pixels
            valid[rr0 - r0 : rr1 - r0, cc0 - c0 : cc1 - c0] = ok
        m = window_turn((ci - r0, cj - c0), n, angle_deg)
        crops[k] = cv2.warpAffine(box, m, (n, n), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        seen = cv2.warpAffine(valid, m, (n, n), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
        nodata[k] = 1.0 - float(seen.mean())
    return crops, nodata


def turned_orbital_windows(
    image: np.ndarray, grid: CandidateGrid, size_hw: tuple[int, int], angle_deg: float
) -> Callable[[np.ndarray], np.ndarray]:
    """A candidate source as ``grid.orbital_windows``, every window turned by ``angle_deg``:
    indices (k,) -> (k, 1, H, W) float32 model inputs."""

    def candidates(indices: np.ndarray) -> np.ndarray:
        return model_inputs(turned_crops(image, grid, indices, angle_deg), size_hw)

    return candidates


def exact_turn(
    scorer: Any, map_azimuth_deg: float | None, model_azimuth_deg: float | None, what: str
) -> dict[str, Any]:
    """The record of an exact sun turn (``sun_align_rotation: exact``): both sides turned by
    ``angle_deg`` counter-clockwise, so the map's light comes from the model's azimuth."""
    map_az, model_az = known_azimuths(scorer, map_azimuth_deg, model_azimuth_deg, what)
    return {
        "rotation": "exact",
        "map_sun_azimuth_deg": map_az,
        "model_sun_azimuth_deg": model_az,
        "angle_deg": alignment_angle_deg(map_az, model_az),
        "seen_sun_azimuth_deg": model_az % 360.0,
    }


def windows_beyond_map(grid: CandidateGrid, angle_deg: float) -> int:
    """How many of the grid's windows, turned by ``angle_deg``, need pixels beyond the map."""
    i0, j0, n = window_pixels(grid)
    half = (n - 1) / 2.0
    reach = turned_half_extent(half, angle_deg)
    ci, cj = i0 + half, j0 + half
    h, w = grid.geo.height_px, grid.geo.width_px
    outside = (ci - reach < -0.5) | (cj - reach < -0.5) | (ci + reach > h - 0.5) | (cj + reach > w - 0.5)
    return int(outside.sum())


def turned_heading_rad(yaw_rad: float, angle_deg: float) -> float:
    """The heading at which the north-up reprojection of the rover's views is the reprojection
    at ``yaw_rad`` turned counter-clockwise by ``angle_deg``: ``yaw - psi``."""
    return float(yaw_rad) - math.radians(angle_deg)


def dataset_projector(root: str | Path) -> Any:
    """The ``GroundProjector`` that made a dataset's top-down queries: its ``rig.yaml`` and the
    reprojection settings of its ``config.yaml``."""
    from planet_nn.base.rig_config import load_rig_config
    from planet_nn.config import load_config
    from planet_nn.data.config import DataConfig
    from planet_nn.data.render_api import resolve_render_settings
    from planet_nn.geometry.ground import GroundProjector

    root = Path(root)
    for name in ("config.yaml", "rig.yaml"):
        if not (root / name).is_file():
            raise DataError(f"{root / name} is missing: a turned query is reprojected from the views with it")
    settings = resolve_render_settings(load_config(DataConfig, root / "config.yaml"))
    return GroundProjector(load_rig_config(root / "rig.yaml"), settings.reproject)


def fold_to_axes_deg(angle_deg: Any) -> Any:
    """``angle_deg`` modulo 90 deg, in [-45, 45): the same camera layout seen from the image
    axes (a quarter turn maps the rig's square onto itself)."""
    return (angle_deg + 45.0) % 90.0 - 45.0


def camera_axis_turn_deg(yaw_rad: np.ndarray) -> np.ndarray:
    """(L,) the turn in [-45, 45) deg that brings a rover's cameras onto the image axes.

    The rig's four views at 90 deg from each other see a square around the rover, its seams on
    the diagonals; reprojected north up at heading ``yaw`` that square is turned by ``yaw``.
    Turning the query (and its windows) by ``yaw`` modulo 90 deg lays it as a rover facing north
    (or east, south, west: the same pattern) saw it, which is all a tiny training set shows."""
    return fold_to_axes_deg(np.degrees(np.asarray(yaw_rad, np.float64)))


def check_heading_step(step_deg: float, name: str = "heading_step_deg") -> float:
    """``step_deg`` as a float when it is a heading bin (``search.config.is_heading_step``: 0
    or a divisor of 90 deg); an InputError naming ``name`` otherwise."""
    if not is_heading_step(step_deg):
        raise InputError(f"{name} must be 0 or divide 90 deg (e.g. 5, 10, 15), got {step_deg:g}")
    return float(step_deg)


def binned_axis_turn_deg(yaw_rad: np.ndarray, step_deg: float) -> np.ndarray:
    """(L,) ``camera_axis_turn_deg`` rounded to a multiple of ``step_deg`` and folded back
    into [-45, 45) (0: not rounded): one of the ``heading_bins_deg``.

    A map index is built per turn: with bins of ``step_deg`` a map needs ``90 / step_deg`` of
    them whatever the headings, at the price of cameras up to ``step_deg / 2`` off the image
    axes (README "Rovers that do not face north" measures what that costs)."""
    turn = camera_axis_turn_deg(yaw_rad)
    step = check_heading_step(step_deg)
    return turn if step == 0.0 else fold_to_axes_deg(np.round(turn / step) * step)


def heading_bins_deg(step_deg: float) -> np.ndarray:
    """The ``90 / step_deg`` turns ``binned_axis_turn_deg`` can give, ascending in [-45, 45)."""
    step = check_heading_step(step_deg)
    if step == 0.0:
        raise InputError("heading bins need a step that divides 90 deg, not 0")
    return np.unique(fold_to_axes_deg(np.arange(round(90.0 / step)) * step))


def measured_with_heading_alignment(card: dict) -> bool:
    """Whether one of the model card's held-out evaluations was measured with heading alignment
    (``planet-nn card --section heading`` of an evaluation with ``heading_align=true``): what
    ``localise --heading-align auto`` then does for that model. Not every model gains from it:
    one trained on rovers at any heading needs no turn, and the turn moves the light."""
    return any(isinstance(v, dict) and v.get("heading_align") is True for v in card.values())


def query_turns_deg(
    yaw_rad: np.ndarray,
    heading_align: bool,
    rotation: str,
    map_azimuth_deg: float | None,
    model_azimuth_deg: float | None,
    heading_step_deg: float = 0.0,
) -> np.ndarray:
    """(L,) the counter-clockwise turn of each location's query and of the windows it is scored
    against, degrees.

    ``rotation`` "quarter" / "exact" is the sun alignment's (azimuths known), "none" without;
    with ``heading_align`` the turn is the camera-axis turn (rounded to ``heading_step_deg``
    when that is not 0: ``binned_axis_turn_deg``) plus, with a quarter sun alignment, the
    quarter turns that bring the light so turned nearest the model's.
    """
    n = len(yaw_rad)
    if rotation == "exact":
        if heading_align:
            raise InputError(
                "heading_align turns by the rover's heading; it cannot go with sun_align_rotation: exact"
            )
        return np.full(n, alignment_angle_deg(map_azimuth_deg, model_azimuth_deg))
    base = binned_axis_turn_deg(yaw_rad, heading_step_deg) if heading_align else np.zeros(n)
    if rotation == "quarter":
        k = np.array([quarter_turns(map_azimuth_deg - b, model_azimuth_deg) for b in base])
        return base + 90.0 * k
    return base


@dataclasses.dataclass(frozen=True)
class TurnedZone:
    """What a v0 model is shown of a zone whose queries are turned: each location's query
    reprojected from its views with the turned heading, and map windows resampled turned."""

    zone: Any  # data.zone_arrays.ZoneArrays
    turns_deg: np.ndarray  # (L,) each location's turn, degrees counter-clockwise
    projector: Any  # geometry.ground.GroundProjector of the zone's dataset

    def query(self, q: int) -> np.ndarray:
        """(S, S) uint8 top-down query of location row ``q``, turned by its turn."""
        views = self.zone.views[q].astype(np.float32) / 255.0
        top, _ = self.projector(views, turned_heading_rad(self.zone.yaw_rad[q], self.turns_deg[q]))
        return to_uint8(top)  # rounded as the dataset's

    def windows(
        self, grid: CandidateGrid, size_px: int, turn_deg: float
    ) -> Callable[[np.ndarray], np.ndarray]:
        """Candidate source: indices (k,) -> (k, 1, size_px, size_px) float32 windows turned by
        ``turn_deg``."""
        return turned_orbital_windows(self.zone.orbital_map, grid, (size_px, size_px), turn_deg)

    def groups(self, rows: np.ndarray) -> dict[float, np.ndarray]:
        """The positions in ``rows`` (zone rows) of the queries of each distinct turn."""
        turns = np.round(self.turns_deg[np.asarray(rows)], 6)
        return {float(t): np.flatnonzero(turns == t) for t in np.unique(turns)}
