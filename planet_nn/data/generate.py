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

The jobs: this module is the command; :mod:`planet_nn.data.world_dataset` the run of one
world (which shards, the worker pool, the manifest); :mod:`planet_nn.data.suite` a family of
worlds; :mod:`planet_nn.data.plan` the shards and locations; :mod:`planet_nn.data.pipeline`
the rendering of a shard; :mod:`planet_nn.data.render_api` the renderers;
:mod:`planet_nn.data.twin_files` the zone files.

Determinism and resume:

- a location is a pure function of (seed, zone, id) (:mod:`planet_nn.data.plan`), so shard
  ``k`` of a zone always holds the same locations whatever the workers or machines;
- ``--shard K/N`` renders the shards whose global number % N == K and records them in
  ``manifest.K-of-N.json``, so folders of several machines copied together form one dataset
  (manifests merge on load); ``planet-nn merge-shards DATA`` (:mod:`planet_nn.data.merge`)
  checks that the parts cover the plan and writes one ``manifest.json``; a SLURM job array
  runs the parts with ``scripts/slurm/generate_array.sbatch``;
- a shard is complete when its manifest lists it with a matching sha256; a rerun renders
  only the others (nothing duplicated, nothing lost). Shards and manifests are written
  atomically, so a killed run never leaves a half shard under its real name;
- ``--workers N`` renders shards in N spawned processes (1 torch thread each) that receive
  the resolved setup (no YAML read there); the main process alone writes the manifest.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from planet_nn.config import parse_shard
from planet_nn.data.config import DataConfig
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


def run(args: argparse.Namespace) -> int:
    from planet_nn.config import load_config

    part = None if args.shard is None else parse_shard(args.shard)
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


def generate(cfg: DataConfig, root: Path, **options: Any) -> dict[str, Any]:
    """Render (or complete) the dataset of ``cfg`` in ``root``; returns a summary dict.

    ``options``: ``workers``, ``part``, ``zones``, ``progress`` of
    :func:`planet_nn.data.world_dataset.generate_world_dataset`. A config with ``worlds`` set
    is a family: a suite of such datasets (:mod:`planet_nn.data.suite`).
    """
    if cfg.worlds is not None:
        from planet_nn.data.suite import generate_suite

        return generate_suite(cfg, root, **options)
    from planet_nn.data.world_dataset import generate_world_dataset

    return generate_world_dataset(cfg, root, **options)
