"""DataConfig: what ``planet-nn generate`` renders (thesis 4.3.2.1 LUNA, 4.4.1 LUNA2).

The world and the rover rig are their own configs, referenced by path (plus overrides) so
the same world YAML serves ``planet-nn world`` and every dataset built on it. The
generator writes the resolved world and rig configs beside the dataset and hashes them
into the dataset's config hash.

Two suns: the world config's ``sun`` lights the orbital map (and the twin world, whose
texture is that map); ``rover_sun`` here lights the rover's views, drawn per group of
locations from a range. Unset, the rover sees the orbital map's sun (the thesis setting).

``worlds`` turns a data config into a family: ``count`` worlds drawn from ranges, each
generated as its own dataset folder inside a suite (see :mod:`planet_nn.data.suite`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from planet_nn.base.sun import SunConfig
from planet_nn.config import require, resolve_path  # noqa: F401 (resolve_path: read from here too)

Range = tuple[float, float]  # (low, high), drawn uniformly


def _check_range(r: Range | None, name: str, lo: float = -math.inf, hi: float = math.inf) -> None:
    if r is not None:
        require(lo <= r[0] <= r[1] <= hi, f"{name} must be a range {lo:g} <= low <= high <= {hi:g}, got {r}")


@dataclasses.dataclass
class SunRange:
    """Where a sun is drawn from: elevation and azimuth uniform in their ranges, degrees.

    With ``relative`` (a rover sun only) the ranges are offsets from the world's orbital sun,
    so a family whose worlds each have their own orbital sun gives its rover a sun near it:
    the orbiter and the rover see a place at different times of the same lunar day.
    """

    elevation_deg: Range = (30.0, 30.0)  # above the horizon, in (0, 90]; relative: an offset
    azimuth_deg: Range = (90.0, 90.0)  # direction the light comes from, clockwise from north
    groups: int = 1  # rover suns per zone: group g holds a contiguous block of the zone's shards
    relative: bool = False  # the ranges are offsets from the orbital sun (rover_sun only)

    def __post_init__(self) -> None:
        lowest = -90.0 if self.relative else 1e-6
        _check_range(self.elevation_deg, "sun elevation_deg", lowest, 90.0)
        _check_range(self.azimuth_deg, "sun azimuth_deg", -360.0, 720.0)
        require(self.groups >= 1, f"rover_sun.groups must be at least 1, got {self.groups}")

    def draw(self, rng: np.random.Generator, orbital: SunConfig | None = None) -> SunConfig:
        """One sun (elevation, azimuth rounded to 0.01 deg so records are exact); a relative
        range needs the ``orbital`` sun it is drawn around (elevation kept in (0, 90])."""
        el = float(rng.uniform(*self.elevation_deg))
        az = float(rng.uniform(*self.azimuth_deg))
        if self.relative:
            require(orbital is not None, "a relative sun range needs the orbital sun it is drawn around")
            el = min(orbital.elevation_deg + el, 90.0)
            az = orbital.azimuth_deg + az
        el, az = round(el, 2), round(az % 360.0, 2)
        return SunConfig(elevation_deg=max(el, 0.01), azimuth_deg=az)

    def lowest_elevation_deg(self, orbital_lowest_deg: float) -> float:
        """The lowest elevation this range can draw, given the lowest orbital sun (degrees)."""
        low = self.elevation_deg[0]
        return max(orbital_lowest_deg + low, 0.01) if self.relative else low


@dataclasses.dataclass
class WorldFamily:
    """Worlds drawn from ranges around the data config's world; unset ranges keep its value.

    World ``i`` has seed ``seed_start + i`` (or ``world_seeds[i]``); every other value is
    drawn from a stream of (data seed, i, parameter name), so adding a range changes no other
    draw. Members of one listed seed share their places and rovers (the data seed is the world
    seed); with no terrain range set they share the terrain too, and differ only in what is
    drawn per member: a held-out sun family is the training terrain under several suns.
    """

    count: int = 1  # worlds in the family (suite members w000, w001, ...)
    seed_start: int = 1000  # world seeds seed_start .. seed_start + count - 1
    world_seeds: list[int] | None = None  # explicit world seeds, one per member (count of them)
    crater_density: Range | None = None  # craters.K as a multiple of the world's K
    fresh_fraction: Range | None = None  # craters.fresh_fraction
    rock_k: Range | None = None  # rocks.k, fractional area of rocks on the plains
    relief_amplitude_m: Range | None = None  # relief.amplitude_m
    albedo_variation: Range | None = None  # albedo.variation
    orbital_sun: SunRange | None = None  # the orbital map's sun (groups unused)
    orbital_psf_sigma_px: Range | None = None  # orbital.psf_sigma_px
    orbital_noise_sigma: Range | None = None  # orbital.noise_sigma
    orbital_bits: list[int] | None = None  # orbital.bits, one of these (8, 12)
    orbital_res_scale: Range | None = None  # the data config's orbital_res_scale

    def __post_init__(self) -> None:
        require(self.count >= 1, f"worlds.count must be at least 1, got {self.count}")
        require(self.seed_start >= 0, f"worlds.seed_start must be >= 0, got {self.seed_start}")
        if self.world_seeds is not None:
            require(
                len(self.world_seeds) == self.count and min(self.world_seeds) >= 0,
                f"worlds.world_seeds must list count ({self.count}) seeds >= 0, got {self.world_seeds}",
            )
        _check_range(self.crater_density, "worlds.crater_density", 1e-3)
        _check_range(self.fresh_fraction, "worlds.fresh_fraction", 0.0, 1.0)
        _check_range(self.rock_k, "worlds.rock_k", 1e-6, 0.99)
        _check_range(self.relief_amplitude_m, "worlds.relief_amplitude_m", 0.0)
        _check_range(self.albedo_variation, "worlds.albedo_variation", 0.0, 0.99)
        _check_range(self.orbital_psf_sigma_px, "worlds.orbital_psf_sigma_px", 0.0)
        _check_range(self.orbital_noise_sigma, "worlds.orbital_noise_sigma", 0.0, 0.49)
        _check_range(self.orbital_res_scale, "worlds.orbital_res_scale", 0.5, 2.0)
        require(
            self.orbital_sun is None or not self.orbital_sun.relative,
            "worlds.orbital_sun cannot be relative: it is the sun a relative rover_sun is drawn around",
        )
        if self.orbital_bits is not None:
            require(
                bool(self.orbital_bits) and set(self.orbital_bits) <= {8, 12},
                f"worlds.orbital_bits must list 8 and/or 12, got {self.orbital_bits}",
            )

    def seeds(self) -> list[int]:
        if self.world_seeds is not None:
            return list(self.world_seeds)
        return [self.seed_start + i for i in range(self.count)]


@dataclasses.dataclass
class RoverBlocks:
    """Shade the rover terrain per block of a zone instead of over the whole zone.

    A block is a ``side_m`` square tile of the area where the zone's locations lie (the zone
    less ``location_margin_m``; the last row / column may be narrower). Its fine layer covers
    the block plus ``overlap_m`` (unset: the near-field reach ``rover.near_half_m``) on every
    side, never beyond the whole-zone layer, and is shaded with a halo towards the sun of
    ``relief / tan(elevation)``, at most ``shadow_cap_m``, so cast shadows from outside the
    layer up to that length are kept. Setting it also stratifies the locations by block (a
    shard covers a run of neighbouring blocks). See :mod:`planet_nn.data.blocks`.
    """

    side_m: float = 50.0  # block side, metres
    cache: int = 2  # prepared blocks kept (LRU); a shard keeps only the block it is in
    shadow_cap_m: float = 48.0  # longest cast shadow the halo holds, metres
    overlap_m: float | None = None  # fine layer beyond the block; unset: rover.near_half_m
    # shade the far layer once per square of this side (a whole number of blocks) and share
    # it between its blocks; unset: one far layer per block (the bytes of older datasets)
    far_side_m: float | None = None
    # twin views from a window of the twin's orbital-resolution layer over the block plus this
    # margin (the 1 m far layer beyond it), so a worker never holds the zone's whole twin;
    # unset: the whole zone's twin (the bytes of older datasets)
    twin_overlap_m: float | None = None

    def __post_init__(self) -> None:
        require(self.side_m > 0, f"rover_blocks.side_m must be positive, got {self.side_m}")
        if self.far_side_m is not None:
            ratio = self.far_side_m / self.side_m
            require(
                ratio >= 1 and abs(ratio - round(ratio)) < 1e-9,
                f"rover_blocks.far_side_m must be a whole multiple of side_m ({self.side_m:g}), "
                f"got {self.far_side_m:g}",
            )
        require(self.cache >= 1, f"rover_blocks.cache must be at least 1, got {self.cache}")
        require(self.shadow_cap_m >= 0, f"rover_blocks.shadow_cap_m must be >= 0, got {self.shadow_cap_m}")
        require(
            self.overlap_m is None or self.overlap_m >= 0,
            f"rover_blocks.overlap_m must be >= 0 or null, got {self.overlap_m}",
        )
        require(
            self.twin_overlap_m is None or self.twin_overlap_m >= 0,
            f"rover_blocks.twin_overlap_m must be >= 0 or null, got {self.twin_overlap_m}",
        )

    @property
    def far_group(self) -> int:
        """Blocks per side of a far-layer square (1 when ``far_side_m`` is unset)."""
        return 1 if self.far_side_m is None else round(self.far_side_m / self.side_m)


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
    # twin-world locations per render call, drawn render_api.TWIN_CHUNK at a time (no byte depends on it)
    twin_batch: int = 16
    render: dict[str, Any] = dataclasses.field(default_factory=dict)  # surface-render config keys
    artefacts: dict[str, Any] = dataclasses.field(default_factory=dict)  # camera artefacts (rover views)
    reproject: dict[str, Any] = dataclasses.field(default_factory=dict)  # reprojection config keys
    device: str = "cpu"  # torch device for rendering: cpu, cuda, cuda:1 ...
    # Added with the separate suns and world families: they enter the config hash and
    # config.yaml only when set (see identity()), so datasets made before keep their hash.
    eval_only: bool = False  # evaluation data: written into manifest.json / suite.json; trainers refuse it
    rover_sun: SunRange | None = None  # the rover's sun; unset: the world's (orbital) sun, as the thesis
    orbital_res_scale: float = 1.0  # orbital sensor pixel / map pixel: != 1 renders at it, resamples
    worlds: WorldFamily | None = None  # a family of worlds (a suite of datasets); unset: one world
    # Added with block-wise rover terrain: unset keeps the whole-zone layer (and the hash).
    rover_blocks: RoverBlocks | None = None  # shade the rover terrain per block; null: whole zone
    # Added with the dense sub-region sets: locations lie in the zone's centred square of this
    # side (less location_margin_m), so an evaluation set can be denser than its zone while the
    # zone's orbital map stays whole (the thesis's 300 m sub-region with 50 queries); null: the zone.
    location_square_m: float | None = None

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
        require(
            self.location_square_m is None or self.location_square_m > 2 * self.location_margin_m,
            f"location_square_m ({self.location_square_m}) must exceed twice location_margin_m "
            f"({self.location_margin_m:g})",
        )
        require(
            0.5 <= self.orbital_res_scale <= 2.0,
            f"orbital_res_scale must be in [0.5, 2], got {self.orbital_res_scale}",
        )

    @property
    def orbital_res_m(self) -> float:
        """Orbital map pixel: the crop of ``square_m`` has exactly ``image_px`` pixels."""
        return self.square_m / self.image_px


# keys whose default leaves the dataset's bytes and hash as they were before the key existed
# (dotted for a key inside a section, which is left alone when the section itself is unset)
LATER_DEFAULTS: dict[str, Any] = {
    "eval_only": False,
    "rover_sun": None,
    "rover_sun.relative": False,
    "orbital_res_scale": 1.0,
    "worlds": None,
    "worlds.orbital_sun.relative": False,
    "worlds.world_seeds": None,
    "rover_blocks": None,
    "rover_blocks.far_side_m": None,
    "rover_blocks.twin_overlap_m": None,
    "location_square_m": None,
}


def identity(cfg: DataConfig) -> dict[str, Any]:
    """The config as plain data, less the later keys at their defaults (config.yaml, hash)."""
    from planet_nn.config import to_dict

    d = to_dict(cfg)
    for key, default in LATER_DEFAULTS.items():
        *sections, leaf = key.split(".")
        node = d
        for name in sections:
            node = node.get(name) if isinstance(node, dict) else None
        if isinstance(node, dict) and leaf in node and node[leaf] == default:
            node.pop(leaf)
    return d
