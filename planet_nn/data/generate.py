"""``planet-nn generate``: render a LUNA-style dataset into shards (thesis 4.3.2.1, 4.4.1).

For random locations in each zone it renders the rig's 4 rover views (with camera
artefacts), the metadata (x, y, z, yaw; sun and camera in ``config.yaml``/``rig.yaml``), the
views reprojected top-down, the orbital crop of the same square, and the twin world's 4 views
at the same place. Pairs are chosen later by the loaders, as the thesis did.

Usage::

    planet-nn generate --config configs/data/luna_tiny.yaml --out DATA [--workers N]
        [--shard K/N] [--zone NAME ...] [key=value ...]

Layout on disk: see :mod:`planet_nn.data.shards` (config.yaml, world.yaml, rig.yaml,
manifest.json or manifest.K-of-N.json, zones/, <zone>/shard_<k:05d>.npz).

Determinism and resume:

- zone ``Z``'s locations have ids ``base(Z) .. base(Z) + count - 1`` (``base`` is the sum of
  the counts of the zones listed before it); a location's position, heading and artefact
  noise are a pure function of (seed, zone, id), so shard ``k`` of a zone always holds the
  same locations whatever the workers or machines;
- shards are numbered globally (zones in config order, shards in order); ``--shard K/N``
  renders those whose number % N == K and records them in ``manifest.K-of-N.json``, so
  folders of several machines copied together form one dataset (manifests merge on load);
- a shard is complete when its manifest lists it with a matching sha256; a rerun renders
  only the others (nothing duplicated, nothing lost). Shards and manifests are written
  atomically, so a killed run never leaves a half shard under its real name;
- ``--workers N`` renders shards in N spawned processes (1 torch thread each); the main
  process alone writes the manifest.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing as mp
import time
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.data import shards
from planet_nn.data.config import DataConfig
from planet_nn.errors import ConfigError, DataError, InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, help="data config YAML, e.g. configs/data/luna_tiny.yaml")
    parser.add_argument("--out", required=True, help="dataset folder (created; a rerun resumes)")
    parser.add_argument("--workers", type=int, default=1, help="processes rendering shards (default 1)")
    parser.add_argument(
        "--shard", default=None, metavar="K/N", help="render only shards with number %% N == K"
    )
    parser.add_argument("--zone", action="append", default=None, help="only this zone (repeatable)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("overrides", nargs="*", help="config overrides key=value, e.g. shard_size=10")


def parse_part(text: str | None) -> tuple[int, int] | None:
    """``"K/N"`` -> (K, N); None stays None. N >= 1 and 0 <= K < N, else an InputError."""
    if text is None:
        return None
    try:
        k_s, n_s = text.split("/")
        k, n = int(k_s), int(n_s)
    except ValueError:
        raise InputError(f"--shard must look like K/N with integers, e.g. 0/4; got {text!r}") from None
    if n < 1:
        raise InputError(f"--shard {text}: the shard count N must be at least 1")
    if not 0 <= k < n:
        raise InputError(f"--shard {text}: K must be in 0..{n - 1} (shards are numbered from 0)")
    return k, n


# ----------------------------------------------------------------------------- the plan


@dataclasses.dataclass(frozen=True)
class ShardJob:
    zone: str  # zone name
    shard: int  # shard number within the zone
    number: int  # global shard number (for --shard K/N)
    first_id: int  # first location id
    count: int  # locations in this shard


def zone_bases(cfg: DataConfig) -> dict[str, int]:
    """First location id of each zone: ids are unique across the dataset."""
    bases, total = {}, 0
    for name, count in cfg.zones.items():
        bases[name] = total
        total += count
    return bases


def all_jobs(cfg: DataConfig) -> list[ShardJob]:
    """Every shard of the dataset, in global order."""
    jobs, number = [], 0
    bases = zone_bases(cfg)
    for zone, count in cfg.zones.items():
        for k in range(math.ceil(count / cfg.shard_size)):
            first = k * cfg.shard_size
            n = min(cfg.shard_size, count - first)
            jobs.append(ShardJob(zone, k, number, bases[zone] + first, n))
            number += 1
    return jobs


def location_rng(seed: int, zone: str, loc_id: int) -> np.random.Generator:
    """The random stream of one location: a pure function of (seed, zone, id)."""
    return np.random.default_rng([int(seed), zlib.crc32(zone.encode()), int(loc_id)])


def location_pose(cfg: DataConfig, zone_bounds: tuple[float, float, float, float], zone: str, loc_id: int):
    """(x, y, yaw_rad, artefact seed) of a location, uniform in the zone less the margin."""
    x0, y0, x1, y1 = zone_bounds
    m = cfg.location_margin_m
    if x1 - x0 <= 2 * m or y1 - y0 <= 2 * m:
        raise ConfigError(
            f"location_margin_m={m} leaves no room in zone '{zone}' of {x1 - x0:g} x {y1 - y0:g} m"
        )
    rng = location_rng(cfg.seed, zone, loc_id)
    x = rng.uniform(x0 + m, x1 - m)
    y = rng.uniform(y0 + m, y1 - m)
    yaw = rng.uniform(0.0, 2 * math.pi) if cfg.random_yaw else 0.0
    return float(x), float(y), float(yaw), int(rng.integers(0, 2**62))


# ----------------------------------------------------------------------------- run


def run(args: argparse.Namespace) -> int:
    from planet_nn.config import load_config

    part = parse_part(args.shard)
    if args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    cfg = load_config(DataConfig, args.config, args.overrides)
    root = Path(args.out)
    summary = generate(cfg, root, workers=args.workers, part=part, zones=args.zone, progress=not args.quiet)
    print(
        f"{summary['rendered_locations']} locations in {summary['rendered_shards']} shards rendered, "
        f"{summary['skipped_shards']} already complete, in {summary['seconds']:.1f} s -> {root}"
    )
    return 0


def generate(
    cfg: DataConfig,
    root: Path,
    workers: int = 1,
    part: tuple[int, int] | None = None,
    zones: list[str] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Render (or complete) the dataset of ``cfg`` in ``root``; returns a summary dict."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    pipe = LunaPipeline(cfg, progress=progress)
    selected = list(cfg.zones) if not zones else zones
    for z in selected:
        if z not in cfg.zones:
            raise InputError(f"zone '{z}' is not in the config's zones {list(cfg.zones)}")
    pipe.check_zones(list(cfg.zones))
    digest = pipe.config_hash()
    prepare_root(root, pipe, digest)
    name = shards.manifest_name(part)
    manifest = load_own_manifest(root, name, digest)
    merged = shards.read_manifests(root) if shards.manifest_files(root) else shards.new_manifest(digest)
    for zone in selected:  # zone files are listed (sha256) in the manifest like the shards
        pipe.ensure_zone_files(root, zone, digest, merged)
        manifest.setdefault("files", {}).update(shards.zone_file_hashes(root, zone))
    shards.write_json_atomic(root / name, manifest)
    t_zones = time.perf_counter()

    todo, skipped = [], 0
    for job in all_jobs(cfg):
        if job.zone not in selected or (part is not None and job.number % part[1] != part[0]):
            continue
        entry = merged["shards"].get(shards.shard_key(job.zone, job.shard))
        if entry is not None and shards.check_entry(root, entry) is None:
            manifest["shards"].setdefault(shards.shard_key(job.zone, job.shard), entry)
            skipped += 1
            continue
        todo.append(job)

    bar = tqdm(total=sum(j.count for j in todo), unit="loc", desc="generate", disable=not progress)
    done_locations = 0
    for entry in _render_all(cfg, root, todo, workers, pipe):
        shards.update_manifest(root, name, manifest, entry)
        done_locations += entry["locations"]
        bar.update(entry["locations"])
    bar.close()
    return {
        "rendered_locations": done_locations,
        "rendered_shards": len(todo),
        "skipped_shards": skipped,
        "seconds": time.perf_counter() - t0,
        "zone_seconds": t_zones - t0,
        "render_seconds": time.perf_counter() - t_zones,
    }


def prepare_root(root: Path, pipe: Any, digest: str) -> None:
    """Refuse a folder holding another configuration's dataset; write the resolved configs."""
    from planet_nn.fileio import write_json_atomic

    root.mkdir(parents=True, exist_ok=True)
    for path in shards.manifest_files(root):
        m = shards.read_manifest_file(path)
        if m["config_hash"] != digest:
            raise DataError(
                f"{root} holds a dataset of another configuration (hash {m['config_hash']}, this "
                f"config is {digest}); choose another --out or delete that folder"
            )
    stamp = root / "dataset.json"
    if stamp.is_file():
        import json

        old = json.loads(stamp.read_text()).get("config_hash")
        if old != digest:
            raise DataError(
                f"{root} holds a dataset of another configuration (hash {old}, this config is "
                f"{digest}); choose another --out or delete that folder"
            )
    elif any(p.name not in ("config.yaml", "world.yaml", "rig.yaml") for p in root.iterdir()):
        if not shards.manifest_files(root):
            raise DataError(f"{root} is not empty and holds no planet_nn dataset; choose an empty --out")
    pipe.save_configs(root)
    write_json_atomic(stamp, {"config_hash": digest, "version": shards.DATASET_VERSION})


def load_own_manifest(root: Path, name: str, digest: str) -> dict[str, Any]:
    path = root / name
    if path.is_file():
        return shards.read_manifest_file(path)
    return shards.new_manifest(digest)


# ----------------------------------------------------------------------------- workers

_WORKER: dict[str, Any] = {}


def _worker_init(cfg_dict: dict[str, Any], root: str, threads: int, progress: bool) -> None:
    import torch

    from planet_nn.config import from_dict

    torch.set_num_threads(threads)
    _WORKER["pipe"] = LunaPipeline(from_dict(DataConfig, cfg_dict), progress=progress)
    _WORKER["root"] = Path(root)


def _worker_render(job: ShardJob) -> dict[str, Any]:
    return render_and_write(_WORKER["pipe"], _WORKER["root"], job)


def render_and_write(pipe: Any, root: Path, job: ShardJob) -> dict[str, Any]:
    """Render one shard, write it atomically and return its manifest entry."""
    arrays = pipe.render_shard(root, job)
    rel = shards.shard_relpath(job.zone, job.shard)
    sha = shards.write_shard(root / rel, arrays)
    return dict(
        path=rel,
        sha256=sha,
        locations=int(len(arrays["index"])),
        zone=job.zone,
        shard=job.shard,
        number=job.number,
        first_id=job.first_id,
    )


def _render_all(cfg: DataConfig, root: Path, jobs: list[ShardJob], workers: int, pipe: Any):
    """Yield manifest entries as shards finish (in order for 1 worker, as ready otherwise)."""
    if not jobs:
        return
    if workers == 1:
        for job in jobs:
            yield render_and_write(pipe, root, job)
        return
    from planet_nn.config import to_dict

    ctx = mp.get_context("spawn")
    with ctx.Pool(
        workers, initializer=_worker_init, initargs=(to_dict(cfg), str(root), 1, pipe.progress)
    ) as pool:
        yield from pool.imap_unordered(_worker_render, jobs)


# ----------------------------------------------------------------------------- the pipeline


class LunaPipeline:
    """Everything needed to render one location: world, rig, twin worlds and configs.

    Built once per process; zone products (orbital map, twin) are loaded lazily per zone.
    """

    def __init__(self, cfg: DataConfig, progress: bool = True) -> None:
        import torch

        from planet_nn.config import load_config, read_yaml
        from planet_nn.data.config import resolve_path
        from planet_nn.world.config import WorldConfig
        from planet_nn.world.terrain import World

        self.cfg = cfg
        self.device = torch.device(cfg.device)
        self.world_path = resolve_path(cfg.world, "world config")
        self.world_cfg = load_config(WorldConfig, self.world_path, cfg.world_overrides)
        self.world = World(self.world_cfg)
        self.rig_path = resolve_path(cfg.rig, "rig config")
        self.rig_dict = read_yaml(self.rig_path)
        self.render_api = _RenderAPI(self.rig_path, cfg)
        self._zone_cache: dict[str, Any] = {}
        self._rover_cache: dict[str, Any] = {}  # zone -> prepared ShadedTerrain (one at a time)
        self.progress = progress  # the terrain-tile bars of rover_terrain (generate --quiet: none)

    # --------------------------------------------------------------- identity

    def resolved(self) -> dict[str, Any]:
        from planet_nn.config import to_dict

        return {
            "data": to_dict(self.cfg),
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

        from planet_nn.config import save_config
        from planet_nn.fileio import atomic_open

        save_config(self.cfg, root / "config.yaml")
        r = self.resolved()
        for name in ("world", "rig"):
            with atomic_open(root / f"{name}.yaml", "w") as f:
                yaml.safe_dump(r[name], f, sort_keys=False)

    def check_zones(self, names: list[str]) -> None:
        for name in names:
            if name not in self.world.zones:
                raise InputError(
                    f"zone '{name}' does not exist in the world {self.world_path}; its zones are "
                    f"{sorted(self.world.zones)}"
                )

    def zone_bounds(self, zone: str) -> tuple[float, float, float, float]:
        z = self.world.zones[zone]
        return _zone_bounds(z)

    # --------------------------------------------------------------- zone products

    def orbital_geo(self, zone: str):
        from planet_nn.world.twin import snapped_geo

        x0, y0, x1, y1 = self.zone_bounds(zone)
        m = self.cfg.orbital_margin_m
        return snapped_geo((x0 - m, y0 - m, x1 + m, y1 + m), self.cfg.orbital_res_m)

    def render_orbital(self, geo) -> np.ndarray:
        from planet_nn.world.orbital import render_orbital

        w = self.world_cfg
        image = render_orbital(self.world, geo, w.sun, w.orbital, w.seed, w.photometry, progress=False)
        return self._as_uint8(np.asarray(image))

    def shade_raster(self, raster: Any) -> np.ndarray:
        """The orbital image of an already evaluated raster (no tiling, no halo)."""
        from planet_nn.world.orbital import render_orbital_raster

        w = self.world_cfg
        image = render_orbital_raster(raster, w.sun, w.orbital, w.seed, w.photometry, w.albedo.base)
        return self._as_uint8(np.asarray(image))

    def _as_uint8(self, image: np.ndarray) -> np.ndarray:
        if image.dtype != np.uint8:  # 12-bit sensors: the dataset stores uint8 grey (ZoneArrays)
            bits = self.world_cfg.orbital.bits
            image = np.round(image.astype(np.float32) * (255.0 / (2**bits - 1))).astype(np.uint8)
        return image

    def ensure_zone_files(self, root: Path, zone: str, digest: str, manifest: dict | None = None) -> None:
        """Write DATA/zones/<zone>_* unless present, stamped with this config's hash and
        matching the sha256 that ``manifest`` lists for them."""
        import json

        from planet_nn.fileio import save_image_atomic
        from planet_nn.world.twin import build_twin_products

        zdir = root / "zones"
        names = [root / rel for rel in shards.zone_relpaths(zone)]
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
            shade_raster=self.shade_raster,
        )
        extra = {"config_hash": digest, "zone": zone, "sun": _sun_dict(self.world_cfg.sun)}
        save_image_atomic(zdir / f"{zone}_twin_far.png", products.far_texture)
        products.far_geo.save(zdir / f"{zone}_twin_far.json", extra)
        _save_npy_atomic(zdir / f"{zone}_twin_dem.npy", products.dem_m)
        products.dem_geo.save(zdir / f"{zone}_twin_dem.json", {**extra, "unit": "m"})
        save_image_atomic(zdir / f"{zone}_orbital.png", orbital)
        geo.save(zdir / f"{zone}_orbital.json", extra)  # last: it stamps the zone complete

    def rover_terrain(self, zone: str):
        """The zone's rover terrain with normals and cast shadows, prepared once per process.

        One fine layer over the whole zone (plus the near-field reach) and one far layer over
        the world: shading a few-Mpx layer per location cost ~1 s, more than the render itself.
        Only the last zone is kept, so memory holds one zone's fields at a time.
        """
        if zone not in self._rover_cache:
            from planet_nn.base.raster import RasterStack
            from planet_nn.render.surface import prepare_terrain
            from planet_nn.world.twin import snapped_geo

            self._rover_cache.clear()
            rc, (wx0, wy0, wx1, wy1) = self.world_cfg.rover, self.world.bounds
            x0, y0, x1, y1 = self.zone_bounds(zone)

            def clipped(half_m: float) -> tuple[float, float, float, float]:
                return (
                    max(wx0, x0 - half_m),
                    max(wy0, y0 - half_m),
                    min(wx1, x1 + half_m),
                    min(wy1, y1 + half_m),
                )

            near = self.world.raster(
                snapped_geo(clipped(rc.near_half_m), rc.near_res_m), progress=self.progress
            )
            far = self.world.raster(snapped_geo(clipped(rc.far_half_m), rc.far_res_m))
            stack = RasterStack([near, far])
            self._rover_cache[zone] = prepare_terrain(stack, self.world_cfg.sun, self.render_api.rover_cfg)
        return self._rover_cache[zone]

    def zone_products(self, root: Path, zone: str):
        """(orbital map, its MapGeo, twin RasterStack) of a zone, from the zone files."""
        if zone not in self._zone_cache:
            from planet_nn.world.twin import twin_raster

            products = load_twin_products(root, zone)
            self._zone_cache[zone] = (
                products.near_texture,
                products.near_geo,
                twin_raster(products, self.device),
            )
        return self._zone_cache[zone]

    # --------------------------------------------------------------- locations

    def render_shard(self, root: Path, job: ShardJob) -> dict[str, np.ndarray]:
        """Every array of one shard (see ZoneArrays), rendered location by location."""
        import cv2

        orbital_map, geo, twin = self.zone_products(root, job.zone)
        bounds = self.zone_bounds(job.zone)
        zone = self.world.zones[job.zone]
        ids = np.arange(job.first_id, job.first_id + job.count, dtype=np.int64)
        poses = [location_pose(self.cfg, bounds, job.zone, int(i)) for i in ids]
        out: dict[str, list] = {k: [] for k in ("views", "topdown", "orbital", "z_m")}
        S = self.cfg.image_px
        for x, y, yaw, art_seed in poses:
            # zones never leak: a location (and its whole square) lies inside its zone
            if not bool(zone.contains(x, y)):  # not an `assert`: it must hold under python -O too
                raise AssertionError(f"location {job.zone} ({x:.2f}, {y:.2f}) m lies outside its zone")
            views, topdown, z = self.render_api.rover(
                self.rover_terrain(job.zone), x, y, yaw, art_seed, self.world_cfg.sun
            )
            out["views"].append(views)
            out["topdown"].append(topdown)
            out["z_m"].append(z)
            i, j = geo.xy_to_ij(x, y)
            out["orbital"].append(cv2.getRectSubPix(orbital_map, (S, S), (float(j), float(i))))
        xy = np.array([(p[0], p[1]) for p in poses], dtype=np.float64)
        yaw = np.array([p[2] for p in poses], dtype=np.float64)
        twin_views = []
        for s in range(0, len(ids), self.cfg.twin_batch):
            sl = slice(s, s + self.cfg.twin_batch)
            twin_views.append(self.render_api.twin(twin, xy[sl], yaw[sl], self.world_cfg.sun))
        sun = self.world_cfg.sun
        return {
            "index": ids,
            "xy_m": xy,
            "z_m": np.array(out["z_m"], dtype=np.float64),
            "yaw_rad": yaw,
            "views": np.stack(out["views"]),
            "topdown": np.stack(out["topdown"]),
            "orbital": np.stack(out["orbital"]),
            "twin_views": np.concatenate(twin_views),
            "sun_rad": np.tile(
                [math.radians(sun.elevation_deg), math.radians(sun.azimuth_deg)], (len(ids), 1)
            ),
        }


def load_twin_products(root: str | Path, zone: str):
    """A zone's twin-world products from a dataset folder (for search and the loaders)."""
    import cv2

    from planet_nn.base.mapgeo import MapGeo
    from planet_nn.world.twin import TwinProducts

    shards.check_zone_files(root, zone)
    zdir = Path(root) / "zones"

    def image(name: str) -> np.ndarray:
        img = cv2.imread(str(zdir / name), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise DataError(f"{zdir / name} is missing or unreadable; rerun 'planet-nn generate'")
        return img

    try:
        dem = np.load(zdir / f"{zone}_twin_dem.npy", allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise DataError(f"{zdir}/{zone}_twin_dem.npy is missing or unreadable ({exc})") from None
    return TwinProducts(
        dem_m=dem,
        dem_geo=MapGeo.load(zdir / f"{zone}_twin_dem.json"),
        near_texture=image(f"{zone}_orbital.png"),
        near_geo=MapGeo.load(zdir / f"{zone}_orbital.json"),
        far_texture=image(f"{zone}_twin_far.png"),
        far_geo=MapGeo.load(zdir / f"{zone}_twin_far.json"),
    )


def load_twin(root: str | Path, zone: str, device: str = "cpu"):
    """The twin world (RasterStack, shading baked) of a dataset's zone."""
    from planet_nn.world.twin import twin_raster

    return twin_raster(load_twin_products(root, zone), device)


def _zone_bounds(z: Any) -> tuple[float, float, float, float]:
    if hasattr(z, "bounds"):
        return tuple(float(v) for v in z.bounds)
    return (z.x_min_m, z.y_min_m, z.x_min_m + z.size_m, z.y_min_m + z.size_m)


def _sun_dict(sun: Any) -> dict[str, float]:
    return {"elevation_deg": sun.elevation_deg, "azimuth_deg": sun.azimuth_deg}


def _save_npy_atomic(path: Path, array: np.ndarray) -> None:
    import io

    from planet_nn.fileio import write_bytes_atomic

    buf = io.BytesIO()
    np.save(buf, array)
    write_bytes_atomic(path, buf.getvalue())


# ----------------------------------------------------------------------------- contact sheet


def _label(image: np.ndarray, text: str) -> np.ndarray:
    """``image`` (H, W) uint8 with a black strip above it holding ``text``."""
    import cv2

    strip = np.zeros((22, image.shape[1]), np.uint8)
    cv2.putText(strip, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, 255, 1, cv2.LINE_AA)
    return np.vstack([strip, image])


def contact_sheet(root: str | Path, zone: str, out_png: str | Path, count: int = 3) -> Path:
    """A PNG comparing, at ``count`` locations of a zone, the rover's views (top row of each
    block) with the twin world's views at the same place (bottom row), and the top-down
    reprojection beside its orbital crop."""
    import cv2

    from planet_nn.data.shards import load_zone
    from planet_nn.fileio import save_image_atomic

    za = load_zone(root, zone)
    picks = np.linspace(0, len(za) - 1, min(count, len(za))).round().astype(int)
    names = ("front", "right", "rear", "left")
    blocks = []
    for k in picks:
        hv = za.views.shape[2]
        rover = np.hstack([_label(v, f"rover {n}") for v, n in zip(za.views[k], names, strict=False)])
        twin = np.hstack([_label(v, f"twin {n}") for v, n in zip(za.twin_views[k], names, strict=False)])
        side = 2 * hv + 22
        top = cv2.resize(za.topdown[k], (side, side), interpolation=cv2.INTER_AREA)
        orb = cv2.resize(za.orbital[k], (side, side), interpolation=cv2.INTER_AREA)
        right = np.hstack([_label(top, "top-down (query v0)"), _label(orb, "orbital crop 50 m")])
        left = np.vstack([rover, twin])
        pad = np.zeros((right.shape[0] - left.shape[0], left.shape[1]), np.uint8)
        x, y = za.xy_m[k]
        head = _label(
            np.zeros((0, left.shape[1] + right.shape[1] + 8), np.uint8),
            f"{zone} location {za.index[k]}: x={x:.1f} m, y={y:.1f} m, "
            f"heading {np.degrees(za.yaw_rad[k]):.0f} deg",
        )
        body = np.hstack([np.vstack([left, pad]), np.zeros((right.shape[0], 8), np.uint8), right])
        blocks.append(np.vstack([head, body, np.full((6, body.shape[1]), 80, np.uint8)]))
    return save_image_atomic(out_png, np.vstack(blocks))


class _RenderAPI:
    """The rover renderer, camera artefacts and reprojection (render room), configured once."""

    def __init__(self, rig_path: Path, cfg: DataConfig) -> None:
        from planet_nn.base.camera import load_rig
        from planet_nn.config import from_dict
        from planet_nn.geometry.config import ReprojectConfig
        from planet_nn.render.config import ArtefactConfig, SurfaceRenderConfig

        self.rig = load_rig(rig_path)
        src = "data config"
        if "artefacts" in cfg.render or "device" in cfg.render:
            raise ConfigError("set artefacts and device at the top of the data config, not under render:")
        render = {**cfg.render, "device": cfg.device, "artefacts": cfg.artefacts}
        # rover views get the camera artefacts; twin views are clean renders of orbital products
        self.rover_cfg = from_dict(SurfaceRenderConfig, render, src, "render.")
        self.twin_cfg = dataclasses.replace(self.rover_cfg, artefacts=ArtefactConfig())
        for key in ("square_m", "out_px"):
            if key in cfg.reproject:
                raise ConfigError(
                    f"reproject.{key} is set by the data config's square_m / image_px; remove it"
                )
        reproject = {**cfg.reproject, "square_m": cfg.square_m, "out_px": cfg.image_px}
        self.reproject_cfg = from_dict(ReprojectConfig, reproject, src, "reproject.")

    def rig_dict(self) -> dict[str, Any]:
        from planet_nn.config import to_dict

        return to_dict(self.rig.cfg)

    def rover(self, terrain: Any, x: float, y: float, yaw: float, seed: int, sun: Any):
        """One location's views (4, H, W) uint8, top-down (S, S) uint8 and ground height z.

        ``terrain``: the zone's prepared ShadedTerrain (its cast shadows are for ``sun``).
        """
        import torch

        from planet_nn.geometry.reproject import reproject_to_ground
        from planet_nn.render.surface import render_views

        g = torch.Generator().manual_seed(seed)
        pos = torch.tensor([[x, y]], dtype=torch.float64)
        out = render_views(terrain, pos, self.rig, sun, self.rover_cfg, generator=g, heading_rad=yaw)
        views = out["image"]  # (1, V, H, W) in [0, 1], artefacts applied
        topdown = reproject_to_ground(views, self.rig, self.reproject_cfg, heading_rad=yaw)  # (1, S, S)
        z = float(terrain.height_at(pos[:, 0].float(), pos[:, 1].float())[0])
        return _to_uint8(views[0]), _to_uint8(topdown[0]), z

    def prepare_twin(self, twin: Any, sun: Any):
        from planet_nn.render.surface import prepare_terrain

        return prepare_terrain(twin, sun, self.twin_cfg)

    def twin(self, shaded_twin: Any, xy: np.ndarray, yaw: np.ndarray, sun: Any) -> np.ndarray:
        """Twin-world views (B, V, H, W) uint8 at positions ``xy`` (B, 2) with headings ``yaw``."""
        import torch

        from planet_nn.render.surface import render_views

        pos = torch.as_tensor(xy, dtype=torch.float64)
        out = render_views(shaded_twin, pos, self.rig, sun, self.twin_cfg, heading_rad=torch.as_tensor(yaw))
        return _to_uint8(out["image"])


def _to_uint8(image: Any) -> np.ndarray:
    """A float image tensor in [0, 1] as uint8 numpy (rounded)."""
    import torch

    return (image.detach().float().clamp(0, 1) * 255.0).round().to(torch.uint8).cpu().numpy()
