"""The plan of a dataset: its shards, the random stream and pose of each location, its folder.

- zone ``Z``'s locations have ids ``base(Z) .. base(Z) + count - 1`` (``base`` is the sum of
  the counts of the zones listed before it); a location's position, heading and artefact
  noise are a pure function of (seed, zone, id), so shard ``k`` of a zone always holds the
  same locations whatever the workers or machines;
- the rover's sun is drawn per sun group: group ``g`` of a zone is a contiguous block of its
  shards and its sun a pure function of (seed, zone, g), so the generator shades the rover
  terrain once per group, not per location;
- shards are numbered globally (zones in config order, shards in order), which is what
  ``--shard K/N`` selects on.
"""

from __future__ import annotations

import dataclasses
import json
import math
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.base.sun import SunConfig
from planet_nn.data import shards
from planet_nn.data.config import DataConfig
from planet_nn.errors import ConfigError, DataError

# files a dataset folder may hold before its first manifest is written
CONFIG_FILES = ("config.yaml", "world.yaml", "rig.yaml")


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


def location_rng(seed: int, zone: str, loc_id: int, attempt: int = 0) -> np.random.Generator:
    """The random stream of one location: a pure function of (seed, zone, id); ``attempt`` > 0
    gives the stream of a redraw (a place where no rover may stand was drawn before)."""
    key = [int(seed), zlib.crc32(zone.encode()), int(loc_id)] + ([int(attempt)] if attempt else [])
    return np.random.default_rng(key)


def location_pose(
    cfg: DataConfig,
    zone_bounds: tuple[float, float, float, float],
    zone: str,
    loc_id: int,
    margin_m: float | None = None,
    attempt: int = 0,
):
    """(x, y, yaw_rad, artefact seed) of a location, uniform in ``zone_bounds`` less the margin
    (``margin_m``, default the config's ``location_margin_m``); ``attempt``: which redraw."""
    x0, y0, x1, y1 = zone_bounds
    m = cfg.location_margin_m if margin_m is None else margin_m
    if x1 - x0 <= 2 * m or y1 - y0 <= 2 * m:
        raise ConfigError(
            f"location_margin_m={m} leaves no room in zone '{zone}' of {x1 - x0:g} x {y1 - y0:g} m"
        )
    rng = location_rng(cfg.seed, zone, loc_id, attempt)
    x = rng.uniform(x0 + m, x1 - m)
    y = rng.uniform(y0 + m, y1 - m)
    yaw = rng.uniform(0.0, 2 * math.pi) if cfg.random_yaw else 0.0
    return float(x), float(y), float(yaw), int(rng.integers(0, 2**62))


def sun_group(cfg: DataConfig, zone: str, shard: int) -> int:
    """The rover-sun group of a zone's shard: groups split the zone's shards into blocks."""
    groups = cfg.rover_sun.groups if cfg.rover_sun is not None else 1
    return shard * groups // math.ceil(cfg.zones[zone] / cfg.shard_size)


def rover_sun(cfg: DataConfig, world_sun: SunConfig, zone: str, shard: int) -> SunConfig:
    """The sun lighting the rover's views in a zone's shard (the world's sun if unset)."""
    if cfg.rover_sun is None:
        return world_sun
    group = sun_group(cfg, zone, shard)
    rng = np.random.default_rng([int(cfg.seed), zlib.crc32(zone.encode()), zlib.crc32(b"rover_sun"), group])
    return cfg.rover_sun.draw(rng, world_sun)


def prepare_root(root: Path, digest: str, save_configs: Callable[[Path], None]) -> None:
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
    # Listed before the stamp is looked at: runs of several machines may start together in one
    # folder, and a run writes its stamp before anything else of its own (the temporary files
    # of atomic writes aside), so another run's files are never taken for a foreign folder.
    foreign = any(p.name not in CONFIG_FILES and not _temporary(p.name) for p in root.iterdir())
    if stamp.is_file():
        old = json.loads(stamp.read_text()).get("config_hash")
        if old != digest:
            raise DataError(
                f"{root} holds a dataset of another configuration (hash {old}, this config is "
                f"{digest}); choose another --out or delete that folder"
            )
    elif foreign and not shards.manifest_files(root):
        raise DataError(f"{root} is not empty and holds no planet_nn dataset; choose an empty --out")
    save_configs(root)
    write_json_atomic(stamp, {"config_hash": digest, "version": shards.DATASET_VERSION})


def _temporary(name: str) -> bool:
    """A file :func:`planet_nn.fileio.atomic_open` is writing (``.<name>.<random>.tmp``)."""
    return name.startswith(".") and name.endswith(".tmp")


def load_own_manifest(root: Path, name: str, digest: str, eval_only: bool) -> dict[str, Any]:
    """This run's manifest file (``name``) if present, else an empty one."""
    path = root / name
    if path.is_file():
        manifest = shards.read_manifest_file(path)
        manifest.setdefault("eval_only", bool(eval_only))  # manifests written before the key
        return manifest
    return shards.new_manifest(digest, eval_only)
