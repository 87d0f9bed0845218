"""``planet-nn demo --model V1_MODEL``: the rover localised with v1 through the rover runtime.

After the world is made (``planet_nn.demo``):

1. the zone's orbital products and twin world (orbital DTM + orthoimage only) are written
   to ``OUT/twin/`` laid out as a dataset (config, rig, ``zones/``, manifest), so
   :class:`planet_nn.data.twin_views.TwinViewRenderer` renders them; a second run finds
   them stamped with the same config and skips this;
2. the rover stands at a random place in the zone (heading north), its 4 views rendered
   with the dataset's camera artefacts and written at the camera's size (``view_*.png``,
   what ``localise --views`` reads and shrinks to the model's input);
3. the twin-world candidates: a uniform grid of ``step_m`` over where a rover may stand,
   rendered at the rover's heading and written as a candidate file
   (``OUT/candidates_<key>.npz``, ``planet_nn.search.candidates_file``); the key covers the world,
   the zone, the grid, the heading and the model's input size, so a second run reads it; it
   is rendered in parts (``OUT/candidates_<key>.parts/``), so an interrupted run resumes;
4. :func:`planet_nn.runtime.localise.localise_views` (onnxruntime only): first pass and
   offset correction; printed: each of the top N's error before and after the correction
   (and in ``demo.json`` with the truth and the timings); drawn (``localised.png``): the
   views, the candidates, the top N, their offset arrows and the truth on the orbital map.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.search.candidates_file import VIEW_ORDER

PART_SIZE = 64  # candidates rendered and kept on disk at a time (resume after an interruption)


def twin_dataset(pipe: Any, root: Path, zone: str) -> tuple[np.ndarray, Any, bool]:
    """The zone's orbital map, its MapGeo, and whether it was built now (else found in ``root``).

    ``root`` gets what a dataset holds for one zone (``config.yaml``, ``rig.yaml``,
    ``zones/<zone>_*``, ``manifest.json`` listing their sha256), no shards.
    """
    import cv2

    from planet_nn.base.mapgeo import MapGeo
    from planet_nn.data import shards
    from planet_nn.fileio import write_json_atomic

    digest = pipe.config_hash()
    path = root / "manifest.json"
    manifest = shards.read_manifests(root) if path.is_file() else shards.new_manifest(digest)
    orbital_json = root / "zones" / f"{zone}_orbital.json"
    before = orbital_json.stat().st_mtime_ns if orbital_json.is_file() else None
    if manifest["config_hash"] != digest:  # another world or config in this folder: start over
        manifest = shards.new_manifest(digest)
    root.mkdir(parents=True, exist_ok=True)
    pipe.save_configs(root)
    pipe.ensure_zone_files(root, zone, digest, manifest)
    manifest["files"].update(shards.zone_file_hashes(root, zone))
    write_json_atomic(path, manifest)
    orbital = cv2.imread(str(root / "zones" / f"{zone}_orbital.png"), cv2.IMREAD_UNCHANGED)
    return orbital, MapGeo.load(orbital_json), orbital_json.stat().st_mtime_ns != before


def candidate_key(pipe: Any, zone: str, region, step_m: float, yaw_deg: float, input_hw) -> str:
    """16 hex digits naming a candidate file: its format, world + config, zone, grid, heading, size."""
    from planet_nn.search.candidates_file import CANDIDATE_FORMAT

    spec = {
        "format": CANDIDATE_FORMAT,
        "config": pipe.config_hash(),
        "zone": zone,
        "region": [round(v, 6) for v in region],
        "step_m": step_m,
        "yaw_deg": yaw_deg,
        "input_hw": list(input_hw),
    }
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]


def candidate_file(
    pipe: Any, twin_root: Path, out: Path, zone: str, step_m: float, input_hw: tuple[int, int]
) -> tuple[Path, bool, float]:
    """(path, rendered now, seconds): the zone's uniform twin-view candidates at heading 0."""
    from planet_nn.data.twin_views import TwinViewRenderer, render_in_parts
    from planet_nn.search.candidates_file import write_candidates
    from planet_nn.search.grid import centre_axes
    from planet_nn.search.hybrid import uniform_candidates

    region = pipe.location_area(zone)
    path = out / f"candidates_{candidate_key(pipe, zone, region, step_m, 0.0, input_hw)}.npz"
    if path.is_file():
        return path, False, 0.0
    t0 = time.perf_counter()
    xy = uniform_candidates(region, step_m)
    renderer = TwinViewRenderer(twin_root, zone, out_hw=input_hw)
    views = render_in_parts(renderer, xy, 0.0, path.with_suffix(".parts"), PART_SIZE, "twin-world candidates")
    sun = {"elevation_deg": renderer.sun.elevation_deg, "azimuth_deg": renderer.sun.azimuth_deg}
    cols, rows = (len(a) for a in centre_axes(region, step_m, step_m))
    meta = {
        "dataset": str(twin_root),
        "zone": zone,
        "step_m": step_m,
        "region_m": list(region),
        "grid": {"rows": rows, "cols": cols},
        "sun": sun,
        "source": "planet-nn demo",
    }
    write_candidates(path, views, xy, 0.0, **meta)
    shutil.rmtree(path.with_suffix(".parts"), ignore_errors=True)
    return path, True, time.perf_counter() - t0


def run_v1(args: Any, pipe: Any, model: Path, sun: Any, out: Path, t_start: float) -> int:
    """Steps 2-5 of the v1 demo (the world is made); prints and draws the result."""
    from planet_nn.data.datasets import resize_stack
    from planet_nn.errors import InputError
    from planet_nn.fileio import save_image_atomic, write_json_atomic
    from planet_nn.render.surface import prepare_terrain
    from planet_nn.runtime.localise import localise_views
    from planet_nn.search.hybrid import uniform_candidates
    from planet_nn.search.onnx_scorer import read_model_card

    card = read_model_card(model)
    input_hw = (int(card["input"]["height"]), int(card["input"]["width"]))
    zone = pipe.world.zones[args.zone]
    region = pipe.location_area(args.zone)
    if not len(uniform_candidates(region, args.step_m)):  # before the twin world is built
        raise InputError(
            f"--step-m {args.step_m:g} leaves no candidate in the {region[2] - region[0]:g} m where a rover "
            f"may stand in the {args.zone} zone; give a smaller step"
        )
    t0 = time.perf_counter()
    orbital, geo, built = twin_dataset(pipe, out / "twin", args.zone)
    print(
        f"[2/5] orbital map {geo.width_px} x {geo.height_px} px and twin world of the {args.zone} zone "
        f"{'built' if built else 'found'} in {out / 'twin'} ({time.perf_counter() - t0:.1f} s)"
    )

    rng = np.random.default_rng(args.seed)
    (x, y), yaw = zone.sample_positions(1, rng, pipe.cfg.location_margin_m)[0], 0.0
    x, y = float(x), float(y)
    terrain = prepare_terrain(pipe.world.rover_terrain(x, y), sun, pipe.render_api.rover_cfg)
    views, _, _ = pipe.render_api.rover(terrain, x, y, yaw, args.seed, sun)
    named = zip(VIEW_ORDER, views, strict=True)
    view_paths = [str(save_image_atomic(out / f"view_{name}.png", view)) for name, view in named]
    print(
        f"[3/5] rover at ({x:.1f}, {y:.1f}) m heading 0 deg: 4 views rendered with camera artefacts "
        f"({views.shape[2]} x {views.shape[1]} px; the runtime shrinks them to {input_hw[1]} x "
        f"{input_hw[0]}) -> {out}/view_*.png"
    )

    cand_path, rendered, t_cand = candidate_file(pipe, out / "twin", out, args.zone, args.step_m, input_hw)
    with np.load(cand_path) as z:
        cand_xy = z["xy_m"]
    how = f"rendered in {t_cand:.1f} s" if rendered else "cached"
    print(
        f"[4/5] {len(cand_xy)} twin-world candidates every {args.step_m:g} m over the {args.zone} zone, "
        f"{how} -> {cand_path}"
    )

    result = localise_views(
        model, view_paths, cand_path, top=args.top, out_dir=out, yaw_deg=yaw, nms_m=args.nms_m
    )
    print(
        f"[5/5] rover runtime (onnxruntime): {result['candidates']} candidates, index "
        f"{'built' if result['index_built'] else 'cached'} in {result['index_seconds']:.2f} s, "
        f"query {result['query_seconds'] * 1e3:.1f} ms"
    )
    print("\n  rank  cand x   cand y    score   dx (m)  dy (m)   error before  after offset (m)")
    for row in result["top"]:
        before = math.hypot(row["x_m"] - x, row["y_m"] - y)
        after = math.hypot(row["est_x_m"] - x, row["est_y_m"] - y)
        row.update(error_before_m=before, error_after_m=after)
        print(
            f"  {row['rank']:>4}  {row['x_m']:6.1f}  {row['y_m']:7.1f}  {row['score']:7.2f}  "
            f"{row['dx_m']:6.2f}  {row['dy_m']:6.2f}   {before:8.1f}  {after:12.1f}"
        )
    best = result["top"][0]
    nearest = float(np.hypot(cand_xy[:, 0] - x, cand_xy[:, 1] - y).min())
    figure = draw_v1(out, orbital, geo, resize_stack(views, input_hw), cand_xy, (x, y), result)
    print(
        f"\nbest candidate: {best['error_before_m']:.1f} m from the truth before the offset correction, "
        f"{best['error_after_m']:.1f} m after (nearest candidate of the grid: {nearest:.1f} m)"
    )
    print(
        "the hybrid refinement (new candidates rendered where the offsets point) needs the twin renderer "
        "and stays on the ground side"
    )
    total = time.perf_counter() - t_start
    print(f"figure {figure}; total {total:.1f} s")
    summary = {
        "truth_xy_m": [x, y],
        "heading_deg": yaw,
        "candidates_file": str(cand_path),
        "candidates_rendered_now": rendered,
        "candidates_seconds": round(t_cand, 3),
        "query_seconds": result["query_seconds"],
        "nearest_candidate_m": nearest,
        "top": result["top"],
        "total_seconds": round(total, 3),
    }
    write_json_atomic(out / "demo.json", summary)
    return 0


def draw_v1(
    out: Path, orbital: np.ndarray, geo: Any, inputs: np.ndarray, cand_xy: np.ndarray, truth_xy, result
) -> Path:
    """The rover's 4 input views over the orbital map with candidates, top N, offset arrows, truth."""
    from matplotlib.figure import Figure

    from planet_nn.viz import _save

    fig = Figure(figsize=(12, 8.6), layout="constrained")
    grid = fig.add_gridspec(2, 4, height_ratios=[1, 3.2])
    for k, name in enumerate(VIEW_ORDER):
        ax = fig.add_subplot(grid[0, k])
        ax.imshow(inputs[k], cmap="gray", vmin=0, vmax=255)
        ax.set_title(f"rover view: {name}", fontsize=9)
        ax.axis("off")
    ax = fig.add_subplot(grid[1, :])
    x0, y0, x1, y1 = geo.bounds
    ax.imshow(orbital, cmap="gray", extent=(x0, x1, y0, y1))
    ax.plot(cand_xy[:, 0], cand_xy[:, 1], ".", ms=2, color="deepskyblue", label="candidates")
    top = result["top"]
    for row in top:
        cx, cy, ex, ey = row["x_m"], row["y_m"], row["est_x_m"], row["est_y_m"]
        ax.plot(cx, cy, "s", mfc="none", mec="yellow", ms=9, label="top N" if row["rank"] == 1 else None)
        ax.annotate("", (ex, ey), (cx, cy), arrowprops={"arrowstyle": "->", "color": "orange", "lw": 1.5})
        ax.plot(ex, ey, "x", color="orange", ms=6)
        ax.text(cx + 1.2, cy + 1.2, str(row["rank"]), color="yellow", fontsize=8)
    ax.plot([], [], "x-", color="orange", label="offset -> estimate")
    ax.plot(*truth_xy, "*", color="red", ms=14, mec="white", label="truth")
    pad = 15.0
    ax.set_xlim(max(x0, cand_xy[:, 0].min() - pad), min(x1, cand_xy[:, 0].max() + pad))
    ax.set_ylim(max(y0, cand_xy[:, 1].min() - pad), min(y1, cand_xy[:, 1].max() + pad))
    ax.set_xlabel("x east (m, world frame)")
    ax.set_ylabel("y north (m, world frame)")
    b = top[0]
    ax.set_title(
        f"v1: top {len(top)} of {result['candidates']} twin-world candidates; best "
        f"{b['error_before_m']:.1f} m -> {b['error_after_m']:.1f} m after the offset"
    )
    ax.legend(loc="lower right", fontsize=8)
    fig.suptitle("planet-nn demo (v1)")
    return _save(fig, out / "localised.png")
