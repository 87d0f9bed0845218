"""DataConfig: what ``planet-nn generate`` renders (thesis 4.3.2.1 LUNA, 4.4.1 LUNA2).

The world and the rover rig are their own configs, referenced by path (plus overrides) so
the same world YAML serves ``planet-nn world`` and every dataset built on it. The
generator writes the resolved world and rig configs beside the dataset and hashes them
into the dataset's config hash.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from planet_nn.config import require
from planet_nn.errors import ConfigError

REPO_ROOT = Path(__file__).resolve().parents[2]


@dataclasses.dataclass
class DataConfig:
    """A LUNA-style dataset: locations per zone and what is rendered at each."""

    seed: int = 0  # locations, yaw and artefacts are a pure function of (seed, zone, location id)
    world: str = "configs/world/tiny.yaml"  # world YAML (relative to the cwd or the repo root)
    world_overrides: list[str] = dataclasses.field(default_factory=list)  # key=value for the world
    rig: str = "configs/rig/tiny.yaml"  # rover camera rig YAML (4 views)
    zones: dict[str, int] = dataclasses.field(  # locations per zone (zone names from the world)
        default_factory=lambda: {"train": 600, "val": 100, "test": 100}
    )
    shard_size: int = 50  # locations per shard file
    square_m: float = 50.0  # side of the top-down reprojection and the orbital crop, metres
    image_px: int = 224  # pixels per side of the top-down image and the orbital crop
    orbital_margin_m: float = 50.0  # orbital map of a zone extends this far beyond the zone
    location_margin_m: float = 25.0  # locations keep this far inside their zone's edge
    random_yaw: bool = True  # rover heading uniform in [0, 360) deg; false: always north
    twin_dem_res_m: float = 1.0  # twin-world DEM pixel, metres (an orbital DTM's resolution)
    twin_supersample: int = 2  # the world is sampled this many times finer, then block-averaged
    twin_far_margin_m: float = 300.0  # twin world extends this far beyond the orbital map (far field)
    twin_far_res_m: float = 1.0  # pixel of the twin's far-field texture, metres
    twin_batch: int = 16  # twin-world locations rendered per batch
    render: dict[str, Any] = dataclasses.field(default_factory=dict)  # surface-render config keys
    artefacts: dict[str, Any] = dataclasses.field(default_factory=dict)  # camera artefacts (rover views)
    reproject: dict[str, Any] = dataclasses.field(default_factory=dict)  # reprojection config keys
    device: str = "cpu"  # torch device for rendering: cpu, cuda, cuda:1 ...

    def __post_init__(self) -> None:
        require(self.shard_size >= 1, f"shard_size must be at least 1, got {self.shard_size}")
        require(self.square_m > 0, f"square_m must be positive, got {self.square_m}")
        require(self.image_px >= 8, f"image_px must be at least 8, got {self.image_px}")
        require(self.orbital_margin_m >= self.square_m, "orbital_margin_m must be >= square_m (50 m windows)")
        require(self.location_margin_m >= 0, f"location_margin_m must be >= 0, got {self.location_margin_m}")
        require(bool(self.zones), "zones must name at least one zone with a location count")
        for name, n in self.zones.items():
            require(n >= 1, f"zones.{name} must be a positive location count, got {n}")
        require(self.twin_dem_res_m > 0, f"twin_dem_res_m must be positive, got {self.twin_dem_res_m}")
        require(self.twin_supersample >= 1, f"twin_supersample must be >= 1, got {self.twin_supersample}")
        require(self.twin_far_margin_m >= 0, f"twin_far_margin_m must be >= 0, got {self.twin_far_margin_m}")
        require(self.twin_far_res_m > 0, f"twin_far_res_m must be positive, got {self.twin_far_res_m}")
        require(self.twin_batch >= 1, f"twin_batch must be >= 1, got {self.twin_batch}")

    @property
    def orbital_res_m(self) -> float:
        """Orbital map pixel: the crop of ``square_m`` has exactly ``image_px`` pixels."""
        return self.square_m / self.image_px


def resolve_path(path: str, what: str) -> Path:
    """A config-referenced file: as given (cwd-relative or absolute), else from the repo root."""
    p = Path(path)
    if p.is_file():
        return p
    if not p.is_absolute() and (REPO_ROOT / p).is_file():
        return REPO_ROOT / p
    raise ConfigError(f"{what} file {path!r} does not exist (looked in the cwd and in {REPO_ROOT})")
