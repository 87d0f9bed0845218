"""The sun's direction, shared by the orbital and the surface renderers."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from planet_nn.config import require


@dataclasses.dataclass
class SunConfig:
    """Where the sun stands, seen from the terrain."""

    elevation_deg: float = 30.0  # sun elevation above the horizon, degrees, in (0, 90]
    azimuth_deg: float = 90.0  # direction the light comes from, degrees clockwise from north

    def __post_init__(self) -> None:
        require(
            0.0 < self.elevation_deg <= 90.0,
            f"sun.elevation_deg must be in (0, 90] (a sun at or below the horizon lights "
            f"nothing), got {self.elevation_deg}",
        )

    def direction(self) -> tuple[float, float, float]:
        """Unit vector towards the sun in world axes (x east, y north, z up)."""
        el = math.radians(self.elevation_deg)
        az = math.radians(self.azimuth_deg)
        return (math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el))


def azimuth_gap_deg(a: Any, b: Any) -> Any:
    """The angle between azimuths (a sun's, a rover's heading), degrees in [0, 180]; arrays
    broadcast, two numbers give a number."""
    return np.abs((np.asarray(a, np.float64) - b + 180.0) % 360.0 - 180.0)


def mean_sun(suns: Sequence[tuple[float, float]], spreads: Sequence[float] | None = None) -> dict[str, float]:
    """(elevation, azimuth) pairs in degrees -> the circular mean azimuth, the mean elevation and
    the azimuth spread: the largest gap from the mean, each sun's own ``spreads`` (a sun that is
    itself a mean over several) added to its gap. Rounded to 1e-3 deg, as model cards record it."""
    az = [math.radians(a) for _, a in suns]
    mean = math.degrees(math.atan2(sum(map(math.sin, az)), sum(map(math.cos, az)))) % 360.0
    own = spreads if spreads is not None else [0.0] * len(suns)
    spread = max(float(azimuth_gap_deg(a, mean)) + float(s) for (_, a), s in zip(suns, own, strict=True))
    return {
        "azimuth_deg": round(mean, 3),
        "elevation_deg": round(sum(e for e, _ in suns) / len(suns), 3),
        "azimuth_spread_deg": round(spread, 3),
    }
