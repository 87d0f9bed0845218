"""``planet-nn generate``: render a LUNA-style dataset into shards (thesis 4.3.2.1, 4.4.1).

For random locations in each zone it renders the rig's 4 rover views (with camera
artefacts), the metadata (x, y, z, yaw; sun and camera in ``config.yaml``/``rig.yaml``), the
views reprojected top-down, the orbital crop of the same square, and the twin world's 4 views
at the same place. Pairs are chosen later by the loaders, as the thesis did.

Usage::

    planet-nn generate --config configs/data/luna_tiny.yaml --out DATA [--workers N]
        [--shard K/N] [--zone NAME ...] [key=value ...]

Layout on disk: see :mod:`planet_nn.data.shards` (config.yaml, world.yaml, rig.yaml,
manifest.json or manifest.K-of-N.json, zones/, <zone>/shard_<k:05d>.npz). A config with
``worlds:`` set is a family of worlds: a suite of such folders plus ``suite.json``
(:mod:`planet_nn.data.suite`).

The jobs: this module is the command and the run (which shards, the worker pool, the
manifest); :mod:`planet_nn.data.plan` the shards and locations; :mod:`planet_nn.data.pipeline`
the rendering of a shard; :mod:`planet_nn.data.render_api` the renderers;
:mod:`planet_nn.data.twin_files` the zone files.

Determinism and resume:

- a location is a pure function of (seed, zone, id) (:mod:`planet_nn.data.plan`), so shard
  ``k`` of a zone always holds the same locations whatever the workers or machines;
- ``--shard K/N`` renders the shards whose global number % N == K and records them in
  ``manifest.K-of-N.json``, so folders of several machines copied together form one dataset
  (manifests merge on load);
- a shard is complete when its manifest lists it with a matching sha256; a rerun renders
  only the others (nothing duplicated, nothing lost). Shards and manifests are written
  atomically, so a killed run never leaves a half shard under its real name;
- ``--workers N`` renders shards in N spawned processes (1 torch thread each) that receive
  the resolved setup (no YAML read there); the main process alone writes the manifest.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from pathlib import Path
from typing import Any

from planet_nn.data import shards
from planet_nn.data.config import DataConfig
from planet_nn.data.pipeline import GenerationSetup, LunaPipeline, resolve_setup
from planet_nn.data.plan import ShardJob, all_jobs, load_own_manifest, prepare_root
from planet_nn.errors import InputError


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
    """Render (or complete) the dataset of ``cfg`` in ``root``; returns a summary dict.

    A config with ``worlds`` set is a family: a suite of datasets (planet_nn.data.suite).
    """
    from tqdm import tqdm

    if cfg.worlds is not None:
        from planet_nn.data.suite import generate_suite

        return generate_suite(cfg, root, workers=workers, part=part, zones=zones, progress=progress)

    t0 = time.perf_counter()
    setup = resolve_setup(cfg)
    pipe = LunaPipeline(setup)
    selected = list(cfg.zones) if not zones else zones
    for z in selected:
        if z not in cfg.zones:
            raise InputError(f"zone '{z}' is not in the config's zones {list(cfg.zones)}")
    pipe.check_zones(list(cfg.zones))
    digest = pipe.config_hash()
    prepare_root(root, digest, pipe.save_configs)
    for zone in selected:
        pipe.ensure_zone_files(root, zone, digest)
    t_zones = time.perf_counter()

    name = shards.manifest_name(part)
    manifest = load_own_manifest(root, name, digest, cfg.eval_only)
    merged = shards.read_manifests(root) if shards.manifest_files(root) else shards.new_manifest(digest)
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
    for entry in _render_all(setup, root, todo, workers, pipe):
        shards.update_manifest(root, name, manifest, entry)
        done_locations += entry["locations"]
        bar.update(entry["locations"])
    bar.close()
    if not todo and not (root / name).exists():
        shards.write_json_atomic(root / name, manifest)
    return {
        "rendered_locations": done_locations,
        "rendered_shards": len(todo),
        "skipped_shards": skipped,
        "seconds": time.perf_counter() - t0,
        "zone_seconds": t_zones - t0,
        "render_seconds": time.perf_counter() - t_zones,
    }


# ----------------------------------------------------------------------------- workers

_WORKER: dict[str, Any] = {}


def _worker_init(setup: GenerationSetup, root: str, threads: int) -> None:
    import torch

    torch.set_num_threads(threads)
    _WORKER["pipe"] = LunaPipeline(setup)
    _WORKER["root"] = Path(root)


def _worker_render(job: ShardJob) -> dict[str, Any]:
    return render_and_write(_WORKER["pipe"], _WORKER["root"], job)


def render_and_write(pipe: LunaPipeline, root: Path, job: ShardJob) -> dict[str, Any]:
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


def _render_all(setup: GenerationSetup, root: Path, jobs: list[ShardJob], workers: int, pipe: LunaPipeline):
    """Yield manifest entries as shards finish (in order for 1 worker, as ready otherwise)."""
    if not jobs:
        return
    if workers == 1:
        for job in jobs:
            yield render_and_write(pipe, root, job)
        return
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers, initializer=_worker_init, initargs=(setup, str(root), 1)) as pool:
        yield from pool.imap_unordered(_worker_render, jobs)
