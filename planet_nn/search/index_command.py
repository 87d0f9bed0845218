"""``planet-nn index``: build, merge and query map indexes from the command line.

- ``build``: the index of a map (or one shard ``--shard K/N`` of it) for a classical scorer
  or a trained model (``--checkpoint``), written to ``--out``;
- ``merge``: shards built with the same fingerprint -> one index;
- ``query``: the ``--top`` places of one query image, as JSON, optionally the score map.
"""

from __future__ import annotations

import argparse
import json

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

OUT_IS_FILE = True  # --out names the index file (the CLI checks its folder before any work)


def _read_map(path: str, geo_path: str | None) -> tuple[np.ndarray, MapGeo]:
    from planet_nn.base.pixels import read_map

    # the dtype rules of base.pixels, then uint8 as the index has always stored (exact for uint8)
    image, geo = read_map(path, geo_path)
    return np.round(image * 255.0).astype(np.uint8), geo


def _scorer(args: argparse.Namespace) -> SiameseScorer:
    if args.checkpoint:
        from planet_nn.search.adapters import load_model, torch_api
        from planet_nn.search.onnx_scorer import OnnxScorer

        scorer = load_model(args.checkpoint)
        return torch_api(scorer) if isinstance(scorer, OnnxScorer) else scorer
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
    from planet_nn.search.grid import make_grid
    from planet_nn.search.torch_index import build_index, orbital_candidates, scorer_hash

    if args.batch_size < 1:
        raise InputError(f"--batch-size must be >= 1, got {args.batch_size}")
    image, geo = _read_map(args.map, args.geo)
    region = _parse_region(args.region)
    grid = make_grid(geo, args.window_m, args.step_m, region)
    part = parse_shard(args.shard)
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
        batch_size=args.batch_size,
        part=part,
        progress=not args.quiet,
    )
    save_index(index, args.out)
    print(
        json.dumps({"index": str(args.out), "candidates": len(index), "part": list(part), "total": len(grid)})
    )
    return 0


def _cmd_merge(args: argparse.Namespace) -> int:
    index = merge_parts([load_index(p, allow_part=True) for p in args.parts])
    save_index(index, args.out)
    print(json.dumps({"index": str(args.out), "candidates": len(index)}))
    return 0


def _cmd_query(args: argparse.Namespace) -> int:
    import torch

    from planet_nn.search.grid import make_grid
    from planet_nn.search.sliding import score_map_image, sliding_search
    from planet_nn.search.torch_index import scorer_hash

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
        sp.add_argument("--map", required=True, help="orbital map image (grey PNG)")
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
