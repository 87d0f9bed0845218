"""``planet-nn localise``: where on the orbital map is the rover? onnxruntime only, no torch.

1. load the exported model (``OnnxScorer``) and the orbital map (grey image + JSON sidecar
   with the ``MapGeo`` fields: x_min_m, y_max_m, res_m, width_px, height_px);
2. build the map index (``map_tower.onnx`` over every window of ``window_m`` at ``step_m``,
   row-major from the map's north-west corner, as ``planet_nn.search.grid``) or load it from
   the cached ``OUT/index_<fingerprint>.npz``;
3. encode the query (the square top-down reprojection of the rover's views, resized to the
   model input), score every candidate through ``head.onnx``, print the top N as
   (x, y, score) in map metres and write ``OUT/localise.json``.

v1 (MatchOffsetNet) models are refused: their map side is views rendered in the twin
world, and the renderer is torch code that does not run here.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from planet_nn.errors import DataError, InputError
from planet_nn.fileio import write_json_atomic
from planet_nn.geometry.mapgeo import MapGeo
from planet_nn.runtime.index_io import load_index_npz, save_index_npz
from planet_nn.runtime.onnx_scorer import OnnxScorer

INDEX_FORMAT = 1


def read_grey(path: str | Path, what: str) -> np.ndarray:
    """(H, W) float32 in [0, 1] from an 8- or 16-bit grey (or colour) image file."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{what} image {path} does not exist")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"cannot read the {what} image {path}; give a PNG/TIFF/JPEG file")
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
    if img.dtype == np.uint8:
        return img.astype(np.float32) / 255.0
    if img.dtype == np.uint16:
        return img.astype(np.float32) / 65535.0
    img = img.astype(np.float32)
    if not np.isfinite(img).all():
        raise InputError(f"the {what} image {path} contains NaN or infinite values")
    return img


def grid_centres(geo: MapGeo, window_m: float, step_m: float) -> tuple[np.ndarray, tuple[int, int]]:
    """(N, 2) window centres (x, y), row-major from the north-west corner, and (rows, cols)."""
    if not step_m > 0:
        raise InputError(f"--step-m must be positive (e.g. 5), got {step_m:g}")
    x0, y0, x1, y1 = geo.bounds
    if min(x1 - x0, y1 - y0) < window_m - 1e-6:
        raise InputError(
            f"the map ({x1 - x0:.1f} m x {y1 - y0:.1f} m) is smaller than one {window_m:g} m window; "
            "use a larger map"
        )
    cols = int(np.floor((x1 - x0 - window_m) / step_m + 1e-9)) + 1
    rows = int(np.floor((y1 - y0 - window_m) / step_m + 1e-9)) + 1
    xs = x0 + window_m / 2 + step_m * np.arange(cols)
    ys = y1 - window_m / 2 - step_m * np.arange(rows)
    xx, yy = np.meshgrid(xs, ys)
    return np.stack([xx.ravel(), yy.ravel()], axis=1), (rows, cols)


def map_windows(image: np.ndarray, geo: MapGeo, xy_m: np.ndarray, window_m: float, size_hw: tuple[int, int]):
    """(k, 1, H, W) float32 model inputs of the windows centred at ``xy_m`` (k, 2)."""
    n = int(round(window_m / geo.res_m))
    j0 = np.clip(
        np.rint((xy_m[:, 0] - window_m / 2 - geo.x_min_m) / geo.res_m).astype(int), 0, geo.width_px - n
    )
    i0 = np.clip(
        np.rint((geo.y_max_m - (xy_m[:, 1] + window_m / 2)) / geo.res_m).astype(int), 0, geo.height_px - n
    )
    h, w = size_hw
    out = np.empty((len(xy_m), 1, h, w), np.float32)
    for k in range(len(xy_m)):
        crop = image[i0[k] : i0[k] + n, j0[k] : j0[k] + n]
        out[k, 0] = crop if crop.shape == (h, w) else cv2.resize(crop, (w, h), interpolation=cv2.INTER_AREA)
    return out


def query_input(image: np.ndarray, size_hw: tuple[int, int], path: str) -> np.ndarray:
    """(1, 1, H, W) model input from a square top-down query image of any side."""
    h, w = image.shape
    if h != w:
        raise InputError(
            f"query image {path} is {w} x {h} px; it must be the square top-down reprojection of the "
            f"{'window'} (any side, resized to the model's {size_hw[1]} x {size_hw[0]} px)"
        )
    if h < 16:
        raise InputError(f"query image {path} is only {w} x {h} px; give the top-down reprojection")
    out = image if (h, w) == size_hw else cv2.resize(image, size_hw[::-1], interpolation=cv2.INTER_AREA)
    return out[None, None].astype(np.float32)


def index_fingerprint(scorer: OnnxScorer, image: np.ndarray, grid: dict[str, Any]) -> str:
    """sha256 over (model graphs, map pixels, grid, input shape)."""
    h = hashlib.sha256(f"v{INDEX_FORMAT}|{scorer.fingerprint()}|{image.dtype}|{image.shape}".encode())
    h.update(np.ascontiguousarray(image).tobytes())
    h.update(json.dumps({**grid, "input": [scorer.in_channels, *scorer.input_hw]}, sort_keys=True).encode())
    return h.hexdigest()


def build_map_index(
    scorer: OnnxScorer, image: np.ndarray, geo: MapGeo, xy_m: np.ndarray, window_m: float, batch: int = 64
) -> np.ndarray:
    """(N, P) projected map vectors of every window, in batches, with a progress bar."""
    from tqdm import tqdm  # pure-python progress bar (no torch)

    chunks = []
    for b0 in tqdm(range(0, len(xy_m), batch), desc="map index", unit="batch"):
        windows = map_windows(image, geo, xy_m[b0 : b0 + batch], window_m, scorer.input_hw)
        chunks.append(scorer.project_map(scorer.encode_map(windows)))
    return np.ascontiguousarray(np.concatenate(chunks), dtype=np.float32)


def localise(
    model_dir: str | Path,
    map_path: str | Path,
    query_path: str | Path,
    geo_path: str | Path | None = None,
    top: int = 5,
    step_m: float = 5.0,
    window_m: float | None = None,
    out_dir: str | Path = "localise_out",
    threads: int = 0,
    batch: int = 64,
) -> dict[str, Any]:
    """Run the whole localisation; returns the JSON result (also written to out_dir)."""
    if top < 1:
        raise InputError(f"--top must be >= 1, got {top}")
    if not step_m > 0:
        raise InputError(f"--step-m must be positive (e.g. 5), got {step_m:g}")
    scorer = OnnxScorer(model_dir, threads=threads)
    if scorer.has_offset or scorer.in_channels != 1:
        raise InputError(
            f"model {scorer.name} takes {scorer.in_channels}-channel stacked views (v1): its map side is "
            "twin-world renders, which the runtime cannot make; use a v0 (matchnet) export here"
        )
    window_m = scorer.window_m if window_m is None else float(window_m)
    if not window_m > 0:
        raise InputError(f"--window-m must be positive, got {window_m:g}")
    map_path = Path(map_path)
    geo_path = Path(geo_path) if geo_path is not None else map_path.with_suffix(".json")
    if not geo_path.is_file():
        raise InputError(f"the map's georeference sidecar {geo_path} does not exist; pass --geo")
    try:
        geo = MapGeo.load(geo_path)
    except (DataError, InputError, TypeError) as exc:
        raise InputError(f"bad georeference {geo_path}: {exc}") from None
    image = read_grey(map_path, "map")
    if image.shape != (geo.height_px, geo.width_px):
        raise InputError(
            f"map image {map_path} is {image.shape[1]} x {image.shape[0]} px but {geo_path} says "
            f"{geo.width_px} x {geo.height_px}; use the map's own sidecar"
        )
    query = query_input(read_grey(query_path, "query"), scorer.input_hw, str(query_path))
    xy_m, (rows, cols) = grid_centres(geo, window_m, step_m)
    grid = {"window_m": window_m, "step_m": float(step_m), "rows": rows, "cols": cols, "geo": geo.to_json()}
    fingerprint = index_fingerprint(scorer, image, grid)
    out = Path(out_dir)
    index_path = out / f"index_{fingerprint[:16]}.npz"
    t0 = time.perf_counter()
    if index_path.exists():
        proj, _, _ = load_index_npz(index_path, expected_fingerprint=fingerprint)
        built = False
    else:
        proj = build_map_index(scorer, image, geo, xy_m, window_m, batch)
        n = len(proj)
        meta = {"format": INDEX_FORMAT, "grid": grid, "input_shape": [1, *scorer.input_hw], "part": [0, 1]}
        meta.update({"model": str(model_dir), "map": str(map_path), "start": 0, "stop": n, "total": n})
        save_index_npz(index_path, proj, xy_m, fingerprint, meta)
        built = True
    t_index = time.perf_counter() - t0
    t0 = time.perf_counter()
    f_q = scorer.encode_query(query)
    scores = scorer.score_projected(f_q, proj)
    t_query = time.perf_counter() - t0
    k = min(top, len(scores))
    best = np.argsort(-scores, kind="stable")[:k]
    result = {
        "model": str(model_dir),
        "map": str(map_path),
        "query": str(query_path),
        "window_m": window_m,
        "step_m": float(step_m),
        "candidates": int(len(scores)),
        "grid_shape": [rows, cols],
        "index": str(index_path),
        "index_built": built,
        "index_seconds": round(t_index, 4),
        "query_seconds": round(t_query, 4),
        "top": [
            {"rank": r + 1, "x_m": float(xy_m[i, 0]), "y_m": float(xy_m[i, 1]), "score": float(scores[i])}
            for r, i in enumerate(best)
        ],
    }
    write_json_atomic(out / "localise.json", result)
    return result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", required=True, help="folder written by planet-nn export")
    parser.add_argument("--map", required=True, help="orbital map image (grey PNG/TIFF) with a .json sidecar")
    parser.add_argument("--geo", default=None, help="georeference sidecar (default: the map path with .json)")
    parser.add_argument(
        "--query", default=None, help="square top-down reprojection of the rover's views (v0)"
    )
    parser.add_argument(
        "--views", nargs=4, default=None, metavar="VIEW", help="4 rover views (v1; not supported here)"
    )
    parser.add_argument("--top", type=int, default=5, help="how many best candidates to print (default 5)")
    parser.add_argument("--step-m", type=float, default=5.0, help="candidate spacing in metres (default 5)")
    parser.add_argument(
        "--window-m", type=float, default=None, help="window side in metres (default: model card)"
    )
    parser.add_argument("--out", default="localise_out", help="folder for localise.json and the cached index")
    parser.add_argument("--threads", type=int, default=0, help="onnxruntime threads (0 = all cores)")
    parser.add_argument("--batch", type=int, default=64, help="map windows per map_tower call")


def run(args: argparse.Namespace) -> int:
    if args.views is not None:
        raise InputError(
            "--views needs a v1 model and twin-world candidate renders, which the runtime cannot make; "
            "pass --query with the top-down reprojection and a v0 model"
        )
    if args.query is None:
        raise InputError("give --query QUERY.png (the square top-down reprojection of the rover's views)")
    if args.batch < 1:
        raise InputError(f"--batch must be >= 1, got {args.batch}")
    result = localise(
        args.model,
        args.map,
        args.query,
        geo_path=args.geo,
        top=args.top,
        step_m=args.step_m,
        window_m=args.window_m,
        out_dir=args.out,
        threads=args.threads,
        batch=args.batch,
    )
    print(
        f"{result['candidates']} candidates ({result['grid_shape'][0]} x {result['grid_shape'][1]}), "
        f"index {'built' if result['index_built'] else 'cached'} in {result['index_seconds']:.2f} s, "
        f"query {result['query_seconds'] * 1000:.1f} ms"
    )
    print("rank      x_m        y_m      score")
    for t in result["top"]:
        print(f"{t['rank']:4d} {t['x_m']:10.2f} {t['y_m']:10.2f} {t['score']:10.4f}")
    print(f"wrote {Path(args.out) / 'localise.json'}")
    return 0
