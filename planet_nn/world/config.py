"""Configuration of a procedural world: terrain, zones, sun and orbital sensor.

Loaded with ``load_config(WorldConfig, path, overrides)``. Metres everywhere; degrees only
in fields ending ``_deg``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, Literal

from planet_nn.base.photometry import PhotometryConfig
from planet_nn.base.sun import SunConfig
from planet_nn.config import require


@dataclasses.dataclass
class CraterConfig:
    """Crater population: cumulative N(>D) = K D^-b per m^2 (D in metres)."""

    # K and b: fitted to the crater boxes of the real LROC NAC train crops over 4-64 m and to
    # their power spectrum (README "How lunar is the virtual Moon?"); the tiny and thesis
    # worlds pin the earlier mare-equilibrium K = 10^-1.1, b = 2.0 (Trask 1966)
    K: float = 0.11  # SFD coefficient, craters per m^2 larger than 1 m
    b: float = 2.2  # SFD slope of the cumulative law (equilibrium about 2, production about 3)
    d_min_m: float = 1.0  # smallest crater drawn at every resolution, metres
    d_min_fine_m: float = 0.2  # smallest crater in fine rasters (rover near field), metres
    d_max_m: float = 100.0  # largest crater, metres
    fresh_fraction: float = 0.15  # share of craters that are fresh (sharp rim, bright ejecta)
    depth_ratio_fresh: float = 0.2  # rim-to-floor depth / diameter of a fresh crater (Pike 1977)
    depth_ratio_degraded: float = 0.05  # depth / diameter of the most degraded crater
    rim_ratio: float = 0.04  # rim height / diameter of a fresh crater
    ejecta_extent: float = 3.0  # ejecta reach, in crater radii from the centre
    ejecta_albedo: float = 0.3  # relative brightening of fresh ejecta and walls (immature soil)

    def __post_init__(self) -> None:
        require(self.K > 0, f"craters.K must be positive, got {self.K}")
        require(0.5 <= self.b <= 5.0, f"craters.b must be in [0.5, 5], got {self.b}")
        require(
            0 < self.d_min_fine_m <= self.d_min_m < self.d_max_m,
            "craters need 0 < d_min_fine_m <= d_min_m < d_max_m, got "
            f"{self.d_min_fine_m}, {self.d_min_m}, {self.d_max_m}",
        )
        require(0.0 <= self.fresh_fraction <= 1.0, "craters.fresh_fraction must be in [0, 1]")
        require(
            0 < self.depth_ratio_degraded <= self.depth_ratio_fresh <= 0.5,
            "craters need 0 < depth_ratio_degraded <= depth_ratio_fresh <= 0.5",
        )
        require(0.0 <= self.rim_ratio <= 0.2, "craters.rim_ratio must be in [0, 0.2]")
        require(1.5 <= self.ejecta_extent <= 6.0, "craters.ejecta_extent must be in [1.5, 6] radii")


@dataclasses.dataclass
class RockConfig:
    """Boulders: Golombek-Rapp cumulative fractional area F(D) = k exp(-q D), q = 1.79 + 0.152/k."""

    k: float = 0.02  # total fractional area covered by rocks on the plains (0.005-0.02 on mare)
    d_min_m: float = 0.1  # smallest rock drawn, metres
    d_max_m: float = 3.0  # largest rock, metres
    ejecta_k: float = 0.2  # rock abundance k on the ejecta of fresh craters
    ejecta_crater_min_m: float = 10.0  # only fresh craters at least this wide throw boulders
    height_ratio: float = 0.5  # visible height / diameter (rocks are partly buried)
    albedo: float = 0.3  # relative brightening of rock faces

    def __post_init__(self) -> None:
        require(0 < self.k < 1, f"rocks.k must be in (0, 1), got {self.k}")
        require(0 <= self.ejecta_k < 1, f"rocks.ejecta_k must be in [0, 1), got {self.ejecta_k}")
        require(0 < self.d_min_m < self.d_max_m, "rocks need 0 < d_min_m < d_max_m")
        require(0 < self.height_ratio <= 1, "rocks.height_ratio must be in (0, 1]")


@dataclasses.dataclass
class NoiseConfig:
    """Multi-octave value noise: octave wavelengths halve from wavelength_max_m to wavelength_min_m."""

    amplitude_m: float = 3.0  # amplitude of the longest octave, metres
    wavelength_max_m: float = 400.0  # longest wavelength, metres
    wavelength_min_m: float = 4.0  # shortest wavelength, metres
    hurst: float = 0.8  # amplitude falls as (wavelength ratio)^hurst per octave

    def __post_init__(self) -> None:
        require(self.amplitude_m >= 0, "noise amplitude_m must be >= 0")
        require(
            0 < self.wavelength_min_m <= self.wavelength_max_m,
            "noise needs 0 < wavelength_min_m <= wavelength_max_m",
        )


def _orbital_sun_default() -> SunConfig:
    # 20 deg, not 30: the real NAC train crops' mean contrast and shadow share (realism
    # report); the tiny and thesis worlds pin 30 deg
    return SunConfig(elevation_deg=20.0, azimuth_deg=90.0)


def _micro_default() -> NoiseConfig:
    return NoiseConfig(amplitude_m=0.04, wavelength_max_m=2.0, wavelength_min_m=0.05, hurst=0.7)


@dataclasses.dataclass
class AlbedoConfig:
    """Normal albedo of the regolith and its variation."""

    base: float = 0.12  # mean normal albedo of mare regolith
    variation: float = 0.15  # relative amplitude of the large-scale albedo noise
    wavelength_m: float = 150.0  # longest wavelength of the albedo noise, metres

    def __post_init__(self) -> None:
        require(0 < self.base < 1, f"albedo.base must be in (0, 1), got {self.base}")
        require(0 <= self.variation < 1, "albedo.variation must be in [0, 1)")
        require(self.wavelength_m > 0, "albedo.wavelength_m must be positive")


@dataclasses.dataclass
class ZonesConfig:
    """Square train/val/test zones, laid out train | val over test, inside a margin."""

    margin_m: float = 60.0  # distance kept from the world edge, metres
    gap_m: float = 20.0  # distance between zones, metres
    train_m: float = 250.0  # side of the training zone, metres
    val_m: float = 120.0  # side of the validation zone, metres
    test_m: float = 120.0  # side of the test zone, metres

    def __post_init__(self) -> None:
        require(self.margin_m >= 50.0, f"zones.margin_m must be >= 50 m, got {self.margin_m}")
        require(self.gap_m >= 0, "zones.gap_m must be >= 0")
        require(min(self.train_m, self.val_m, self.test_m) > 0, "zone sizes must be positive")


@dataclasses.dataclass
class SensorConfig:
    """Orbital camera: resolution, point-spread blur, noise and quantisation."""

    res_m: float = 0.22  # ground sample distance, metres per pixel (0.5 for LRO NAC-like)
    psf_sigma_px: float = 0.6  # Gaussian point-spread sigma, pixels (0 = none)
    noise_sigma: float = 0.01  # noise standard deviation, fraction of full scale
    bits: Literal[8, 12] = 8  # quantisation: 8-bit (uint8) or 12-bit (uint16) output
    mid_grey: float = 0.4  # level of flat, mean-albedo ground under the sun, fraction of full scale
    tile_px: int = 2048  # orbital maps are rendered in tiles of this many pixels

    def __post_init__(self) -> None:
        require(self.res_m > 0, f"orbital.res_m must be positive, got {self.res_m}")
        require(self.psf_sigma_px >= 0, "orbital.psf_sigma_px must be >= 0")
        require(0 <= self.noise_sigma < 0.5, "orbital.noise_sigma must be in [0, 0.5)")
        require(0 < self.mid_grey < 1, "orbital.mid_grey must be in (0, 1)")
        require(self.tile_px >= 64, "orbital.tile_px must be >= 64")


@dataclasses.dataclass
class RoverTerrainConfig:
    """Layers handed to the rover-view renderer around a rover position."""

    near_half_m: float = 32.0  # half side of the fine near-field layer, metres
    near_res_m: float = 0.05  # near-field pixel size, metres
    far_half_m: float = 400.0  # half side of the far-field layer, metres (clamped to the world)
    far_res_m: float = 0.5  # far-field pixel size, metres
    tile_m: float = 16.0  # cache tile side, metres (tiles are generated once and reused)
    cache_tiles: int = 512  # tiles kept in the LRU cache per layer

    def __post_init__(self) -> None:
        require(0 < self.near_res_m < self.far_res_m, "rover: need 0 < near_res_m < far_res_m")
        require(0 < self.near_half_m < self.far_half_m, "rover: need 0 < near_half_m < far_half_m")
        require(self.tile_m > 0 and self.cache_tiles > 0, "rover: tile_m and cache_tiles must be positive")


@dataclasses.dataclass
class TerrainSource:
    """A world on a real DTM + orthoimage of one square footprint (``planet_nn/world/dtm.py``).

    The DTM replaces the regional relief (``relief`` is unused); the world's ``micro``,
    ``craters`` and ``rocks`` add the sub-DTM detail at every resolution finer than the DTM,
    as on the procedural Moon (bound their sizes in the world config: what the orthoimage
    resolves should come from the orthoimage). The orthoimage is the orbital map.
    The footprint is the world: ``size_m`` must equal ``footprint_m``.
    """

    dem: str = ""  # DTM image (8/16-bit single-channel PNG), north up; relative: cwd, then repo root
    ortho: str = ""  # co-registered orthoimage (8-bit grey PNG) of the same footprint, north up
    dem_range_m: float = 119.0  # metres spanned by the DTM's integer range (0..max -> 0..dem_range_m)
    footprint_m: float = 514.0  # side of the square both images cover, edge to edge, metres
    nodata_value: int = 0  # DTM (and orthoimage) value meaning no data (the pit interior)
    smooth_sigma_m: float = 2.0  # Gaussian removing the 8-bit terraces, metres (valid pixels only)
    keep_out_m: float = 5.0  # rover locations keep this far from no-data pixels (the pit), metres
    test_zone_m: float = 300.0  # side of the one zone ("test"), centred in the footprint, metres
    # the rover world's albedo: "procedural" (the virtual Moon's noise, the orthoimage unused),
    # or "ortho": the orthoimage divided by the DTM's shading under the world's sun (its own,
    # estimated), so the rover sees the albedo the orbiter saw (planet_nn/world/dtm.py)
    albedo: str = "procedural"

    # added after the real-terrain datasets were made: left out of config.yaml while at its default
    LATER_DEFAULTS: ClassVar[dict[str, Any]] = {"albedo": "procedural"}

    def __post_init__(self) -> None:
        require(bool(self.dem) and bool(self.ortho), "terrain needs both dem and ortho paths")
        require(
            self.albedo in ("procedural", "ortho"),
            f"terrain.albedo must be procedural or ortho, got {self.albedo!r}",
        )
        require(self.dem_range_m > 0, f"terrain.dem_range_m must be positive, got {self.dem_range_m}")
        require(self.footprint_m > 0, f"terrain.footprint_m must be positive, got {self.footprint_m}")
        require(self.smooth_sigma_m >= 0, "terrain.smooth_sigma_m must be >= 0")
        require(self.keep_out_m >= 0, "terrain.keep_out_m must be >= 0")
        require(self.test_zone_m > 0, "terrain.test_zone_m must be positive")


@dataclasses.dataclass
class WorldConfig:
    """A seeded procedural lunar world."""

    seed: int = 0  # random seed: same seed, same world, same bytes
    size_m: float = 640.0  # side of the square world, metres (x east, y north from 0)
    craters: CraterConfig = dataclasses.field(default_factory=CraterConfig)  # crater population
    rocks: RockConfig = dataclasses.field(default_factory=RockConfig)  # boulder population
    relief: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)  # regional relief
    micro: NoiseConfig = dataclasses.field(default_factory=_micro_default)  # regolith micro-relief
    albedo: AlbedoConfig = dataclasses.field(default_factory=AlbedoConfig)  # albedo model
    zones: ZonesConfig = dataclasses.field(default_factory=ZonesConfig)  # train/val/test zones
    sun: SunConfig = dataclasses.field(default_factory=_orbital_sun_default)  # sun for the orbital images
    photometry: PhotometryConfig = dataclasses.field(default_factory=PhotometryConfig)  # reflectance law
    orbital: SensorConfig = dataclasses.field(default_factory=SensorConfig)  # orbital camera
    rover: RoverTerrainConfig = dataclasses.field(default_factory=RoverTerrainConfig)  # rover layers
    dem_res_m: float = 1.0  # pixel size of the DEM written by `planet-nn world`, metres
    preview_res_m: float = 1.0  # pixel size of the whole-world preview image, metres
    zone_map_margin_m: float = 50.0  # orbital zone maps extend this far beyond each zone, metres
    tile_px: int = 1024  # DEM tiles are generated in squares of this many pixels
    terrain: TerrainSource | None = None  # a real DTM + orthoimage instead of the procedural relief

    # added later: left out of to_dict (config.yaml, hashes) while unset
    LATER_DEFAULTS: ClassVar[dict[str, Any]] = {"terrain": None}

    def __post_init__(self) -> None:
        require(self.size_m > 0, f"size_m must be positive, got {self.size_m}")
        require(self.dem_res_m > 0, f"dem_res_m must be positive, got {self.dem_res_m}")
        require(self.preview_res_m > 0, f"preview_res_m must be positive, got {self.preview_res_m}")
        require(self.zone_map_margin_m >= 50.0, "zone_map_margin_m must be >= 50 m (50 m query windows)")
        require(
            self.zone_map_margin_m <= self.zones.margin_m,
            f"zone_map_margin_m ({self.zone_map_margin_m}) must not exceed zones.margin_m "
            f"({self.zones.margin_m}), or zone maps would leave the world",
        )
        require(self.tile_px >= 64, "tile_px must be >= 64")
        if self.terrain is not None:
            t = self.terrain
            require(
                abs(self.size_m - t.footprint_m) < 1e-6,
                f"a world on a DTM is its footprint: size_m ({self.size_m:g}) must equal "
                f"terrain.footprint_m ({t.footprint_m:g})",
            )
            require(
                t.test_zone_m + 2 * self.zone_map_margin_m <= self.size_m,
                f"terrain.test_zone_m ({t.test_zone_m:g}) plus twice zone_map_margin_m must fit the "
                f"footprint of {self.size_m:g} m",
            )
            return  # the zones config is unused: one test zone centred in the footprint
        z = self.zones
        need_x = 2 * z.margin_m + z.train_m + z.gap_m + max(z.val_m, z.test_m)
        need_y = 2 * z.margin_m + max(z.train_m, z.val_m + z.gap_m + z.test_m)
        require(
            need_x <= self.size_m and need_y <= self.size_m,
            f"the zones need a world of at least {max(need_x, need_y):g} m, got size_m={self.size_m:g}; "
            "enlarge size_m or shrink the zones",
        )
