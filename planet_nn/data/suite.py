"""A family of worlds as one dataset: a folder of single-world datasets plus ``suite.json``.

A data config with ``worlds:`` set describes ``count`` worlds drawn from ranges around its
world. Each world becomes a member, a normal dataset folder (its own config.yaml,
manifest.json, zones/, shards) that every loader reads as it reads any dataset::

    SUITE/suite.json     {"format": "planet_nn.suite/1", "members": ["w000", ...],
                          "eval_only": bool, "config_hash": str,
                          "worlds": [{"name": "w000", ...what it was drawn with...}]}
    SUITE/w000/          a dataset (planet_nn.data.shards layout), world seed seed_start + 0
    SUITE/w001/ ...

Member ``i``: world seed ``seed_start + i`` (``worlds.world_seeds[i]`` where listed); its
locations, rover suns and artefacts use that seed as the data seed, so a location is a pure
function of (seed, world, zone, id), and two members of one seed share their places.
Every other drawn value comes from a stream of (the family's seed, i, parameter name).
Members are generated with the single-world generator (resume and ``--shard K/N`` work per
member; ``--workers N`` renders N worlds side by side); ``suite.json`` is written once every
member of the run is done, so its presence says the suite is complete (for ``--shard K/N``:
this part). A member does not depend on ``worlds.count``: rerunning with a larger count
keeps the worlds made and adds the new ones.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.data.config import DataConfig, Range, identity, resolve_path
from planet_nn.errors import DataError

SUITE_FORMAT = "planet_nn.suite/1"
SUITE_FILE = "suite.json"


@dataclasses.dataclass(frozen=True)
class Member:
    """One world of a family: its name, its single-world data config and its record."""

    name: str  # folder name inside the suite: w000, w001, ...
    cfg: DataConfig  # a normal data config (worlds unset) for this world
    record: dict[str, Any]  # what it was drawn with (suite.json "worlds" entry)


def member_name(i: int) -> str:
    return f"w{i:03d}"


def _draw(seed: int, i: int, name: str, r: Range) -> float:
    """A uniform draw in ``r`` from the stream (seed, world i, parameter name), 4 significant digits."""
    rng = np.random.default_rng([int(seed), int(i), zlib.crc32(name.encode())])
    return float(f"{rng.uniform(*r):.4g}")


def plan_members(cfg: DataConfig) -> list[Member]:
    """The members of the family ``cfg.worlds`` (in order), each with its drawn values."""
    from planet_nn.config import load_config
    from planet_nn.world.config import WorldConfig

    fam = cfg.worlds
    if fam is None:
        raise ValueError("plan_members needs a data config with worlds set")
    base = load_config(WorldConfig, resolve_path(cfg.world, "world config"), cfg.world_overrides)
    members = []
    for i, world_seed in enumerate(fam.seeds()):
        over = [f"seed={world_seed}"]
        density = _draw(cfg.seed, i, "crater_density", fam.crater_density) if fam.crater_density else 1.0
        if fam.crater_density:
            over.append(f"craters.K={base.craters.K * density!r}")
        for field, key in (
            ("fresh_fraction", "craters.fresh_fraction"),
            ("rock_k", "rocks.k"),
            ("relief_amplitude_m", "relief.amplitude_m"),
            ("albedo_variation", "albedo.variation"),
            ("orbital_psf_sigma_px", "orbital.psf_sigma_px"),
            ("orbital_noise_sigma", "orbital.noise_sigma"),
        ):
            r = getattr(fam, field)
            if r is not None:
                over.append(f"{key}={_draw(cfg.seed, i, field, r)!r}")
        if fam.orbital_bits:
            rng = np.random.default_rng([int(cfg.seed), i, zlib.crc32(b"orbital_bits")])
            over.append(f"orbital.bits={int(rng.choice(fam.orbital_bits))}")
        if fam.orbital_sun is not None:
            rng = np.random.default_rng([int(cfg.seed), i, zlib.crc32(b"orbital_sun")])
            sun = fam.orbital_sun.draw(rng)
            over += [f"sun.elevation_deg={sun.elevation_deg!r}", f"sun.azimuth_deg={sun.azimuth_deg!r}"]
        res_scale = cfg.orbital_res_scale
        if fam.orbital_res_scale is not None:
            res_scale = _draw(cfg.seed, i, "orbital_res_scale", fam.orbital_res_scale)
        member_cfg = dataclasses.replace(
            cfg,
            seed=world_seed,
            world_overrides=[*cfg.world_overrides, *over],
            orbital_res_scale=res_scale,
            worlds=None,
        )
        world = load_config(WorldConfig, resolve_path(cfg.world, "world config"), member_cfg.world_overrides)
        members.append(
            Member(member_name(i), member_cfg, world_record(member_name(i), member_cfg, world, density))
        )
    return members


def world_record(name: str, cfg: DataConfig, world: Any, density_x: float) -> dict[str, Any]:
    """What a member was drawn with, for slicing results by condition."""
    rs = cfg.rover_sun
    return {
        "name": name,
        "world_seed": world.seed,
        "data_seed": cfg.seed,
        "crater_density_x": density_x,  # craters.K / the family's base world K
        "craters_K": world.craters.K,
        "fresh_fraction": world.craters.fresh_fraction,
        "rocks_k": world.rocks.k,
        "relief_amplitude_m": world.relief.amplitude_m,
        "albedo_variation": world.albedo.variation,
        "orbital_sun": {"elevation_deg": world.sun.elevation_deg, "azimuth_deg": world.sun.azimuth_deg},
        "orbital_psf_sigma_px": world.orbital.psf_sigma_px,
        "orbital_noise_sigma": world.orbital.noise_sigma,
        "orbital_bits": world.orbital.bits,
        "orbital_res_scale": cfg.orbital_res_scale,
        "rover_sun_range": None
        if rs is None
        else {
            "elevation_deg": list(rs.elevation_deg),
            "azimuth_deg": list(rs.azimuth_deg),
            "groups": rs.groups,
            **({"relative": True} if rs.relative else {}),  # offsets from orbital_sun
        },
        "zones": dict(cfg.zones),
        "world_overrides": list(cfg.world_overrides),
    }


def suite_hash(cfg: DataConfig) -> str:
    """Hash of the family's rules: its config (less paths, device, worlds.count) + world + rig.

    The count is left out because member ``i`` does not depend on it: raising
    ``worlds.count`` on an existing suite keeps its worlds and adds new ones.
    """
    from planet_nn.config import load_config, read_yaml, to_dict
    from planet_nn.world.config import WorldConfig

    d = identity(cfg)
    for key in ("world", "rig", "device"):
        d.pop(key, None)
    d["worlds"].pop("count")
    world = load_config(WorldConfig, resolve_path(cfg.world, "world config"), cfg.world_overrides)
    r = {"data": d, "world": to_dict(world), "rig": read_yaml(resolve_path(cfg.rig, "rig config"))}
    return hashlib.sha256(json.dumps(r, sort_keys=True, default=str).encode()).hexdigest()[:16]


def generate_suite(cfg: DataConfig, root: Path, workers: int = 1, **options: Any) -> dict[str, Any]:
    """Render (or complete) every member of the family ``cfg`` in ``root``; a summary dict.

    ``workers`` processes render whole worlds side by side (one process per world: a world's
    rover terrain is evaluated and shaded once, not once per worker); with fewer worlds
    than workers, the workers share each world's shards instead. ``options``: the other
    options of :func:`planet_nn.data.world_dataset.generate_world_dataset` (part, zones, progress).
    """
    import multiprocessing as mp
    import time

    from planet_nn.fileio import write_json_atomic

    t0 = time.perf_counter()
    digest = suite_hash(cfg)
    root.mkdir(parents=True, exist_ok=True)
    if (root / SUITE_FILE).is_file():
        old = read_suite(root)
        if old["config_hash"] != digest:
            raise DataError(
                f"{root} holds a suite of another configuration (hash {old['config_hash']}, this config "
                f"is {digest}); choose another --out or delete that folder"
            )
    elif (root / "manifest.json").is_file() or (root / "dataset.json").is_file():
        raise DataError(f"{root} holds a single-world dataset, not a suite; choose another --out")
    members = plan_members(cfg)
    side_by_side = workers > 1 and len(members) >= workers
    progress = bool(options.pop("progress", True))
    per_world = {**options, "workers": 1 if side_by_side else workers}
    per_world["progress"] = progress and not side_by_side  # bars of parallel worlds would interleave
    jobs = [(i, m.cfg, str(root / m.name), per_world) for i, m in enumerate(members)]
    if side_by_side:
        # a fresh process per world, so one world's terrain is freed before the next
        pool = mp.get_context("spawn").Pool(workers, maxtasksperchild=1)
        done = pool.imap_unordered(_generate_member, jobs)
    else:
        pool, done = None, map(_generate_member, jobs)
    total = {"rendered_locations": 0, "rendered_shards": 0, "skipped_shards": 0}
    try:
        for i, summary in done:
            for key in total:
                total[key] += summary[key]
            if progress:
                print(
                    f"world {members[i].name} (seed {members[i].record['world_seed']}): "
                    f"{summary['rendered_locations']} locations in {summary['seconds']:.0f} s",
                    flush=True,
                )
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    records = []
    for m in members:
        dataset = json.loads((root / m.name / "dataset.json").read_text())
        records.append({**m.record, "config_hash": dataset["config_hash"]})
    write_json_atomic(
        root / SUITE_FILE,
        {
            "format": SUITE_FORMAT,
            "members": [m.name for m in members],
            "eval_only": bool(cfg.eval_only),
            "config_hash": digest,
            "worlds": records,
        },
    )
    return {**total, "seconds": time.perf_counter() - t0, "members": len(members)}


def _generate_member(job: tuple[int, DataConfig, str, dict[str, Any]]) -> tuple[int, dict[str, Any]]:
    """Generate one world of a suite (in a worker process or in this one)."""
    import multiprocessing as mp

    from planet_nn.data.world_dataset import generate_world_dataset

    i, cfg, root, options = job
    if mp.parent_process() is not None:  # a worker: one torch thread, as the shard workers
        import torch

        torch.set_num_threads(1)
    return i, generate_world_dataset(cfg, Path(root), **options)


def read_suite(root: str | Path) -> dict[str, Any]:
    """A suite's ``suite.json``; a missing, unreadable or foreign file, or one without members,
    is a DataError."""
    path = Path(root) / SUITE_FILE
    try:
        suite = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DataError(f"{path} is missing or unreadable ({exc}); is {root} a suite of worlds?") from None
    if not isinstance(suite, dict) or suite.get("format") != SUITE_FORMAT:
        raise DataError(f"{path} is not a {SUITE_FORMAT} file")
    members = suite.get("members")
    if not isinstance(members, list) or not members or not all(isinstance(m, str) for m in members):
        raise DataError(f"{path} lists no members; a suite needs at least one member dataset")
    return suite


def is_suite(root: str | Path) -> bool:
    return (Path(root) / SUITE_FILE).is_file()


def member_roots(root: str | Path) -> list[Path]:
    """The dataset folders behind ``root``: a suite's members in order, else ``[root]``."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(
            f"dataset folder {root} does not exist; make one with 'planet-nn generate --config "
            f"configs/data/luna_tiny.yaml --out {root}' or set data.root=<folder>"
        )
    if not is_suite(root):
        return [root]
    folders = [root / m for m in read_suite(root)["members"]]
    missing = [str(p) for p in folders if not p.is_dir()]
    if missing:
        raise DataError(f"suite {root} lists members that are missing: {', '.join(missing)}")
    return folders


def is_eval_only(root: str | Path) -> bool:
    """True for evaluation-only data (a held-out set): a suite when its ``suite.json`` or any
    member's manifest says so, a dataset when any of its manifests (``--shard`` parts too) does."""
    from planet_nn.data import shards

    if is_suite(root):
        return bool(read_suite(root).get("eval_only", False)) or any(
            is_eval_only(m) for m in member_roots(root)
        )
    return any(shards.read_manifest_file(p).get("eval_only", False) for p in shards.manifest_files(root))
