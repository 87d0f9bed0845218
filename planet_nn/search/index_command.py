"""``planet-nn index``: build, merge and query map indexes from the command line.

- ``build``: the index of a map (or one shard ``--shard K/N`` of it) for a classical scorer
  or a trained model (``--checkpoint``), written to ``--out``;
- ``merge``: shards built with the same fingerprint -> one index;
- ``query``: the ``--top`` places of one query image, as JSON, optionally the score map.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.base.mapgeo import MapGeo
from planet_nn.config import parse_shard
from planet_nn.errors import InputError
from planet_nn.search.index import (
    array_hash,
    load_index,
    make_fingerprint,
    merge_parts,
    save_index,
)
from planet_nn.search.scorer import SiameseScorer

Region = tuple[float, float, float, float]
OUT_IS_FILE = True  # --out names the index file (the CLI checks its folder before any work)


def _read_map(path: str, geo_path: str | None) -> tuple[np.ndarray, MapGeo]:
    from planet_nn.base.pixels import read_map

    # the dtype rules of base.pixels, then uint8 as the index has always stored (exact for uint8)
    image, geo = read_map(path, geo_path)
    return np.round(image * 255.0).astype(np.uint8), geo


def _map_windows(
    args: argparse.Namespace, window_m: float, step_m: float, region: Region | None, input_px: int
) -> tuple[str, dict[str, Any], np.ndarray, Callable[[np.ndarray], Any], int]:
    """(map sha256, grid params, (N, 2) centres of the windows scored, their candidate source,
    windows skipped as mostly no-data). A GeoTIFF is read by tiles (``raster_windows``)."""
    import torch

    from planet_nn.base.georaster import GeoRaster, is_geotiff
    from planet_nn.search.grid import make_grid
    from planet_nn.search.torch_index import orbital_candidates

    sidecar = Path(args.map).with_suffix(".json").is_file()
    if args.geo is not None or not is_geotiff(args.map) or sidecar:
        image, geo = _read_map(args.map, args.geo)
        grid = make_grid(geo, window_m, step_m, region)
        return array_hash(image), grid.params(), grid.xy_m, orbital_candidates(image, grid, input_px), 0
    from planet_nn.search.raster_windows import (
        NODATA_MAX_FRACTION,
        kept_windows,
        raster_windows,
        scan_windows,
    )

    raster = GeoRaster(args.map, "map")
    grid = make_grid(raster.geo, window_m, step_m, region)
    sha, nodata = scan_windows(raster, grid, progress=not getattr(args, "quiet", False))
    where = f"the map {args.map}" + (f" in --region {args.region}" if region else "")
    keep, skipped = kept_windows(nodata, where)
    windows = raster_windows(raster, grid, keep, (input_px, input_px))
    params = {**grid.params(), "crs": raster.crs.wkt, "nodata_max_fraction": NODATA_MAX_FRACTION}
    return sha, params, grid.xy_m[keep], lambda pos: torch.from_numpy(windows(pos)), skipped


def _scorer(args: argparse.Namespace) -> SiameseScorer:
    if args.checkpoint:
        from planet_nn.search.adapters import load_model, torch_api
        from planet_nn.search.ensemble import is_numpy_scorer

        scorer = load_model(args.checkpoint)
        return torch_api(scorer) if is_numpy_scorer(scorer) else scorer
    from planet_nn.search.baselines import ClassicalScorer

    return ClassicalScorer(args.scorer, seed=args.seed)


def _parse_region(text: str | None) -> tuple[float, float, float, float] | None:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4:
        raise InputError(f"--region must be x_min,y_min,x_max,y_max in metres, got {text!r}")
    return values


def _cmd_build(args: argparse.Namespace) -> int:
    from planet_nn.search.torch_index import build_index, scorer_hash

    if args.batch_size < 1:
        raise InputError(f"--batch-size must be >= 1, got {args.batch_size}")
    region = _parse_region(args.region)
    part = parse_shard(args.shard)
    map_sha, grid, xy_m, candidates, skipped = _map_windows(
        args, args.window_m, args.step_m, region, args.input_px
    )
    scorer = _scorer(args)
    shape = (1, args.input_px, args.input_px)
    fp = make_fingerprint(scorer_hash(scorer), map_sha, grid, shape)
    meta = {"grid": grid, "region": list(region) if region else None, "map": str(args.map)}
    if skipped:
        meta["skipped_nodata"] = skipped
    index = build_index(
        scorer,
        candidates,
        xy_m,
        fp,
        meta,
        batch_size=args.batch_size,
        part=part,
        progress=not args.quiet,
    )
    save_index(index, args.out)
    summary = {"index": str(args.out), "candidates": len(index), "part": list(part), "total": len(xy_m)}
    print(json.dumps({**summary, "skipped_nodata": skipped}))
    return 0


def _cmd_merge(args: argparse.Namespace) -> int:
    index = merge_parts([load_index(p, allow_part=True) for p in args.parts])
    save_index(index, args.out)
    print(json.dumps({"index": str(args.out), "candidates": len(index)}))
    return 0


def _cmd_query(args: argparse.Namespace) -> int:
    import torch

    from planet_nn.search.sliding import score_map_image, sliding_search
    from planet_nn.search.torch_index import scorer_hash

    stored = load_index(args.index)  # corrupt or partial files fail here, before any work
    g = stored.meta.get("grid") or {}
    region = stored.meta.get("region")
    shape = tuple(stored.meta["input_shape"])
    map_sha, grid, _, _, _ = _map_windows(
        args, g.get("window_m", 50.0), g.get("step_m", 5.0), tuple(region) if region else None, shape[-1]
    )
    scorer = _scorer(args)
    fp = make_fingerprint(scorer_hash(scorer), map_sha, grid, shape)
    if stored.fingerprint != fp:
        load_index(args.index, expected_fingerprint=fp)  # raises the stale-index DataError
    from planet_nn.base.pixels import read_grey

    q = torch.from_numpy(read_grey(args.query, "query"))[None, None]
    result = sliding_search(scorer, q, stored, args.top, args.nms_m)
    if args.score_map:
        from planet_nn.fileio import save_image_atomic

        save_image_atomic(args.score_map, score_map_image(result.score_map()))
    top = [[float(x), float(y), float(s)] for (x, y), s in zip(result.xy_m, result.scores, strict=True)]
    print(json.dumps({"top": top, "seconds": result.seconds}))
    return 0


COMMANDS = {"build": _cmd_build, "merge": _cmd_merge, "query": _cmd_query}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="index_command", required=True, metavar="ACTION")

    def common(sp: argparse.ArgumentParser) -> None:
        sp.add_argument(
            "--map", required=True, help="orbital map: a GeoTIFF, or a grey PNG with a JSON sidecar"
        )
        sp.add_argument("--geo", help="its MapGeo JSON sidecar (default: the map path with .json)")
        sp.add_argument(
            "--scorer", default="ncc", choices=["sad", "ssd", "ncc", "random"], help="classical scorer"
        )
        sp.add_argument(
            "--checkpoint",
            help="this trained model (.pt checkpoint or exported folder) instead of a classical scorer",
        )
        sp.add_argument("--seed", type=int, default=0, help="seed of the random scorer")

    b = sub.add_parser("build", help="compute the index (or one shard of it)")
    common(b)
    b.add_argument("--window-m", type=float, default=50.0, help="candidate window side, metres")
    b.add_argument("--step-m", type=float, default=5.0, help="grid step, metres")
    b.add_argument("--region", help="x_min,y_min,x_max,y_max in metres (default: the whole map)")
    b.add_argument("--input-px", type=int, default=224, help="side of the scorer's input image, px")
    b.add_argument("--batch-size", type=int, default=32, help="windows per forward")
    b.add_argument("--shard", default="0/1", help="build shard K of N (K from 0), e.g. 1/4")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.add_argument("--out", required=True, help="index file (.npz)")
    m = sub.add_parser("merge", help="join index shards into one index")
    m.add_argument("parts", nargs="+", help="shard files")
    m.add_argument("--out", required=True, help="merged index file (.npz)")
    q = sub.add_parser("query", help="rank every candidate of an index for one query image")
    common(q)
    q.add_argument("--index", required=True, help="index file (.npz)")
    q.add_argument("--query", required=True, help="grey query image of the index's input size")
    q.add_argument("--top", type=int, default=10, help="places to print (default 10)")
    q.add_argument("--nms-m", type=float, default=0.0, help="minimum distance between printed places, metres")
    q.add_argument("--score-map", help="write the score map as a PNG here")


def run(args: argparse.Namespace) -> int:
    return COMMANDS[args.index_command](args)
