"""Train, validation and test zones: disjoint squares inside a margin from the world edge."""

from __future__ import annotations

import dataclasses

import numpy as np

from planet_nn.errors import InputError
from planet_nn.world.config import ZonesConfig


@dataclasses.dataclass(frozen=True)
class Zone:
    """A square zone of the world, metres."""

    name: str  # "train", "val" or "test"
    x_min_m: float  # west edge
    y_min_m: float  # south edge
    size_m: float  # side

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) metres."""
        return (self.x_min_m, self.y_min_m, self.x_min_m + self.size_m, self.y_min_m + self.size_m)

    @property
    def centre(self) -> tuple[float, float]:
        return (self.x_min_m + self.size_m / 2, self.y_min_m + self.size_m / 2)

    def contains(self, x, y):
        """True where (x, y) lies in the zone (scalars or arrays)."""
        x0, y0, x1, y1 = self.bounds
        return (np.asarray(x) >= x0) & (np.asarray(x) <= x1) & (np.asarray(y) >= y0) & (np.asarray(y) <= y1)

    def sample_positions(self, n: int, rng: np.random.Generator, margin_m: float = 0.0) -> np.ndarray:
        """(n, 2) uniform positions at least ``margin_m`` inside the zone's edges."""
        if 2 * margin_m >= self.size_m:
            raise InputError(
                f"margin of {margin_m:g} m leaves no room in zone '{self.name}' of {self.size_m:g} m; "
                "use a smaller margin"
            )
        lo = np.array([self.x_min_m + margin_m, self.y_min_m + margin_m])
        return lo + rng.random((n, 2)) * (self.size_m - 2 * margin_m)

    def overlaps(self, other: Zone) -> bool:
        a, b = self.bounds, other.bounds
        return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def make_zones(cfg: ZonesConfig) -> dict[str, Zone]:
    """Layout: train at the south-west corner inside the margin; val east of it; test north of val."""
    m, g = cfg.margin_m, cfg.gap_m
    x_right = m + cfg.train_m + g
    return {
        "train": Zone("train", m, m, cfg.train_m),
        "val": Zone("val", x_right, m, cfg.val_m),
        "test": Zone("test", x_right, m + cfg.val_m + g, cfg.test_m),
    }
