"""The map index: each candidate's ``project_map(encode_map(window))``, computed once.

File format (``.npz``, uncompressed, readable with numpy alone, e.g. by the rover runtime):

- ``proj``: (N, P) float32, the projected map vectors, candidates in grid row-major order;
- ``xy_m``: (N, 2) float64, the candidate centres (x east, y north) in map metres;
- ``fingerprint``: str, sha256 of (scorer weights hash, map bytes hash, grid parameters);
- ``meta``: str, JSON: grid parameters, input shape, part (k, n) and row range, hashes.

An index is reused only when its fingerprint matches what the caller would build; a
stale, foreign or corrupt file is refused with a :class:`DataError`. Big maps are built in
parts (``part=(k, n)``, k from 0) on several processes or machines and merged.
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
import torch
from tqdm import tqdm

from planet_nn.errors import DataError, InputError
from planet_nn.index_file import load_index_npz, save_index_npz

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
        return (g["rows"], g["cols"]) if "rows" in g and self.is_complete else None

    @property
    def is_complete(self) -> bool:
        return self.meta.get("start", 0) == 0 and self.meta.get("stop", len(self)) == self.meta.get(
            "total", len(self)
        )

    @property
    def proj_tensor(self) -> torch.Tensor:
        """(N, P) float32 tensor sharing memory with ``proj``."""
        return torch.from_numpy(self.proj)


# ----------------------------------------------------------------------------- fingerprints


def scorer_hash(scorer: Any) -> str:
    """sha256 of what determines a scorer's outputs.

    A ``torch.nn.Module``: its class and every state_dict tensor (name, dtype, shape, bytes).
    Anything else: its own ``fingerprint()`` method, else its class name.
    """
    h = hashlib.sha256(type(scorer).__qualname__.encode())
    if isinstance(scorer, torch.nn.Module):
        for name, t in sorted(scorer.state_dict().items()):
            t = t.detach().cpu().contiguous()
            h.update(f"{name}|{t.dtype}|{tuple(t.shape)}".encode())
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    elif callable(getattr(scorer, "fingerprint", None)):
        h.update(str(scorer.fingerprint()).encode())
    return h.hexdigest()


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


# ----------------------------------------------------------------------------- building


def part_range(total: int, part: tuple[int, int]) -> tuple[int, int]:
    """Rows [start, stop) of part k of n (k from 0); the parts tile [0, total) exactly."""
    k, n = part
    if n < 1 or not 0 <= k < n:
        raise InputError(f"index part must be K/N with 0 <= K < N, got {k}/{n}")
    return (k * total) // n, ((k + 1) * total) // n


def parse_part(text: str) -> tuple[int, int]:
    """``"K/N"`` -> (K, N)."""
    try:
        k, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise InputError(f"--part must look like K/N (e.g. 0/4), got {text!r}") from None
    part_range(1, (k, n))
    return k, n


def build_index(
    scorer: Any,
    candidates: Callable[[np.ndarray], torch.Tensor],
    xy_m: np.ndarray,
    fingerprint: str,
    meta: dict[str, Any] | None = None,
    batch_size: int = 32,
    part: tuple[int, int] = (0, 1),
    progress: bool = True,
) -> MapIndex:
    """Run ``project_map(encode_map(candidates(idx)))`` over the rows of one part, in batches.

    ``candidates`` maps candidate indices (k,) to their (k, C, H, W) map-side images.
    A ``torch.nn.Module`` scorer is put in eval mode for the build (and restored).
    """
    total = len(xy_m)
    start, stop = part_range(total, part)
    was_training = isinstance(scorer, torch.nn.Module) and scorer.training
    if was_training:
        scorer.eval()
    chunks, input_shape = [], None
    try:
        with torch.inference_mode():
            bar = tqdm(range(start, stop, batch_size), desc="map index", unit="batch", disable=not progress)
            for b0 in bar:
                idx = np.arange(b0, min(b0 + batch_size, stop))
                images = candidates(idx)
                input_shape = tuple(images.shape[1:])
                proj = scorer.project_map(scorer.encode_map(images))
                chunks.append(proj.float().cpu().numpy())
    finally:
        if was_training:
            scorer.train()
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
    """Write the index as an uncompressed ``.npz`` atomically (format: planet_nn.index_file)."""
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


# ----------------------------------------------------------------------------- command line


def _read_map(path: str, geo_path: str | None):
    import cv2

    from planet_nn.base.mapgeo import MapGeo

    image = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise InputError(f"map image {path} is missing or not an image")
    geo = MapGeo.load(geo_path or Path(path).with_suffix(".json"))
    if image.shape != (geo.height_px, geo.width_px):
        raise InputError(
            f"map {path} is {image.shape} px but its sidecar says {geo.height_px}x{geo.width_px}"
        )
    return image, geo


def _scorer(args):
    if args.checkpoint:
        from planet_nn.evaluation import load_checkpoint_scorer

        return load_checkpoint_scorer(args.checkpoint)
    from planet_nn.search.baselines import ClassicalScorer

    return ClassicalScorer(args.scorer, seed=args.seed)


def _parse_region(text: str | None):
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4:
        raise InputError(f"--region must be x_min,y_min,x_max,y_max in metres, got {text!r}")
    return values


def _cmd_build(args) -> int:
    from planet_nn.search.grid import make_grid, orbital_candidates

    image, geo = _read_map(args.map, args.geo)
    region = _parse_region(args.region)
    grid = make_grid(geo, args.window_m, args.step_m, region)
    part = parse_part(args.part)
    scorer = _scorer(args)
    shape = (1, args.input_px, args.input_px)
    fp = make_fingerprint(scorer_hash(scorer), array_hash(image), grid.params(), shape)
    meta = {"grid": grid.params(), "region": list(region) if region else None, "map": str(args.map)}
    index = build_index(
        scorer,
        orbital_candidates(image, grid, args.input_px),
        grid.xy_m,
        fp,
        meta,
        args.batch_size,
        part,
        not args.quiet,
    )
    save_index(index, args.out)
    print(
        json.dumps({"index": str(args.out), "candidates": len(index), "part": list(part), "total": len(grid)})
    )
    return 0


def _cmd_merge(args) -> int:
    index = merge_parts([load_index(p, allow_part=True) for p in args.parts])
    save_index(index, args.out)
    print(json.dumps({"index": str(args.out), "candidates": len(index)}))
    return 0


def _cmd_query(args) -> int:

    from planet_nn.search.grid import make_grid
    from planet_nn.search.sliding import score_map_image, sliding_search

    image, geo = _read_map(args.map, args.geo)
    stored = load_index(args.index)  # corrupt or partial files fail here, before any work
    g = stored.meta.get("grid") or {}
    region = stored.meta.get("region")
    grid = make_grid(geo, g.get("window_m", 50.0), g.get("step_m", 5.0), tuple(region) if region else None)
    scorer = _scorer(args)
    shape = tuple(stored.meta["input_shape"])
    fp = make_fingerprint(scorer_hash(scorer), array_hash(image), grid.params(), shape)
    if stored.fingerprint != fp:
        load_index(args.index, expected_fingerprint=fp)  # raises the stale-index DataError
    from planet_nn.base.pixels import read_grey

    q = torch.from_numpy(read_grey(args.query, "query"))[None, None]
    result = sliding_search(scorer, q, stored, args.top_n, args.nms_radius_m)
    if args.score_map:
        from planet_nn.fileio import save_image_atomic

        save_image_atomic(args.score_map, score_map_image(result.score_map()))
    top = [[float(x), float(y), float(s)] for (x, y), s in zip(result.xy_m, result.scores, strict=True)]
    print(json.dumps({"top": top, "seconds": result.seconds}))
    return 0


def build_parser():
    import argparse

    p = argparse.ArgumentParser(
        prog="python -m planet_nn.search.index", description="build, merge and query map indexes"
    )
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp):
        sp.add_argument("--map", required=True, help="orbital map image (grey PNG)")
        sp.add_argument("--geo", help="its MapGeo JSON sidecar (default: the map path with .json)")
        sp.add_argument(
            "--scorer", default="ncc", choices=["sad", "ssd", "ncc", "random"], help="classical scorer"
        )
        sp.add_argument("--checkpoint", help="use this trained model instead of a classical scorer")
        sp.add_argument("--seed", type=int, default=0, help="seed of the random scorer")

    b = sub.add_parser("build", help="compute the index (or one part of it)")
    common(b)
    b.add_argument("--window-m", type=float, default=50.0, help="candidate window side, metres")
    b.add_argument("--step-m", type=float, default=5.0, help="grid step, metres")
    b.add_argument("--region", help="x_min,y_min,x_max,y_max in metres (default: the whole map)")
    b.add_argument("--input-px", type=int, default=224, help="side of the scorer's input image, px")
    b.add_argument("--batch-size", type=int, default=32, help="windows per forward")
    b.add_argument("--part", default="0/1", help="build part K of N (K from 0), e.g. 1/4")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.add_argument("--out", required=True, help="index file (.npz)")
    m = sub.add_parser("merge", help="join index parts into one index")
    m.add_argument("parts", nargs="+", help="part files")
    m.add_argument("--out", required=True, help="merged index file (.npz)")
    q = sub.add_parser("query", help="rank every candidate of an index for one query image")
    common(q)
    q.add_argument("--index", required=True, help="index file (.npz)")
    q.add_argument("--query", required=True, help="grey query image of the index's input size")
    q.add_argument("--top-n", type=int, default=10, help="places to print")
    q.add_argument("--nms-radius-m", type=float, default=0.0, help="minimum distance between printed places")
    q.add_argument("--score-map", help="write the score map as a PNG here")
    return p


def main(argv: list[str] | None = None) -> int:
    import sys

    from planet_nn.errors import PlanetNNError

    args = build_parser().parse_args(argv)
    try:
        return {"build": _cmd_build, "merge": _cmd_merge, "query": _cmd_query}[args.command](args)
    except PlanetNNError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
