"""The sun's direction, shared by the orbital and the surface renderers."""

from __future__ import annotations

import dataclasses
import math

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
