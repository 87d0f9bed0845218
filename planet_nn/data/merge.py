"""``planet-nn merge-shards DATA``: check the manifests of a ``--shard K/N`` run, write one.

Many machines (a SLURM job array, ``scripts/slurm/generate_array.sbatch``) render one dataset
into one shared folder, task K running ``planet-nn generate --shard K/N``; each writes
``manifest.K-of-N.json``. This step, run once every task has finished, checks that

- every part ``manifest.0-of-N.json`` .. ``manifest.(N-1)-of-N.json`` is there, all of one N;
- all carry one config hash, the one in ``dataset.json``, and one ``eval_only``;
- together they list every shard the dataset's ``config.yaml`` plans exactly once, with the
  entry the plan gives it (zone, shard, number, first id, locations), and each shard file's
  sha256 matches;
- every zone's files (``zones/<zone>_*``) are listed, the same sha256 in every part, and match;

and then writes ``manifest.json`` atomically: the manifest a one-process ``generate`` writes
(same keys, shards and files). The part manifests stay as the record of who rendered what;
loaders read them with ``manifest.json`` and find the same entries. A failed check is one
line naming the part or shard and the command that mends it (exit 2). For a suite
(``suite.json``), every member folder is merged.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from planet_nn.data import shards
from planet_nn.errors import DataError, InputError
from planet_nn.fileio import sha256_file, write_json_atomic


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("root", metavar="DATA", help="dataset (or suite) folder the --shard K/N runs wrote")


def run(args: argparse.Namespace) -> int:
    root = Path(args.root)
    for summary in merge_shards(root):
        print(
            f"{summary['shards']} shards ({summary['locations']} locations) of {summary['parts']} parts "
            f"checked -> {summary['manifest']}"
        )
    return 0


def merge_shards(root: Path) -> list[dict[str, Any]]:
    """Merge the part manifests of ``root`` (or of each member of a suite); one summary each."""
    from planet_nn.data.suite import is_suite, member_roots

    if not root.is_dir():
        raise InputError(f"{root} is not a folder; give the --out of the 'planet-nn generate --shard' runs")
    return [merge_dataset(r) for r in (member_roots(root) if is_suite(root) else [root])]


def part_manifests(root: Path) -> dict[int, Path]:
    """{K: path} of the ``manifest.K-of-N.json`` files in ``root``, all of one N (else DataError)."""
    found: dict[int, dict[int, Path]] = {}
    for path in shards.manifest_files(root):
        part = shards.manifest_part(path.name)
        if part is not None:
            found.setdefault(part[1], {})[part[0]] = path
    if not found:
        raise DataError(
            f"{root} holds no manifest.K-of-N.json to merge; run 'planet-nn generate --shard K/N "
            f"--out {root}' for K = 0..N-1 first"
        )
    if len(found) > 1:
        raise DataError(
            f"{root} holds manifests of different splits (N = {sorted(found)}); keep the parts of one "
            "--shard K/N run and delete the others' manifests"
        )
    ((n, parts),) = found.items()
    for k in range(n):
        if k not in parts:
            raise DataError(
                f"{root}/manifest.{k}-of-{n}.json is missing: part {k} of {n} has not finished; rerun "
                f"'planet-nn generate --shard {k}/{n} --out {root}' (with the same config)"
            )
    return dict(sorted(parts.items()))


def merge_dataset(root: Path) -> dict[str, Any]:
    """Check the parts of one dataset folder and write its ``manifest.json``; a summary dict."""
    import json

    from planet_nn.config import load_config
    from planet_nn.data.config import DataConfig
    from planet_nn.data.plan import all_jobs

    parts = part_manifests(root)
    n = len(parts)
    manifests = {k: shards.read_manifest_file(p) for k, p in parts.items()}
    stamp = root / "dataset.json"
    if not stamp.is_file():
        raise DataError(f"{root} holds no dataset.json; is it a folder made by 'planet-nn generate'?")
    digest = json.loads(stamp.read_text())["config_hash"]
    for k, m in manifests.items():
        if m["config_hash"] != digest:
            raise DataError(
                f"{parts[k].name} belongs to configuration {m['config_hash']} but {root}/dataset.json to "
                f"{digest}: manifests of different configs in one folder; rerun part {k} with the "
                "dataset's config"
            )
    eval_only = {bool(m.get("eval_only", False)) for m in manifests.values()}
    if len(eval_only) > 1:
        raise DataError(f"the parts of {root} disagree on eval_only; they were not made from one config")
    cfg = load_config(DataConfig, root / "config.yaml")
    listed: dict[str, tuple[int, dict[str, Any]]] = {}
    for k, m in manifests.items():
        for key, entry in m["shards"].items():
            if key in listed:
                raise DataError(
                    f"shard {key} is listed by both {parts[listed[key][0]].name} and {parts[k].name}; "
                    "the parts overlap, so they are not one --shard K/N split"
                )
            listed[key] = (k, entry)
    merged = shards.new_manifest(digest, eval_only.pop())
    locations = 0
    for job in all_jobs(cfg):
        key = shards.shard_key(job.zone, job.shard)
        k = job.number % n
        if key not in listed:
            raise DataError(
                f"shard {key} (number {job.number}) is in no manifest: part {k} of {n} did not render it; "
                f"rerun 'planet-nn generate --shard {k}/{n} --out {root}'"
            )
        _, entry = listed.pop(key)
        want = {
            "path": shards.shard_relpath(job.zone, job.shard),
            "zone": job.zone,
            "shard": job.shard,
            "number": job.number,
            "first_id": job.first_id,
            "locations": job.count,
        }
        if any(entry.get(f) != v for f, v in want.items()):
            raise DataError(f"the manifest entry of shard {key} is not the one config.yaml plans: {entry}")
        problem = shards.check_entry(root, entry)
        if problem:
            raise DataError(f"{problem}; rerun 'planet-nn generate --shard {k}/{n} --out {root}' to mend it")
        merged["shards"][key] = entry
        locations += job.count
    if listed:
        raise DataError(f"shards {sorted(listed)} are listed but not planned by {root}/config.yaml")
    merged["files"] = _zone_files(root, parts, manifests, list(cfg.zones))
    write_json_atomic(root / shards.MANIFEST_NAME, merged)
    return {
        "manifest": root / shards.MANIFEST_NAME,
        "parts": n,
        "shards": len(merged["shards"]),
        "locations": locations,
    }


def _zone_files(root: Path, parts: dict[int, Path], manifests: dict[int, dict], zones: list[str]) -> dict:
    """{relative path: sha256} of every zone file, the same in every part and on disk."""
    files: dict[str, str] = {}
    for k, m in manifests.items():
        for rel, sha in m.get("files", {}).items():
            if files.setdefault(rel, sha) != sha:
                raise DataError(
                    f"{rel} has another sha256 in {parts[k].name} than in an earlier part; rerun "
                    f"'planet-nn generate --shard {k}/{len(parts)} --out {root}' to rewrite it"
                )
    for zone in zones:
        for rel in shards.zone_relpaths(zone):
            if rel not in files:
                raise DataError(f"{rel} is listed in no part manifest; rerun any part of {root} to write it")
            path = root / rel
            if not path.is_file() or sha256_file(path) != files[rel]:
                raise DataError(
                    f"{rel} is missing or does not match its sha256 in the manifests; rerun "
                    f"'planet-nn generate --shard 0/{len(parts)} --out {root}' to rewrite it"
                )
    return dict(sorted(files.items()))
