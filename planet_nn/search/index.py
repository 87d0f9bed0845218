"""The map index: each candidate's ``project_map(encode_map(window))``, computed once.

File format (``.npz``, uncompressed, readable with numpy alone, e.g. by the rover runtime):

- ``proj``: (N, P) float32, the projected map vectors, candidates in grid row-major order;
- ``xy_m``: (N, 2) float64, the candidate centres (x east, y north) in map metres;
- ``fingerprint``: str, sha256 of (scorer weights hash, map bytes hash, grid parameters);
- ``meta``: str, JSON: grid parameters, input shape, part (k, n) and row range, hashes.

An index is reused only when its fingerprint matches what the caller would build; a
stale, foreign or corrupt file is refused with a :class:`DataError`. Big maps are built in
shards (``part=(k, n)``, k from 0; ``--shard K/N`` on the command line) on several processes
or machines and merged.

numpy only: the rover runtime builds its indexes with :func:`project_index` and an ONNX
scorer; ``planet_nn.search.torch_index`` runs the same loop for torch models.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from planet_nn.errors import DataError, InputError
from planet_nn.search.index_file import load_index_npz, save_index_npz
from planet_nn.search.scorer import SiameseScorer

FORMAT_VERSION = 1


@dataclasses.dataclass
class MapIndex:
    """Projected candidates of one map region (or one part of it)."""

    proj: np.ndarray  # (N, P) float32 projected map vectors
    xy_m: np.ndarray  # (N, 2) float64 candidate centres, metres
    fingerprint: str  # what the index was built from
    meta: dict[str, Any]  # grid, input_shape, part, start, stop, total, hashes

    def __len__(self) -> int:
        return len(self.proj)

    @property
    def grid_shape(self) -> tuple[int, int] | None:
        g = self.meta.get("grid") or {}
        full = "rows" in g and g["rows"] * g["cols"] == len(self)  # no window skipped as no-data
        return (g["rows"], g["cols"]) if full and self.is_complete else None

    @property
    def is_complete(self) -> bool:
        return self.meta.get("start", 0) == 0 and self.meta.get("stop", len(self)) == self.meta.get(
            "total", len(self)
        )


# ----------------------------------------------------------------------------- fingerprints


def array_hash(array: np.ndarray) -> str:
    """sha256 of an array's dtype, shape and bytes (the map image)."""
    a = np.ascontiguousarray(array)
    h = hashlib.sha256(f"{a.dtype}|{a.shape}".encode())
    h.update(a.tobytes())
    return h.hexdigest()


def make_fingerprint(scorer_sha: str, map_sha: str, grid_params: dict, input_shape: tuple[int, ...]) -> str:
    """sha256 over the three things an index depends on (and the candidate input shape)."""
    blob = json.dumps(
        {
            "v": FORMAT_VERSION,
            "scorer": scorer_sha,
            "map": map_sha,
            "grid": grid_params,
            "input": list(input_shape),
        },
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()


def image_index_fingerprint(
    scorer_sha: str, images: np.ndarray | str, grid: dict[str, Any], input_shape: tuple[int, ...]
) -> str:
    """sha256 over (scorer, map pixels or candidate views, grid, input shape), as the rover
    runtime names its cached ``index_<fingerprint>.npz``. ``images`` is the array, or the
    sha256 of the pixels of a map read by tiles (``raster_windows.scan_windows``).

    A second formula beside :func:`make_fingerprint` because the runtime's cached indexes on
    disk already carry it; both only ever compare against their own kind.
    """
    if isinstance(images, str):
        h = hashlib.sha256(f"v{FORMAT_VERSION}|{scorer_sha}|sha256:{images}".encode())
    else:
        h = hashlib.sha256(f"v{FORMAT_VERSION}|{scorer_sha}|{images.dtype}|{images.shape}".encode())
        h.update(np.ascontiguousarray(images).tobytes())
    h.update(json.dumps({**grid, "input": list(input_shape)}, sort_keys=True).encode())
    return h.hexdigest()


# ----------------------------------------------------------------------------- building


def part_range(total: int, part: tuple[int, int]) -> tuple[int, int]:
    """Rows [start, stop) of part k of n (k from 0); the parts tile [0, total) exactly."""
    k, n = part
    if n < 1 or not 0 <= k < n:
        raise InputError(f"index shard must be K/N with 0 <= K < N, got {k}/{n}")
    return (k * total) // n, ((k + 1) * total) // n


def project_index(
    scorer: SiameseScorer,
    candidates: Callable[[np.ndarray], Any],
    xy_m: np.ndarray,
    fingerprint: str,
    meta: dict[str, Any] | None = None,
    batch_size: int = 32,
    part: tuple[int, int] = (0, 1),
    progress: bool = True,
    to_numpy: Callable[[Any], np.ndarray] = np.asarray,
) -> MapIndex:
    """Run ``project_map(encode_map(candidates(idx)))`` over the rows of one part, in batches.

    ``candidates`` maps candidate indices (k,) to their (k, C, H, W) map-side images;
    ``to_numpy`` turns the scorer's (k, P) output into a numpy array.
    """
    total = len(xy_m)
    start, stop = part_range(total, part)
    chunks, input_shape = [], None
    bar = tqdm(range(start, stop, batch_size), desc="map index", unit="batch", disable=not progress)
    for b0 in bar:
        idx = np.arange(b0, min(b0 + batch_size, stop))
        images = candidates(idx)
        input_shape = tuple(images.shape[1:])
        chunks.append(to_numpy(scorer.project_map(scorer.encode_map(images))))
    if not chunks:
        raise InputError(f"index part {part[0]}/{part[1]} of {total} candidates is empty; use fewer parts")
    proj = np.ascontiguousarray(np.concatenate(chunks), dtype=np.float32)
    full_meta = {
        **(meta or {}),
        "format": FORMAT_VERSION,
        "input_shape": list(input_shape),
        "part": list(part),
        "start": start,
        "stop": stop,
        "total": total,
    }
    return MapIndex(
        proj=proj, xy_m=np.asarray(xy_m[start:stop], np.float64), fingerprint=fingerprint, meta=full_meta
    )


def merge_parts(parts: list[MapIndex]) -> MapIndex:
    """Join parts built with the same fingerprint into one complete index."""
    if not parts:
        raise InputError("no index parts to merge")
    fps = {p.fingerprint for p in parts}
    if len(fps) != 1:
        raise DataError(
            "index parts come from different models, maps or grids (fingerprints differ); rebuild them"
        )
    parts = sorted(parts, key=lambda p: p.meta["start"])
    total, pos = parts[0].meta["total"], 0
    for p in parts:
        if p.meta["start"] != pos or p.meta["total"] != total:
            raise DataError(f"index parts do not tile the candidates: expected a part starting at row {pos}")
        pos = p.meta["stop"]
    if pos != total:
        raise DataError(f"index parts cover rows 0..{pos} of {total}; build the missing parts")
    meta = {**parts[0].meta, "part": [0, 1], "start": 0, "stop": total}
    return MapIndex(
        proj=np.concatenate([p.proj for p in parts]),
        xy_m=np.concatenate([p.xy_m for p in parts]),
        fingerprint=parts[0].fingerprint,
        meta=meta,
    )


# ----------------------------------------------------------------------------- files


def save_index(index: MapIndex, path: str | os.PathLike) -> Path:
    """Write the index as an uncompressed ``.npz`` atomically (format: planet_nn.search.index_file)."""
    return save_index_npz(path, index.proj, index.xy_m, index.fingerprint, index.meta)


def load_index(
    path: str | os.PathLike, expected_fingerprint: str | None = None, allow_part: bool = False
) -> MapIndex:
    """Read an index; a corrupt, stale (fingerprint differs) or partial file is a DataError."""
    proj, xy, fingerprint, meta = load_index_npz(path, expected_fingerprint)
    index = MapIndex(proj=proj, xy_m=xy, fingerprint=fingerprint, meta=meta)
    if not allow_part and not index.is_complete:
        raise DataError(f"{path} is part {meta.get('part')} of an index; merge the parts first")
    return index


def load_or_build(
    path: str | os.PathLike, fingerprint: str, build: Callable[[], MapIndex]
) -> tuple[MapIndex, bool]:
    """The index at ``path`` if its fingerprint matches, else refuse; build and save if absent.

    Returns (index, built_now).
    """
    path = Path(path)
    if path.exists():
        return load_index(path, expected_fingerprint=fingerprint), False
    index = build()
    save_index(index, path)
    return index, True
