"""Render (or complete) the dataset of one world: shard jobs, the worker pool, the manifest.

:func:`generate_world_dataset` is the single-world run behind ``planet-nn generate``; a family
of worlds (:mod:`planet_nn.data.suite`) runs it once per member. Determinism, resume and
``--shard K/N``: see :mod:`planet_nn.data.generate`.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from pathlib import Path
from typing import Any

from planet_nn.data import shards
from planet_nn.data.config import DataConfig
from planet_nn.data.pipeline import GenerationSetup, LunaPipeline, resolve_setup
from planet_nn.data.plan import ShardJob, all_jobs, load_own_manifest, prepare_root
from planet_nn.errors import InputError


def generate_world_dataset(
    cfg: DataConfig,
    root: Path,
    workers: int = 1,
    part: tuple[int, int] | None = None,
    zones: list[str] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Render (or complete) the single-world dataset of ``cfg`` in ``root``; returns a summary dict."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    setup = resolve_setup(cfg)
    pipe = LunaPipeline(setup, progress=progress)
    selected = list(cfg.zones) if not zones else zones
    for z in selected:
        if z not in cfg.zones:
            raise InputError(f"zone '{z}' is not in the config's zones {list(cfg.zones)}")
    pipe.check_zones(list(cfg.zones))
    digest = pipe.config_hash()
    prepare_root(root, digest, pipe.save_configs)
    name = shards.manifest_name(part)
    manifest = load_own_manifest(root, name, digest, cfg.eval_only)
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
    for entry in _render_all(setup, root, todo, workers, pipe):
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


# ----------------------------------------------------------------------------- workers

_WORKER: dict[str, Any] = {}


def _worker_init(setup: GenerationSetup, root: str, threads: int, progress: bool) -> None:
    import torch

    torch.set_num_threads(threads)
    _WORKER["pipe"] = LunaPipeline(setup, progress=progress)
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
    initargs = (setup, str(root), 1, pipe.progress)
    with ctx.Pool(workers, initializer=_worker_init, initargs=initargs) as pool:
        yield from pool.imap_unordered(_worker_render, jobs)
