"""What renders one location of a dataset: the resolved setup and the pipeline built on it.

:func:`resolve_setup` reads the world and rig YAML and types the render configs once, at the
entry; the resulting :class:`GenerationSetup` is what worker processes receive (no worker
reads a YAML file). :class:`LunaPipeline` holds the world and the renderers of one process.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.base.rig_config import RigConfig
from planet_nn.data import shards
from planet_nn.data.config import DataConfig, identity
from planet_nn.data.plan import ShardJob, location_pose, rover_sun
from planet_nn.data.render_api import RenderAPI, RenderSettings, resolve_render_settings
from planet_nn.data.twin_files import ZONE_FILES, load_twin_products, save_npy_atomic
from planet_nn.errors import ConfigError, InputError
from planet_nn.world.config import WorldConfig


@dataclasses.dataclass(frozen=True)
class GenerationSetup:
    """A data config with everything it references resolved and typed."""

    data: DataConfig  # the data config as loaded
    world_path: Path  # the world YAML it names
    world: WorldConfig  # that world with the data config's world_overrides applied
    rig: RigConfig  # the rover's camera rig
    render: RenderSettings  # rover / twin render and reprojection settings


def resolve_setup(cfg: DataConfig) -> GenerationSetup:
    """Read the world and rig files of ``cfg`` and type its render settings (once per run)."""
    from planet_nn.base.camera import load_rig
    from planet_nn.config import load_config
    from planet_nn.data.config import resolve_path

    world_path = resolve_path(cfg.world, "world config")
    return GenerationSetup(
        data=cfg,
        world_path=world_path,
        world=load_config(WorldConfig, world_path, cfg.world_overrides),
        rig=load_rig(resolve_path(cfg.rig, "rig config")).cfg,
        render=resolve_render_settings(cfg),
    )


_REDRAWS = 64  # draws of a location before its zone is declared unusable (keep-out)


class LunaPipeline:
    """Everything needed to render one location: world, rig, twin worlds and configs.

    Built once per process from a :class:`GenerationSetup`; zone products (orbital map, twin)
    are loaded lazily per zone.
    """

    def __init__(self, setup: GenerationSetup, progress: bool = True) -> None:
        import torch

        from planet_nn.world.source import make_world

        self.setup = setup
        self.cfg = setup.data
        self.device = torch.device(self.cfg.device)
        self.world_path = setup.world_path
        self.world_cfg = setup.world
        self.world = make_world(self.world_cfg)
        self.render_api = RenderAPI(setup.rig, setup.render)
        self._zone_cache: dict[str, Any] = {}
        self._rover_stack: dict[str, Any] = {}  # zone -> its rover RasterStack (one zone at a time)
        self._rover_shaded: dict[tuple, Any] = {}  # (zone, sun) -> ShadedTerrain (one at a time)
        self._far_shaded: tuple | None = None  # (key, ShadedTerrain) of rover_blocks.far_side_m
        self._twin_whole: Any = None  # RasterStack: the cached zone's whole twin
        self._twin_far: Any = None  # Raster: the cached zone's twin far layer (twin_overlap_m)
        self._twin_window: tuple | None = None  # ((zone, block), RasterStack) of twin_overlap_m
        self.progress = progress  # the terrain-tile bars of rover_terrain (generate --quiet: none)
        self.blocks_prepared = 0  # rover blocks shaded by this process (rover_blocks set)
        self.terrain_seconds = 0.0  # time spent preparing rover terrain (zone layer or blocks)

    @classmethod
    def from_config(cls, cfg: DataConfig) -> LunaPipeline:
        return cls(resolve_setup(cfg))

    # --------------------------------------------------------------- identity

    def resolved(self) -> dict[str, Any]:
        from planet_nn.config import to_dict

        return {
            "data": identity(self.cfg),
            "world": to_dict(self.world_cfg),
            "rig": self.render_api.rig_dict(),
        }

    def config_hash(self) -> str:
        """Hash of what determines the bytes: data config (less paths/device) + world + rig."""
        import hashlib
        import json

        r = self.resolved()
        for key in ("world", "rig", "world_overrides", "device"):
            r["data"].pop(key, None)
        return hashlib.sha256(json.dumps(r, sort_keys=True, default=str).encode()).hexdigest()[:16]

    def save_configs(self, root: Path) -> None:
        import yaml

        from planet_nn.fileio import atomic_open

        r = self.resolved()
        for name in ("data", "world", "rig"):
            file = "config" if name == "data" else name
            with atomic_open(root / f"{file}.yaml", "w") as f:
                yaml.safe_dump(r[name], f, sort_keys=False)

    def check_zones(self, names: list[str]) -> None:
        for name in names:
            if name not in self.world.zones:
                raise InputError(
                    f"zone '{name}' does not exist in the world {self.world_path}; its zones are "
                    f"{sorted(self.world.zones)}"
                )

    def zone_bounds(self, zone: str) -> tuple[float, float, float, float]:
        return tuple(float(v) for v in self.world.zones[zone].bounds)

    def location_bounds(self, zone: str) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) metres of the square the zone's locations are drawn in (less
        ``location_margin_m``): the zone, or its centred ``location_square_m`` square."""
        side, bounds = self.cfg.location_square_m, self.zone_bounds(zone)
        if side is None:
            return bounds
        from planet_nn.data.blocks import centred_square

        size = self.world.zones[zone].size_m
        if side > size:
            raise ConfigError(
                f"location_square_m={side:g} does not fit zone '{zone}' of {size:g} m; "
                "lower it or leave it unset for the whole zone"
            )
        return centred_square(bounds, side)

    # --------------------------------------------------------------- zone products

    def orbital_geo(self, zone: str):
        from planet_nn.world.twin import snapped_geo

        x0, y0, x1, y1 = self.zone_bounds(zone)
        m = self.cfg.orbital_margin_m
        return snapped_geo((x0 - m, y0 - m, x1 + m, y1 + m), self.cfg.orbital_res_m)

    def render_orbital(self, geo) -> np.ndarray:
        """The orbital image of ``geo`` (H, W) uint8, by a sensor of ``orbital_res_scale`` x its pixel."""
        from planet_nn.world.orbital import render_orbital

        w = self.world_cfg
        scale = self.cfg.orbital_res_scale
        if scale == 1.0:
            image = render_orbital(self.world, geo, w.sun, w.orbital, w.seed, w.photometry, self.progress)
            return self._as_uint8(np.asarray(image))
        native = _sensor_geo(geo, scale)
        image = render_orbital(self.world, native, w.sun, w.orbital, w.seed, w.photometry, self.progress)
        from planet_nn.base.pixels import resample_onto

        return resample_onto(self._as_uint8(np.asarray(image)), native, geo)

    def shade_raster(self, raster: Any) -> np.ndarray:
        """The orbital image of an already evaluated raster (no tiling, no halo)."""
        from planet_nn.world.orbital import render_orbital_raster

        w = self.world_cfg
        image = render_orbital_raster(raster, w.sun, w.orbital, w.seed, w.photometry, w.albedo.base)
        return self._as_uint8(np.asarray(image))

    def _as_uint8(self, image: np.ndarray) -> np.ndarray:
        if image.dtype == np.uint8:
            return image
        # 12-bit sensors: the dataset stores uint8 grey (ZoneArrays). In bands of rows, so a
        # large map never needs a float32 copy of itself.
        scale = 255.0 / (2**self.world_cfg.orbital.bits - 1)
        grey = np.empty(image.shape, dtype=np.uint8)
        for i in range(0, image.shape[0], 1024):
            grey[i : i + 1024] = np.round(image[i : i + 1024].astype(np.float32) * scale)
        return grey

    def ensure_zone_files(self, root: Path, zone: str, digest: str, manifest: dict | None = None) -> None:
        """Write DATA/zones/<zone>_* unless present, stamped with this config's hash and
        matching the sha256 that ``manifest`` lists for them."""
        import json

        from planet_nn.fileio import save_image_atomic
        from planet_nn.world.twin import build_twin_products

        zdir = root / "zones"
        names = [zdir / f"{zone}_{n}" for n in ZONE_FILES]
        if all(p.is_file() for p in names):
            stamp = json.loads((zdir / f"{zone}_orbital.json").read_text()).get("config_hash")
            intact = not shards.zone_file_problems(root, zone, manifest or shards.new_manifest(digest))
            if stamp == digest and intact:
                return
        geo = self.orbital_geo(zone)
        orbital = self.render_orbital(geo)
        products = build_twin_products(
            self.world,
            geo,
            orbital,
            self.render_orbital,
            dem_res_m=self.cfg.twin_dem_res_m,
            supersample=self.cfg.twin_supersample,
            far_margin_m=self.cfg.twin_far_margin_m,
            far_res_m=self.cfg.twin_far_res_m,
            # a world with its own orbital image (a real orthoimage) is never shaded here
            shade_raster=None if self.world.has_orbital_image else self.shade_raster,
        )
        sun = self.world_cfg.sun
        extra = {
            "config_hash": digest,
            "zone": zone,
            "sun": {"elevation_deg": sun.elevation_deg, "azimuth_deg": sun.azimuth_deg},
        }
        save_image_atomic(zdir / f"{zone}_twin_far.png", products.far_texture)
        products.far_geo.save(zdir / f"{zone}_twin_far.json", extra)
        save_npy_atomic(zdir / f"{zone}_twin_dem.npy", products.dem_m)
        products.dem_geo.save(zdir / f"{zone}_twin_dem.json", {**extra, "unit": "m"})
        save_image_atomic(zdir / f"{zone}_orbital.png", orbital)
        geo.save(zdir / f"{zone}_orbital.json", extra)  # last: it stamps the zone complete

    def rover_terrain(self, zone: str, sun: Any, xy: tuple[float, float] | None = None):
        """The rover terrain with normals and cast shadows for ``sun`` that renders ``xy``.

        Whole zone (``rover_blocks`` unset): one fine layer over the whole zone (plus the
        near-field reach) and one far layer, evaluated once per zone: shading a few-Mpx layer
        per location cost ~1 s, more than the render itself. It is shaded once per sun (a sun
        group's shards come one after another); only the last zone and sun are kept.
        Block-wise: the prepared block holding ``xy`` (see :meth:`rover_block`).
        """
        if self.cfg.rover_blocks is not None:
            if xy is None:
                raise InputError("rover_blocks is set: rover_terrain needs the location (x, y)")
            from planet_nn.data.blocks import block_of

            side = self.cfg.rover_blocks.side_m
            return self.rover_block(zone, sun, block_of(self.location_area(zone), side, *xy))
        key = (zone, sun.elevation_deg, sun.azimuth_deg)
        if key not in self._rover_shaded:
            from planet_nn.render.surface import prepare_terrain

            t0 = time.perf_counter()
            self._rover_shaded.clear()  # free the last sun's fields before computing the next
            self._rover_shaded[key] = prepare_terrain(
                self._rover_layers(zone), sun, self.render_api.rover_cfg
            )
            self.terrain_seconds += time.perf_counter() - t0
        return self._rover_shaded[key]

    def _rover_layers(self, zone: str):
        """The zone's rover RasterStack (near + far layer), evaluated once per zone."""
        if zone not in self._rover_stack:
            from planet_nn.base.raster import RasterStack

            self._rover_stack.clear()
            rc, bounds = self.world_cfg.rover, self.location_bounds(zone)
            near = self._layer(bounds, rc.near_half_m, rc.near_res_m, progress=self.progress)
            far = self._layer(bounds, rc.far_half_m, rc.far_res_m)
            self._rover_stack[zone] = RasterStack([near, far])
        return self._rover_stack[zone]

    def _layer(self, bounds: tuple, margin_m: float, res_m: float, progress: bool = False):
        """World raster of ``bounds`` grown by ``margin_m`` (clipped to the world) at ``res_m``."""
        from planet_nn.data.blocks import clipped, grown
        from planet_nn.world.twin import snapped_geo

        geo = snapped_geo(clipped(grown(bounds, margin_m), self.world.bounds), res_m)
        return self.world.raster(geo, progress=progress)

    def rover_block(self, zone: str, sun: Any, block: tuple[int, int]):
        """Block ``block`` (column, row) of ``zone`` as a ShadedTerrain for ``sun`` (LRU-cached).

        Near layer: the block plus ``rover_blocks.overlap_m`` (default ``rover.near_half_m``)
        on every side, within the whole-zone layer (the zone plus ``rover.near_half_m``), so
        every point within the near-field reach of a location in the block is in it; its cast shadows
        computed on a window grown towards the sun by the shadow reach (the world's relief
        over tan(elevation), at most ``rover_blocks.shadow_cap_m``) and cropped back. Far
        layer: the block plus ``rover.far_half_m``, as the whole-zone far layer is for the zone.
        """
        key = _piece_key(zone, sun, block)
        if key in self._rover_shaded:
            self._rover_shaded[key] = self._rover_shaded.pop(key)  # most recently used last
            return self._rover_shaded[key]
        from planet_nn.base.raster import Raster, RasterStack
        from planet_nn.data import blocks
        from planet_nn.render.surface import ShadedTerrain, prepare_terrain
        from planet_nn.world.twin import snapped_geo

        while len(self._rover_shaded) >= self.cfg.rover_blocks.cache:  # free before computing
            self._rover_shaded.pop(next(iter(self._rover_shaded)))
        t0 = time.perf_counter()
        rc, opts = self.world_cfg.rover, self.cfg.rover_blocks
        cell = blocks.block_bounds(self.location_area(zone), opts.side_m, block)
        reach = blocks.shadow_reach_m(self.world.max_relief_m(), sun.elevation_deg, opts.shadow_cap_m)
        overlap = rc.near_half_m if opts.overlap_m is None else max(opts.overlap_m, rc.near_half_m)
        zone_layer = blocks.clipped(blocks.grown(self.zone_bounds(zone), rc.near_half_m), self.world.bounds)
        view = blocks.clipped(blocks.grown(cell, overlap), zone_layer)
        shade_geo = snapped_geo(
            blocks.clipped(blocks.towards_sun(view, reach, sun.azimuth_deg), self.world.bounds), rc.near_res_m
        )
        near_geo = snapped_geo(view, rc.near_res_m)
        if opts.far_side_m is None:
            far = self._layer(cell, rc.far_half_m, rc.far_res_m)
            shaded = prepare_terrain(
                RasterStack([self.world.raster(shade_geo), far]), sun, self.render_api.rover_cfg
            )
        else:
            wide = prepare_terrain(self.world.raster(shade_geo), sun, self.render_api.rover_cfg)
            shared = self._far_block(zone, sun, self._far_cell(block))
            shaded = ShadedTerrain(
                [wide.layers[0], shared.layers[0]], [wide.fields[0], shared.fields[0]], False
            )
        # crop the shading window to the near layer: the same lattice, so an index window
        i0 = round((shade_geo.y_max_m - near_geo.y_max_m) / rc.near_res_m)
        j0 = round((near_geo.x_min_m - shade_geo.x_min_m) / rc.near_res_m)
        rows = slice(i0, i0 + near_geo.height_px)
        cols = slice(j0, j0 + near_geo.width_px)
        wide = shaded.layers[0]
        fields = [shaded.fields[0][:, rows, cols].clone(), shaded.fields[1]]
        near = Raster(wide.height_m[rows, cols].clone(), fields[0][0], near_geo)  # albedo: channel 0
        layers = [near, shaded.layers[1]]
        self._rover_shaded[key] = ShadedTerrain(layers=layers, fields=fields, shading_baked=False)
        self.blocks_prepared += 1
        self.terrain_seconds += time.perf_counter() - t0
        return self._rover_shaded[key]

    def _far_cell(self, block: tuple[int, int]) -> tuple[int, int]:
        """The far square (column, row) holding ``block``: squares of far_group x far_group blocks."""
        k = self.cfg.rover_blocks.far_group
        return block[0] // k, block[1] // k

    def _far_block(self, zone: str, sun: Any, far_cell: tuple[int, int]):
        """The shaded far layer of square ``far_cell`` (side ``rover_blocks.far_side_m``) of
        ``zone`` grown by ``rover.far_half_m``: one for all the blocks inside it, one square at a time."""
        key = _piece_key(zone, sun, far_cell)
        if self._far_shaded is None or self._far_shaded[0] != key:
            from planet_nn.data import blocks
            from planet_nn.render.surface import prepare_terrain

            # free the last square and the cached blocks that hold it, so that one far layer
            # is alive at a time (blocks come square by square: they are not needed again soon)
            for old in [b for b in self._rover_shaded if (*b[:3], self._far_cell(b[3])) != key]:
                del self._rover_shaded[old]
            self._far_shaded = None
            rc, side = self.world_cfg.rover, self.cfg.rover_blocks.far_side_m
            square = blocks.block_bounds(self.location_area(zone), side, far_cell)
            far = self._layer(square, rc.far_half_m, rc.far_res_m)
            self._far_shaded = (key, prepare_terrain(far, sun, self.render_api.rover_cfg))
        return self._far_shaded[1]

    def location_pose(self, zone: str, loc_id: int) -> tuple[float, float, float, int]:
        """(x, y, yaw_rad, artefact seed) of a location: uniform in the zone less the margin,
        or with ``rover_blocks`` uniform in its block of the stratified placement (see
        :mod:`planet_nn.data.blocks`). A pure function of (config, zone, id) either way.
        A place where no rover may stand (``world.keep_out``: a DTM world's pit) is redrawn
        from the location's next stream; a block the keep-out fills hands over to the zone."""
        if self.cfg.rover_blocks is None:
            cell, margin = self.location_bounds(zone), None
        else:
            from planet_nn.data.blocks import placement_cell
            from planet_nn.data.plan import zone_bases

            k = loc_id - zone_bases(self.cfg)[zone]
            area, side = self.location_area(zone), self.cfg.rover_blocks.side_m
            cell = placement_cell(area, side, k, self.cfg.zones[zone], self.cfg.rover_blocks.far_group)
            margin = 0.0
        for attempt in range(_REDRAWS):
            if attempt == _REDRAWS // 2:  # the block is (nearly) all keep-out: draw anywhere
                cell, margin = self.location_bounds(zone), None
            pose = location_pose(self.cfg, cell, zone, loc_id, margin, attempt)
            if not self.world.keep_out(pose[0], pose[1]):
                return pose
        raise InputError(f"no place a rover may stand found for location {loc_id} of zone {zone!r}")

    def location_area(self, zone: str) -> tuple[float, float, float, float]:
        """Where the zone's locations lie: :meth:`location_bounds` less ``location_margin_m``
        (the block grid's area)."""
        x0, y0, x1, y1 = self.location_bounds(zone)
        m = self.cfg.location_margin_m
        return (x0 + m, y0 + m, x1 - m, y1 - m)

    def _visit_order(self, blocks_of: list) -> list[int]:
        """Indices of the locations in the order they render: block by block when blocks are on
        (``blocks_of``: each location's block, from :meth:`_blocks_of`)."""
        if self.cfg.rover_blocks is None:
            return list(range(len(blocks_of)))
        from planet_nn.data.blocks import visit_order

        return visit_order(blocks_of, self.cfg.rover_blocks.far_group)

    def zone_products(self, root: Path, zone: str):
        """The zone's TwinProducts from the zone files (orbital map, DEM, far texture); one
        zone at a time, as its shards come one after another."""
        if zone not in self._zone_cache:
            self._zone_cache.clear()
            self._twin_whole = self._twin_far = self._twin_window = None
            self._zone_cache[zone] = load_twin_products(root, zone)
        return self._zone_cache[zone]

    def twin_for_block(self, root: Path, zone: str, block: tuple[int, int] | None):
        """The twin world that renders the locations of ``block`` (a RasterStack, baked).

        ``rover_blocks.twin_overlap_m`` unset (or no block): the zone's whole twin, built once.
        Set: the window of the orbital-resolution layer over the block plus that margin, on the
        layer's own lattice, over the zone's far layer (built once); one window at a time.
        """
        from planet_nn.world import twin as tw

        products = self.zone_products(root, zone)
        overlap = None if self.cfg.rover_blocks is None else self.cfg.rover_blocks.twin_overlap_m
        if overlap is None or block is None:
            if self._twin_whole is None:
                self._twin_whole = tw.twin_raster(products, self.device)
            return self._twin_whole
        from planet_nn.base.raster import RasterStack
        from planet_nn.data import blocks

        key = (zone, block)
        if self._twin_window is None or self._twin_window[0] != key:
            self._twin_window = None  # free the last window before making the next
            if self._twin_far is None:
                self._twin_far = tw.twin_far_layer(products).to(self.device)
            cell = blocks.block_bounds(self.location_area(zone), self.cfg.rover_blocks.side_m, block)
            near = tw.twin_near_layer(products, blocks.grown(cell, overlap)).to(self.device)
            self._twin_window = (key, RasterStack([near, self._twin_far]))
        return self._twin_window[1]

    def _free_blocks_but(self, zone: str, sun: Any, block: tuple[int, int]) -> None:
        """Free the prepared rover blocks other than ``block`` of (zone, sun).

        A shard visits its blocks one after another, each once, so a block it has left is
        done with; the next shard starts in the block this one ended in, or in a new one.
        Keeping only the block being entered holds one block's fields at a time.
        """
        keep = _piece_key(zone, sun, block)
        for key in [k for k in self._rover_shaded if k != keep]:
            del self._rover_shaded[key]

    # --------------------------------------------------------------- locations

    def render_shard(self, root: Path, job: ShardJob) -> dict[str, np.ndarray]:
        """Every array of one shard (see ZoneArrays), rendered location by location."""
        import cv2

        products = self.zone_products(root, job.zone)
        orbital_map, geo = products.near_texture, products.near_geo
        zone = self.world.zones[job.zone]
        ids = np.arange(job.first_id, job.first_id + job.count, dtype=np.int64)
        poses = [self.location_pose(job.zone, int(i)) for i in ids]
        out: dict[str, list] = {k: [] for k in ("views", "topdown", "orbital", "z_m")}
        S = self.cfg.image_px
        sun = rover_sun(self.cfg, self.world_cfg.sun, job.zone, job.shard)  # the shard's sun group
        for x, y, _, _ in poses:
            # zones never leak: a location (and its whole square) lies inside its zone
            if not bool(zone.contains(x, y)):  # not an `assert`: it must hold under python -O too
                raise AssertionError(f"location {job.zone} ({x:.2f}, {y:.2f}) m lies outside its zone")
        blocks_of = self._blocks_of(job.zone, poses)
        order = self._visit_order(blocks_of)
        rover = [None] * len(poses)
        for k in order:  # block by block: each block prepared once
            x, y, yaw, art_seed = poses[k]
            if blocks_of[k] is not None:
                self._free_blocks_but(job.zone, sun, blocks_of[k])
            # no local name holds the terrain: the last block (and, entering a new far square,
            # the last square's ~0.1 GB) is freed before the next one is prepared
            rover[k] = self.render_api.rover(
                self.rover_terrain(job.zone, sun, (x, y)), x, y, yaw, art_seed, sun
            )
        for (x, y, _, _), (views, topdown, z) in zip(poses, rover, strict=True):
            out["views"].append(views)
            out["topdown"].append(topdown)
            out["z_m"].append(z)
            i, j = geo.xy_to_ij(x, y)
            out["orbital"].append(cv2.getRectSubPix(orbital_map, (S, S), (float(j), float(i))))
        xy = np.array([(p[0], p[1]) for p in poses], dtype=np.float64)
        yaw = np.array([p[2] for p in poses], dtype=np.float64)
        return {
            "index": ids,
            "xy_m": xy,
            "z_m": np.array(out["z_m"], dtype=np.float64),
            "yaw_rad": yaw,
            "views": np.stack(out["views"]),
            "topdown": np.stack(out["topdown"]),
            "orbital": np.stack(out["orbital"]),
            "twin_views": self._twin_views(root, job.zone, xy, yaw, blocks_of, order),
            "sun_rad": np.tile(
                [math.radians(sun.elevation_deg), math.radians(sun.azimuth_deg)], (len(ids), 1)
            ),
        }

    def _blocks_of(self, zone: str, poses: list) -> list[tuple[int, int] | None]:
        """The rover block of each pose (None for each when ``rover_blocks`` is unset)."""
        if self.cfg.rover_blocks is None:
            return [None] * len(poses)
        from planet_nn.data.blocks import block_of

        area, side = self.location_area(zone), self.cfg.rover_blocks.side_m
        return [block_of(area, side, p[0], p[1]) for p in poses]

    def _twin_views(self, root: Path, zone: str, xy: np.ndarray, yaw: np.ndarray, blocks_of, order):
        """Twin-world views (L, V, H, W) uint8 of the locations ``xy`` (L, 2), in their order.

        Rendered ``twin_batch`` at a time from the twin of each location's block (the whole
        twin unless ``rover_blocks.twin_overlap_m`` is set); a view's pixels do not depend on
        which locations share its batch.
        """
        per_block = self.cfg.rover_blocks is not None and self.cfg.rover_blocks.twin_overlap_m is not None
        groups: list[tuple[Any, list[int]]] = []
        for k in order:
            block = blocks_of[k] if per_block else None
            if not groups or groups[-1][0] != block:
                groups.append((block, []))
            groups[-1][1].append(k)
        views: list = [None] * len(xy)
        for block, members in groups:
            twin = self.twin_for_block(root, zone, block)
            for s in range(0, len(members), self.cfg.twin_batch):
                idx = members[s : s + self.cfg.twin_batch]
                # the twin's texture is the orbital map: it is lit (baked) by the orbital sun
                batch = self.render_api.twin(twin, xy[idx], yaw[idx], self.world_cfg.sun)
                for k, v in zip(idx, batch, strict=True):
                    views[k] = v
        return np.stack(views)


def _piece_key(zone: str, sun: Any, cell: tuple[int, int]) -> tuple:
    """The cache key of a rover block or far square ``cell`` of ``zone`` shaded under ``sun``:
    (zone, sun elevation, sun azimuth in degrees, cell)."""
    return zone, sun.elevation_deg, sun.azimuth_deg, cell


def _sensor_geo(geo: Any, scale: float):
    """The grid of a sensor with pixels ``scale`` x those of ``geo``, covering ``geo``."""
    from planet_nn.base.mapgeo import MapGeo

    res = geo.res_m * scale
    return MapGeo(
        x_min_m=geo.x_min_m,
        y_max_m=geo.y_max_m,
        res_m=res,
        width_px=math.ceil(geo.width_px / scale),
        height_px=math.ceil(geo.height_px / scale),
    )
