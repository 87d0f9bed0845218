"""Mirroring a north-up image across its sun's line: the shading stays lit from where it was.

A v0 model matches shading, so a mirror of a (query, map) pair is a true pair of the same
light only when the mirror line runs along the sun's azimuth. With azimuths clockwise from
north, flipping rows (north <-> south) takes light from azimuth ``a`` to ``180 - a`` and keeps
a sun from the east (90) or the west (270) where it is; flipping columns (east <-> west)
takes ``a`` to ``360 - a`` and keeps a sun from the north (0) or the south (180). Any other
line would turn the square by a non-quarter angle, so only these four azimuths are mirrored.

Used twice: training's ``paired_mirror_deg`` augmentation (``data/augment.py``), and the search's
test-time mirror (``search/mirrored.py``), which scores a window and its mirror and averages.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planet_nn.errors import InputError

# How far a model's sun may stand from the mirror line it is mirrored across: the mirror moves
# that sun by twice as much (a two-sun family's circular mean, 86.3 deg, moves to 93.7).
LINE_TOLERANCE_DEG = 15.0


def mirror_axis(sun_azimuth_deg: float) -> int:
    """The image axis (-2: rows, -1: columns) whose flip keeps light from ``sun_azimuth_deg``
    (degrees clockwise from north; 0, 90, 180 or 270 up to 1e-6) where it is."""
    return -2 if nearest_mirror_line(sun_azimuth_deg, tolerance_deg=1e-6) in (90.0, 270.0) else -1


def nearest_mirror_line(sun_azimuth_deg: float, tolerance_deg: float = LINE_TOLERANCE_DEG) -> float:
    """The mirror line (0, 90, 180 or 270 deg) nearest to ``sun_azimuth_deg``; an InputError
    when it lies more than ``tolerance_deg`` away (the mirror would move that sun too far)."""
    if not math.isfinite(sun_azimuth_deg):
        raise InputError(f"the sun azimuth must be a finite number of degrees, got {sun_azimuth_deg}")
    line = 90.0 * (math.floor(float(sun_azimuth_deg) / 90.0 + 0.5) % 4)
    off = abs((float(sun_azimuth_deg) - line + 180.0) % 360.0 - 180.0)
    if off > tolerance_deg:
        raise InputError(
            f"a sun from {sun_azimuth_deg:g} deg lies {off:.1f} deg from the nearest line a north-up "
            f"square mirrors across ({line:g} deg; at most {tolerance_deg:g}): the mirror would move "
            "its light by twice that"
        )
    return line


def mirrored_azimuth(light_azimuth_deg: float, sun_azimuth_deg: float) -> float:
    """Where light from ``light_azimuth_deg`` comes from after the mirror that keeps
    ``sun_azimuth_deg``, in [0, 360)."""
    flip_rows = mirror_axis(sun_azimuth_deg) == -2
    return ((180.0 if flip_rows else 360.0) - light_azimuth_deg) % 360.0


def mirror(images: Any, sun_azimuth_deg: float) -> Any:
    """``images`` (..., H, W), numpy or torch, mirrored across the line to ``sun_azimuth_deg``."""
    axis = mirror_axis(sun_azimuth_deg)
    if type(images).__module__.startswith("torch"):
        return images.flip(axis).contiguous()
    return np.ascontiguousarray(np.flip(images, axis))
