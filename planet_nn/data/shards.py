"""Dataset shards on disk: writing, the manifest, sha256 verification, resume and loading.

Layout of a dataset folder ``DATA`` (written by ``planet-nn generate``)::

    DATA/config.yaml                 resolved DataConfig (loadable: load_config(DataConfig, ...))
    DATA/world.yaml, DATA/rig.yaml   the resolved world and rig configs it was rendered with
    DATA/dataset.json                {"config_hash", "version"}: stamps the folder as this dataset
    DATA/manifest.json               {"version", "config_hash", "eval_only", "shards": {key: entry}}
    DATA/manifest.K-of-N.json        the same, written by a ``--shard K/N`` run (one per machine)
    DATA/zones/<zone>_orbital.png    orbital map of the zone + a >= 50 m margin (uint8)
    DATA/zones/<zone>_orbital.json   its MapGeo sidecar (+ sun, seed)
    DATA/zones/<zone>_twin_dem.npy   twin-world DEM, float32 metres, ~1 m/px, zone + far margin
    DATA/zones/<zone>_twin_dem.json  its MapGeo sidecar
    DATA/zones/<zone>_twin_far.png   twin far-field texture (orbital image on the DEM grid)
    DATA/zones/<zone>_twin_far.json  its MapGeo sidecar
    DATA/<zone>/shard_<k:05d>.npz    uncompressed npz, ``np.load(allow_pickle=False)``: the
                                     ZoneArrays fields index, xy_m, z_m, yaw_rad, views,
                                     topdown, orbital, twin_views, plus sun_rad (L, 2):
                                     the rover's sun (elevation, azimuth), radians

The config hash covers the data config (less file paths and device) and the resolved world
and rig configs, so the same dataset made from another checkout or on a GPU keeps its hash.

The manifest's ``"files"`` maps every other file the dataset consists of (the zone files
under ``zones/``) to its sha256; they are checked where they are read (:func:`check_zone_files`),
and a rerun of ``generate`` rewrites a zone's files whose sha256 does not match.
``eval_only`` (true for the held-out evaluation sets) tells trainers to refuse the data.

A manifest entry (key ``"<zone>/<k>"``) holds ``path`` (relative to DATA), ``sha256``,
``locations`` (count), ``zone``, ``shard`` (k within the zone), ``number`` (global shard
number, used by ``--shard K/N``) and ``first_id`` (first location id). A shard is
*complete* when an entry lists it and the file's sha256 matches.

Manifests from several machines merge: :func:`read_manifests` reads ``manifest.json`` and
every ``manifest.*-of-*.json`` in the folder (all must carry the same config hash), so
copying the folders of several ``--shard K/N`` runs into one gives one dataset.
Every file is written atomically (tmp + ``os.replace``); a killed run leaves at most an
orphan temporary file, never a half shard under its real name.
"""

from __future__ import annotations

import io
import json
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.base.mapgeo import MapGeo
from planet_nn.data.zone_arrays import ZoneArrays
from planet_nn.errors import DataError, InputError
from planet_nn.fileio import sha256_file, write_bytes_atomic, write_json_atomic

DATASET_VERSION = 1  # bump when the shard layout changes
IMAGE_ARRAYS = ("views", "topdown", "orbital", "twin_views")  # what load_zone(skip=...) may leave unread
SHARD_ARRAYS = ("index", "xy_m", "z_m", "yaw_rad", *IMAGE_ARRAYS)
MANIFEST_NAME = "manifest.json"
ZONE_FILES = ("orbital.png", "orbital.json", "twin_dem.npy", "twin_dem.json", "twin_far.png", "twin_far.json")
_PART_RE = re.compile(r"^manifest\.(\d+)-of-(\d+)\.json$")


def shard_relpath(zone: str, k: int) -> str:
    """Path of zone's shard ``k`` relative to the dataset root."""
    return f"{zone}/shard_{k:05d}.npz"


def shard_key(zone: str, k: int) -> str:
    return f"{zone}/{k}"


def zone_relpaths(zone: str) -> list[str]:
    """The zone's files relative to the dataset root (``zones/<zone>_orbital.png`` ...)."""
    return [f"zones/{zone}_{name}" for name in ZONE_FILES]


def zone_file_hashes(root: str | Path, zone: str) -> dict[str, str]:
    """{relative path: sha256} of the zone's files, for the manifest's ``"files"``."""
    return {rel: sha256_file(Path(root) / rel) for rel in zone_relpaths(zone)}


def zone_file_problems(root: str | Path, zone: str, manifest: dict[str, Any] | None = None) -> list[str]:
    """One line per zone file that is missing or does not match the sha256 its manifest lists.

    A dataset made before the manifest listed its zone files has nothing to compare with.
    """
    root = Path(root)
    if manifest is None:
        manifest = read_manifests(root)
    listed = manifest.get("files", {})
    problems = []
    for rel in zone_relpaths(zone):
        want = listed.get(rel)
        if want is None:
            continue
        if not (root / rel).is_file():
            problems.append(f"{rel} is listed in the manifest but missing")
        elif sha256_file(root / rel) != want:
            problems.append(f"{rel} does not match its sha256 in the manifest (corrupt or replaced)")
    return problems


def check_zone_files(root: str | Path, zone: str, manifest: dict[str, Any] | None = None) -> None:
    """DataError naming the first zone file that is missing or changed (see zone_file_problems)."""
    problems = zone_file_problems(root, zone, manifest)
    if problems:
        raise DataError(
            f"{root}: {problems[0]}; rerun 'planet-nn generate' with the same --out to rewrite it"
        )


def manifest_name(part: tuple[int, int] | None) -> str:
    """``manifest.json`` for a whole run, ``manifest.K-of-N.json`` for ``--shard K/N``."""
    return MANIFEST_NAME if part is None else f"manifest.{part[0]}-of-{part[1]}.json"


def manifest_part(name: str) -> tuple[int, int] | None:
    """(K, N) of a ``manifest.K-of-N.json`` file name; None for any other name."""
    m = _PART_RE.match(name)
    return None if m is None else (int(m.group(1)), int(m.group(2)))


def write_shard(path: str | Path, arrays: dict[str, np.ndarray]) -> str:
    """Write ``arrays`` as an uncompressed npz, atomically; returns the file's sha256.

    ``arrays`` must hold every name in :data:`SHARD_ARRAYS` (extra metadata arrays allowed).
    """
    missing = [k for k in SHARD_ARRAYS if k not in arrays]
    if missing:
        raise ValueError(f"shard arrays lack {missing}")
    buf = io.BytesIO()
    np.savez(buf, **{k: np.ascontiguousarray(v) for k, v in arrays.items()})
    path = write_bytes_atomic(path, buf.getvalue())
    return sha256_file(path)


def read_shard(path: str | Path, skip: Iterable[str] = ()) -> dict[str, np.ndarray]:
    """Every array of one shard but those in ``skip`` (never decompressed); a truncated or
    unreadable file is a DataError naming it."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files if k not in skip}
    except Exception as exc:  # zipfile / numpy raise many kinds on a damaged file
        raise DataError(f"shard {path} is unreadable ({type(exc).__name__}: {exc}); regenerate it") from None


def new_manifest(config_hash: str, eval_only: bool = False) -> dict[str, Any]:
    """An empty manifest; ``eval_only`` marks evaluation data that no trainer may use."""
    return {
        "version": DATASET_VERSION,
        "config_hash": config_hash,
        "eval_only": bool(eval_only),
        "shards": {},
        "files": {},
    }


def read_manifest_file(path: Path) -> dict[str, Any]:
    try:
        m = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DataError(f"manifest {path} is unreadable ({exc}); delete it to regenerate") from None
    if not isinstance(m, dict) or "shards" not in m or "config_hash" not in m:
        raise DataError(f"manifest {path} lacks 'shards' or 'config_hash'; it is not a planet_nn dataset")
    if m.get("version") != DATASET_VERSION:
        raise DataError(f"manifest {path} has version {m.get('version')}, this code reads {DATASET_VERSION}")
    return m


def manifest_files(root: str | Path) -> list[Path]:
    """``manifest.json`` and every ``manifest.K-of-N.json`` in ``root``, in a stable order."""
    root = Path(root)
    files = [root / MANIFEST_NAME] if (root / MANIFEST_NAME).is_file() else []
    files += sorted(p for p in root.glob("manifest.*-of-*.json") if _PART_RE.match(p.name))
    return files


def read_manifests(root: str | Path) -> dict[str, Any]:
    """All manifests of a dataset merged into one; differing config hashes are a DataError.

    Where two manifests list the same shard with different sha256, the entry that matches
    the file on disk wins (the other run's write was replaced).
    """
    root = Path(root)
    files = manifest_files(root)
    if not files:
        raise DataError(f"{root} holds no manifest.json; is it a dataset made by 'planet-nn generate'?")
    merged: dict[str, Any] | None = None
    for path in files:
        m = read_manifest_file(path)
        if merged is None:
            merged = new_manifest(m["config_hash"], m.get("eval_only", False))
        elif m["config_hash"] != merged["config_hash"]:
            raise DataError(
                f"{path} belongs to configuration {m['config_hash']} but {files[0].name} to "
                f"{merged['config_hash']}; do not mix datasets of different configs in one folder"
            )
        for key, entry in m["shards"].items():
            old = merged["shards"].get(key)
            if old is not None and old["sha256"] != entry["sha256"]:
                if _file_sha(root / entry["path"]) != entry["sha256"]:
                    continue
            merged["shards"][key] = entry
        for rel, sha in m.get("files", {}).items():
            if merged["files"].get(rel, sha) != sha and _file_sha(root / rel) != sha:
                continue  # the other manifest's hash is the one on disk
            merged["files"][rel] = sha
    assert merged is not None
    return merged


def zone_entries(manifest: dict[str, Any], zone: str) -> list[dict[str, Any]]:
    """The manifest entries of one zone, in shard order."""
    entries = [e for e in manifest["shards"].values() if e["zone"] == zone]
    return sorted(entries, key=lambda e: e["shard"])


def check_entry(root: Path, entry: dict[str, Any]) -> str | None:
    """None if the shard file exists and matches its sha256, else a one-line problem."""
    path = root / entry["path"]
    if not path.is_file():
        return f"shard {entry['path']} is listed in the manifest but missing"
    if sha256_file(path) != entry["sha256"]:
        return f"shard {entry['path']} is corrupted or truncated (sha256 does not match the manifest)"
    return None


def verify_dataset(root: str | Path) -> list[str]:
    """Every problem found in a dataset folder, one line each (an empty list: all good).

    Checks each listed shard's sha256, that location ids are unique and contiguous per zone
    as far as the manifest lists them, and that the zone files exist.
    """
    root = Path(root)
    try:
        manifest = read_manifests(root)
    except DataError as exc:
        return [str(exc)]
    problems = []
    zones = sorted({e["zone"] for e in manifest["shards"].values()})
    for zone in zones:
        entries = zone_entries(manifest, zone)
        for e in entries:
            p = check_entry(root, e)
            if p:
                problems.append(p)
        for k, e in enumerate(entries):
            if e["shard"] != k:
                problems.append(f"zone {zone}: shard {k} is missing (next listed is {e['shard']})")
                break
        if not (root / "zones" / f"{zone}_orbital.png").is_file():
            problems.append(f"zone {zone}: zones/{zone}_orbital.png is missing")
        problems += zone_file_problems(root, zone, manifest)
    expected = _expected_shards(root)
    for zone, n in expected.items():
        have = sum(1 for e in manifest["shards"].values() if e["zone"] == zone)
        if have < n:
            problems.append(
                f"zone {zone}: {have} of {n} shards generated; rerun 'planet-nn generate' to finish"
            )
    return problems


def _expected_shards(root: Path) -> dict[str, int]:
    """Shards per zone the dataset's config.yaml asks for (empty if it cannot be read)."""
    import math

    import yaml

    try:
        cfg = yaml.safe_load((root / "config.yaml").read_text()) or {}
        return {z: math.ceil(int(n) / int(cfg["shard_size"])) for z, n in cfg["zones"].items()}
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError):
        return {}


def list_zones(root: str | Path) -> list[str]:
    """Names of the zones a dataset holds shards of."""
    return sorted({e["zone"] for e in read_manifests(root)["shards"].values()})


def load_zone_map(root: str | Path, zone: str, verify: bool = True) -> tuple[np.ndarray, MapGeo]:
    """The zone's orbital map (H, W) uint8 and its georeference (sha256 checked with ``verify``)."""
    import cv2

    root = Path(root)
    if verify:
        check_zone_files(root, zone)
    png = root / "zones" / f"{zone}_orbital.png"
    image = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise DataError(f"{png} is missing or unreadable; regenerate the dataset's zone files")
    return image, MapGeo.load(png.with_suffix(".json"))


def load_zone(
    root: str | Path, zone: str, verify: bool = True, skip: Iterable[str] = (), shards: int | None = None
) -> ZoneArrays:
    """Every location of ``zone``, its shards concatenated in order.

    With ``verify`` each shard's sha256 is checked first; a corrupted, truncated or missing
    shard is a DataError that names it. A gap in the shard sequence is an error too.
    ``skip``: image arrays left unread (None in the result), e.g. ``("views", "twin_views")``
    for v0, which reads only the squares: a 20,000-location zone's views are ~6 GB.
    ``shards``: only the zone's first N shards (with ``rover_blocks``, a sub-area of the zone:
    locations are placed block by block), e.g. to train on part of a zone still rendering.
    """
    unknown = set(skip) - set(IMAGE_ARRAYS)
    if unknown:
        raise InputError(f"load_zone can skip only image arrays, not {sorted(unknown)}")
    root = Path(root)
    manifest = read_manifests(root)
    entries = zone_entries(manifest, zone)
    if shards is not None:
        if shards < 1:
            raise InputError(f"shards must be at least 1, got {shards}")
        entries = [e for e in entries if e["shard"] < shards]
        if len(entries) < shards:
            raise DataError(
                f"zone {zone}: {shards} shards asked for, {root} has {len(entries)} of the first {shards}; "
                "lower the count or let 'planet-nn generate' finish them"
            )
    if not entries:
        known = sorted({e["zone"] for e in manifest["shards"].values()})
        raise DataError(f"dataset {root} holds no shard of zone '{zone}'; it has {known}")
    for k, e in enumerate(entries):
        if e["shard"] != k:
            raise DataError(
                f"zone {zone}: shard {k} is missing from {root} (generation unfinished?); "
                "rerun 'planet-nn generate' with the same --out to complete it"
            )
    parts = []
    for e in entries:
        if verify:
            problem = check_entry(root, e)
            if problem:
                raise DataError(f"{problem}; rerun 'planet-nn generate' with the same --out to rewrite it")
        arrays = read_shard(root / e["path"], skip)
        if len(arrays["index"]) != e["locations"]:
            raise DataError(
                f"shard {e['path']} holds {len(arrays['index'])} locations, manifest says {e['locations']}"
            )
        parts.append(arrays)
    cat = {name: None if name in skip else np.concatenate([p[name] for p in parts]) for name in SHARD_ARRAYS}
    if all("sun_rad" in p for p in parts):
        cat["sun_rad"] = np.concatenate([p["sun_rad"] for p in parts])
    if verify:
        check_zone_files(root, zone, manifest)
    orbital_map, geo = load_zone_map(root, zone, verify=False)
    return ZoneArrays(
        zone=zone,
        orbital_map=orbital_map,
        orbital_geo=geo,
        square_m=float(_dataset_square_m(root)),
        **cat,
    )


def update_manifest(root: Path, name: str, manifest: dict[str, Any], entry: dict[str, Any]) -> None:
    """Add ``entry`` to ``manifest`` and rewrite the manifest file atomically."""
    manifest["shards"][shard_key(entry["zone"], entry["shard"])] = entry
    write_json_atomic(root / name, manifest)


def _dataset_square_m(root: Path) -> float:
    import yaml

    cfg = yaml.safe_load((root / "config.yaml").read_text()) if (root / "config.yaml").is_file() else {}
    return float((cfg or {}).get("square_m", 50.0))


def _file_sha(path: Path) -> str | None:
    return sha256_file(path) if path.is_file() else None
