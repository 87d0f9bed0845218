"""Small real dataset folders (shards, manifest, zone maps) and suites, for tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from planet_nn.data import shards
from planet_nn.data.datasets import synthetic_zone
from planet_nn.data.suite import SUITE_FILE, SUITE_FORMAT
from planet_nn.fileio import save_image_atomic


def write_dataset(
    root: Path,
    seed: int = 0,
    locations: int = 24,
    square_px: int = 64,
    zones: tuple[str, ...] = ("train", "val"),
    eval_only: bool | None = None,
    sun_deg: tuple[float, float] = (30.0, 90.0),
) -> Path:
    """A dataset folder of synthetic zones in the format ``planet-nn generate`` writes.

    ``eval_only`` None leaves the key out of the manifest (the format before it existed).
    Every location records ``sun_rad`` (elevation, azimuth) = ``sun_deg`` in radians, and
    the orbital sidecar the same sun (degrees), as a dataset without ``rover_sun``.
    """
    root.mkdir(parents=True, exist_ok=True)
    manifest = shards.new_manifest(f"test{seed}")
    if eval_only is not None:
        manifest["eval_only"] = eval_only
    counts = {z: locations for z in zones}
    (root / "config.yaml").write_text(
        f"square_m: 50.0\nshard_size: {locations}\nzones: {json.dumps(counts)}\n"
    )
    first = 0
    for k, zone in enumerate(zones):
        za = synthetic_zone(zone, n_locations=locations, square_px=square_px, seed=seed * 10 + k)
        save_image_atomic(root / "zones" / f"{zone}_orbital.png", za.orbital_map)
        sun = {"elevation_deg": float(sun_deg[0]), "azimuth_deg": float(sun_deg[1])}
        za.orbital_geo.save(root / "zones" / f"{zone}_orbital.json", extra={"sun": sun})
        arrays = {name: getattr(za, name) for name in shards.SHARD_ARRAYS}
        arrays["index"] = arrays["index"] + first
        arrays["sun_rad"] = np.tile(np.radians(np.asarray(sun_deg, np.float64)), (locations, 1))
        rel = shards.shard_relpath(zone, 0)
        sha = shards.write_shard(root / rel, arrays)
        entry = dict(path=rel, sha256=sha, locations=locations, zone=zone, shard=0, number=k, first_id=first)
        shards.update_manifest(root, shards.MANIFEST_NAME, manifest, entry)
        first += locations
    return root


def write_suite(root: Path, members: dict[str, int], eval_only: bool = False, **kw) -> Path:
    """A suite folder: ``members`` maps a member name to its world seed."""
    for name, seed in members.items():
        write_dataset(root / name, seed=seed, eval_only=eval_only, **kw)
    suite = {
        "format": SUITE_FORMAT,
        "members": list(members),
        "eval_only": eval_only,
        "config_hash": "test",
        "worlds": [{"name": n, "seed": s} for n, s in members.items()],
    }
    (root / SUITE_FILE).write_text(json.dumps(suite))
    return root


def small_eval_base(**extra) -> dict:
    """A v0 evaluation base config for these datasets: the model alone, 50 m windows every
    5 m, no figures (test_search_evaluate draws them); ``extra`` keys added or replaced."""
    return {
        "methods": ["model"],
        "figures": False,
        "grid": {"window_m": 50.0, "step_m": 5.0},
        "zone_margin_m": 25.0,
        "overlay_queries": 1,
        "overlay_top_n": 2,
        **extra,
    }
