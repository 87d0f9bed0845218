"""``planet-nn localise``: where on the orbital map is the rover? onnxruntime only, no torch.

1. load the exported model (``OnnxScorer``; ``EnsembleScorer`` for an ensemble of v0 models)
   and the orbital map: a grey image + JSON sidecar
   with the ``MapGeo`` fields (x_min_m, y_max_m, res_m, width_px, height_px), or a GeoTIFF
   read by tiles with its CRS (``planet_nn.runtime.map_input``);
2. build the map index (``map_tower.onnx`` over every window of ``window_m`` at ``step_m``,
   row-major from the map's north-west corner: ``planet_nn.search.grid``) or load it from
   the cached ``OUT/index_<fingerprint>.npz`` (``planet_nn.search.index``);
3. encode the query (the square top-down reprojection of the rover's views, resized to the
   model input), score every candidate through ``head.onnx``, print the top N as
   (x, y, score) in map metres and write ``OUT/localise.json``; with ``--refine-top K`` (or a
   card measured with it) the top K cells first take the best score of a few windows inside
   them (``runtime/sub_cells.py``).

v1 (MatchOffsetNet): the map side is views rendered in the twin world, and the renderer is
torch code that does not run here, so the candidates come pre-rendered (thesis 4.4.1.4:
"a dataset of uniformly distributed locations should be rendered beforehand") in a
candidate file (``planet_nn.search.candidates_file``: views, places, the heading they were
rendered at); ``--views`` gives the rover's 4 images. First pass: one query-tower forward and
a matrix product against the cached index of the candidates' projected vectors; offset
correction: each of the top N also reports the predicted offset and candidate + offset. The
hybrid refinement (render new candidates where the offsets point) needs the renderer and
stays on the ground side. A v0 model given v1 flags, or the reverse, is one line.

The grid, the windows, the index and the ranking are the numpy core of ``planet_nn.search``;
this module adds the image files, the ONNX scorer's checks and the command.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from planet_nn.base.pixels import read_grey, to_unit_float
from planet_nn.errors import DataError, InputError
from planet_nn.fileio import write_json_atomic
from planet_nn.runtime.map_input import add_map_coordinates, map_candidates
from planet_nn.runtime.rover_views import RoverQuery
from planet_nn.runtime.sub_cells import Refiner, sub_cell_refiner
from planet_nn.search.candidates_file import read_candidates
from planet_nn.search.ensemble import ExportedScorer, open_exported
from planet_nn.search.index import MapIndex, image_index_fingerprint, load_or_build, project_index
from planet_nn.search.looks import (
    add_rotation_looks_argument,
    measured_rotation_looks,
    turns_text,
    with_rotation_looks,
)
from planet_nn.search.mirrored import measured_with_mirror, mirrored_for_model
from planet_nn.search.onnx_scorer import OnnxScorer
from planet_nn.search.ranking import top_places
from planet_nn.search.refine import measured_refinement
from planet_nn.search.sun_align import align, map_sun_azimuth, model_sun_azimuth
from planet_nn.search.sun_rotation import check_heading_step, heading_bins_deg

SUN_ALIGN_MODES = ("auto", "on", "off")
NONFINITE_HINT = "the model is broken (a diverged run?): export it again from a finite checkpoint"


def check_search_flags(
    top: int = 1, step_m: float = 1.0, nms_m: float = 0.0, threads: int = 0, refine_top: int | None = None
) -> None:
    """InputError for a flag of ``localise`` / ``demo`` out of range, before any work."""
    if top < 1:
        raise InputError(f"--top must be >= 1, got {top}")
    if refine_top is not None and refine_top < 0:
        raise InputError(f"--refine-top must be >= 0 (0 = off), got {refine_top}")
    if not step_m > 0 or not np.isfinite(step_m):
        raise InputError(f"--step-m must be positive (e.g. 5), got {step_m:g}")
    if not nms_m >= 0 or not np.isfinite(nms_m):
        raise InputError(f"--nms-m must be >= 0 (0 = off), got {nms_m:g}")
    if threads < 0:
        raise InputError(f"--threads must be >= 0 (0 = all cores), got {threads}")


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


def cached_index(
    scorer: ExportedScorer,
    out: Path,
    images: np.ndarray,
    grid: dict[str, Any],
    xy_m: np.ndarray,
    candidates: Callable[[np.ndarray], np.ndarray],
    meta: dict[str, Any],
    batch_size: int,
) -> tuple[np.ndarray, Path, bool, float]:
    """(proj, path, built_now, seconds): the index at OUT/index_<fp>.npz, built and saved if absent.

    The fingerprint covers the graphs, ``images`` (the map or the candidate views), ``grid``
    and the model input; ``candidates`` maps indices (k,) to (k, C, H, W) model inputs.
    """
    input_shape = (scorer.in_channels, *scorer.input_hw)
    fingerprint = image_index_fingerprint(scorer.fingerprint(), images, grid, input_shape)
    index_path = out / f"index_{fingerprint[:16]}.npz"

    def build() -> MapIndex:
        index = project_index(scorer, candidates, xy_m, fingerprint, meta, batch_size)
        if not np.isfinite(index.proj).all():  # never cached: a rebuild would give the same NaN
            raise DataError(f"the model gives non-finite map features (NaN or inf); {NONFINITE_HINT}")
        return index

    t0 = time.perf_counter()
    index, built = load_or_build(index_path, fingerprint, build)
    return index.proj, index_path, built, time.perf_counter() - t0


def sun_alignment(
    scorer: ExportedScorer,
    mode: str,
    map_path: str | Path,
    geo_path: str | Path | None,
    map_sun_azimuth_deg: float | None,
) -> tuple[Any, dict[str, Any]]:
    """The scorer turned toward the model's training sun, and what was done (``localise.json``).

    ``mode`` ``off``: as it is; ``on``: both suns must be known (an InputError otherwise);
    ``auto``: turned when both are known, else left as it is with the reason recorded.
    """
    if mode not in SUN_ALIGN_MODES:
        raise InputError(f"--sun-align must be one of {', '.join(SUN_ALIGN_MODES)}, got {mode!r}")
    if map_sun_azimuth_deg is not None and not np.isfinite(map_sun_azimuth_deg):
        raise InputError(
            f"--map-sun-azimuth-deg must be a finite number of degrees, got {map_sun_azimuth_deg}"
        )
    if mode == "off":
        return scorer, {"applied": False, "reason": "--sun-align off"}
    sidecar = Path(geo_path) if geo_path is not None else Path(map_path).with_suffix(".json")
    map_az = map_sun_azimuth_deg if map_sun_azimuth_deg is not None else map_sun_azimuth(sidecar)
    model_az = model_sun_azimuth(scorer)
    if mode == "auto" and (map_az is None or model_az is None):
        missing = (
            "the map's sun (--map-sun-azimuth-deg)" if map_az is None else "the model card's training_sun"
        )
        return scorer, {"applied": False, "reason": f"auto: {missing} unknown"}
    turned, record = align(scorer, map_az, model_az, f"the map {map_path} (give --map-sun-azimuth-deg)")
    return turned, {"applied": True, **record}


def heading_turn(
    mode: str, yaw_deg: float, sun: dict[str, Any], card: dict[str, Any], step_deg: float = 0.0
) -> tuple[float, dict[str, Any]]:
    """(the turn of query and windows in degrees, what was done for ``localise.json``).

    Applied (``on``, or ``auto`` for a model whose card measured it and a heading off the image
    axes), the turn is the rover's heading modulo 90 deg, rounded to a multiple of ``step_deg``
    unless that is 0 (``binned_axis_turn_deg``: one cached map index per bin), plus, when
    ``sun`` was applied, the quarter turns that then bring the map's light nearest the model's
    (``query_turns_deg``); ``sun`` is updated to say so. Not applied, the turn is 0 and the sun
    alignment's quarter turns (a wrapper) stand.
    """
    from planet_nn.search.sun_rotation import (
        binned_axis_turn_deg,
        camera_axis_turn_deg,
        fold_to_axes_deg,
        measured_with_heading_alignment,
        query_turns_deg,
    )

    yaw = np.array([np.radians(yaw_deg)])
    exact = float(camera_axis_turn_deg(yaw)[0])
    axis = float(binned_axis_turn_deg(yaw, step_deg)[0])
    if mode == "off":
        return 0.0, {"applied": False, "reason": "--heading-align off"}
    if mode == "auto":
        why = None
        if not measured_with_heading_alignment(card):
            why = "the model card has no evaluation measured with heading alignment"
        elif axis == 0.0:
            why = "the heading is a multiple of 90 deg" + (
                f" within half a {step_deg:g} deg bin" if exact != 0.0 else ""
            )
        if why:
            return 0.0, {"applied": False, "reason": f"auto: {why}"}
    if sun["applied"]:
        map_az, model_az = sun["map_sun_azimuth_deg"], sun["model_sun_azimuth_deg"]
        turn = float(query_turns_deg(yaw, True, "quarter", map_az, model_az, step_deg)[0])
        sun["quarter_turns"] = int(round((turn - axis) / 90.0)) % 4
        sun["seen_sun_azimuth_deg"] = (map_az - turn) % 360.0
    else:
        turn = axis
    record = {"applied": True, "yaw_deg": float(yaw_deg), "axis_turn_deg": axis, "turn_deg": turn}
    if step_deg:  # the cameras lie this far off the image axes: the bin's price
        record.update(step_deg=float(step_deg), cameras_off_axes_deg=float(fold_to_axes_deg(exact - axis)))
    return turn, record


@dataclasses.dataclass
class HeadingSearches:
    """What a v0 search scores at a rover heading: the scorer and the map's candidates, turned
    as ``heading_turn`` says (the windows resampled turned and the unturned scorer when heading
    alignment applies, else the sun alignment's scorer and the plain windows)."""

    unturned: Any  # the scorer before sun alignment (mirrored if asked)
    aligned: Any  # the scorer after it (a quarter-turn wrapper when it applied)
    maps: Any  # runtime.map_input.MapCandidates of the map, unturned
    sun: dict[str, Any]  # sun_alignment's record
    mode: str  # --heading-align
    step_deg: float  # --heading-step-deg (0: the heading itself)

    def at(self, yaw_deg: float) -> tuple[float, dict[str, Any], Any, Any]:
        """(turn deg, localise.json's heading_align, scorer, candidates) for a rover at
        ``yaw_deg``; ``self.sun`` then records the quarter turns heading alignment took."""
        turn, record = heading_turn(self.mode, yaw_deg, self.sun, self.unturned.card, self.step_deg)
        if record["applied"]:
            return turn, record, self.unturned, self.maps.turned(turn, self.aligned.input_hw)
        return turn, record, self.aligned, self.maps

    def prebuild(self, out: Path, meta: dict[str, Any], batch_size: int) -> dict[str, Any]:
        """Every bin's map index cached in ``out`` as a rover of that bin's heading would build
        it (``cached_index``: those already there are reused); the record for
        ``localise.json``: the bins' turns, how many were built and the seconds."""
        t0, turns, built = time.perf_counter(), [], 0
        for axis in heading_bins_deg(self.step_deg):  # a rover heading that bin's turn
            turn, _, scorer, maps = dataclasses.replace(self, sun=dict(self.sun)).at(float(axis))
            bin_meta = {**meta, "grid": maps.grid}
            built += int(
                cached_index(
                    scorer, out, maps.pixels, maps.grid, maps.xy_m, maps.windows, bin_meta, batch_size
                )[2]
            )
            turns.append(turn)
        return {
            "step_deg": self.step_deg,
            "turns_deg": turns,
            "built": built,
            "seconds": round(time.perf_counter() - t0, 3),
        }


def rank(
    scorer: ExportedScorer,
    query: np.ndarray,
    proj: np.ndarray,
    xy_m: np.ndarray,
    top: int,
    nms_m: float = 0.0,
    refine: Refiner | None = None,
) -> dict[str, Any]:
    """Encode the query, score every candidate, the top N (with offsets for v1 models).

    ``refine`` (v0, ``runtime/sub_cells.py``): re-rank the top K cells by their best sub-cell
    window before the top N are taken; each place then also gets that window's centre
    (``refined_x_m``, ``refined_y_m``) and the query time includes the refinement.
    """
    t0 = time.perf_counter()
    f_q = scorer.encode_query(query)
    if scorer.has_offset:
        scores, offsets = scorer.score_and_offset(f_q, proj)
    else:
        scores, offsets = scorer.score_projected(f_q, proj), None
    if not np.isfinite(scores).all() or (offsets is not None and not np.isfinite(offsets).all()):
        raise DataError(f"the model gives non-finite scores (NaN or inf) for this query; {NONFINITE_HINT}")
    refined_xy = None
    if refine is not None:
        scores, refined_xy = refine(f_q, np.asarray(scores, np.float32))
    t_query = time.perf_counter() - t0
    best = top_places(scores, xy_m, top, nms_m)
    rows = []
    for r, i in enumerate(best):
        row = {"rank": r + 1, "x_m": float(xy_m[i, 0]), "y_m": float(xy_m[i, 1]), "score": float(scores[i])}
        if refined_xy is not None:  # the best sub-cell window of the place's cell
            row.update({"refined_x_m": float(refined_xy[i, 0]), "refined_y_m": float(refined_xy[i, 1])})
        if offsets is not None:  # candidate + predicted offset = the rover's estimated position
            dx, dy = float(offsets[i, 0]), float(offsets[i, 1])
            row.update({"dx_m": dx, "dy_m": dy, "est_x_m": row["x_m"] + dx, "est_y_m": row["y_m"] + dy})
        rows.append(row)
    return {"candidates": int(len(scores)), "query_seconds": round(t_query, 4), "top": rows}


def localise(
    model_dir: str | Path,
    map_path: str | Path,
    query_path: str | Path | None,
    geo_path: str | Path | None = None,
    top: int = 5,
    step_m: float = 5.0,
    window_m: float | None = None,
    out_dir: str | Path = "localise_out",
    threads: int = 0,
    batch_size: int = 64,
    nms_m: float = 0.0,
    dtm_path: str | Path | None = None,
    sun_align: str = "auto",
    map_sun_azimuth_deg: float | None = None,
    rover_query: RoverQuery | None = None,
    mirror: bool | None = None,
    rotation_looks_deg: list[float] | None = None,
    refine_top: int | None = None,
    heading_align: str = "auto",
    heading_step_deg: float = 0.0,
    prebuild_heading_bins: bool = False,
) -> dict[str, Any]:
    """v0: a top-down query against every window of an orbital map; returns (and writes) the JSON.

    ``nms_m`` > 0 returns N distinct places: no two of the top N closer than ``nms_m`` metres.
    The map is a PNG/TIFF with its sidecar or a GeoTIFF (``runtime/map_input.py``); with a
    GeoTIFF each place also gets its CRS coordinates, latitude / longitude and, given
    ``dtm_path`` (a GeoTIFF in the map's CRS), the DTM height ``z_m`` under it.
    ``sun_align`` (``auto``, ``on``, ``off``): turn the query and the map windows so the map's
    sun (its sidecar's, or ``map_sun_azimuth_deg``) comes from the model's training sun
    (``planet_nn.search.sun_align``); ``auto`` does it when both suns are known.
    ``mirror``: also score the query and every window mirrored across the line to the model's
    training sun and rank by the mean (``planet_nn.search.mirrored``; twice the encoder cost);
    None: as the model card's held-out results were measured (``measured_with_mirror``).
    ``rotation_looks_deg``: also score the pair turned by +a and -a deg for each a, rank by the
    mean of the looks (``planet_nn.search.looks``; 1 + 2 len(...) times the encoder cost, times
    the mirror's 2); [] off; None: as the model card's held-out results were measured
    (``measured_rotation_looks``).
    ``refine_top`` K > 0: re-rank the top K cells by the best of ``divisions x divisions``
    windows inside each (``runtime/sub_cells.py``; divisions from the card, default 3); 0: off;
    None: as the model card's held-out results were measured (``measured_refinement``).
    ``rover_query(window_m, turn_deg) -> (image, info)`` replaces the query file: the rover's
    views reprojected here (``runtime/rover_views.py``); ``info`` goes into the JSON.
    ``heading_align`` (``auto``, ``on``, ``off``), for a query made from views: turn the query
    and every window by the rover's heading modulo 90 deg (with the sun alignment's quarter
    turns), so its cameras lie along the image axes as in training (``search/sun_rotation.py``);
    ``auto`` does it for a model whose card measured it (``measured_with_heading_alignment``)
    and a heading that is not a multiple of 90 deg. ``heading_step_deg`` > 0 (a divisor of 90)
    rounds that turn to its multiples, so a map needs at most ``90 / step`` cached indexes
    whatever the headings (each is built at the first heading of its bin);
    ``prebuild_heading_bins`` builds them all now, into ``out_dir`` beside this search's, so a
    rover's later searches from that folder, at any heading, build none (``localise.json``
    ``heading_bins``).
    """
    check_search_flags(top=top, step_m=step_m, nms_m=nms_m, threads=threads, refine_top=refine_top)
    scorer = open_exported(model_dir, threads=threads)  # one model or an ensemble of v0 models
    check_model_kind(scorer.card, model_dir, "v0")
    card_top, divisions = measured_refinement(scorer.card)
    refine_record = {"chosen_by": "--refine-top" if refine_top is not None else "the model card"}
    refine_top = card_top if refine_top is None else refine_top
    window_m = scorer.window_m if window_m is None else float(window_m)
    if not window_m > 0:
        raise InputError(f"--window-m must be positive, got {window_m:g}")
    if heading_align not in SUN_ALIGN_MODES:
        raise InputError(
            f"--heading-align must be one of {', '.join(SUN_ALIGN_MODES)}, got {heading_align!r}"
        )
    check_heading_step(heading_step_deg, "--heading-step-deg")
    if prebuild_heading_bins and not heading_step_deg:
        raise InputError(
            "--prebuild-heading-bins builds one map index per heading bin; give the bins with "
            "--heading-step-deg S (a divisor of 90, e.g. 5)"
        )
    if heading_align == "on" and rover_query is None:
        raise InputError(
            "--heading-align on turns the query by the rover's heading, so it needs the rover's views "
            "(--rig RIG.yaml --views ... --yaw-deg): a query image cannot turn without losing its corners"
        )
    if rover_query is None:
        query_image, query_info = read_grey(query_path, "query"), {"query": str(query_path)}
    looks_by = "--rotation-looks-deg" if rotation_looks_deg is not None else "the model card"
    if rotation_looks_deg is None:
        rotation_looks_deg = list(measured_rotation_looks(scorer.card))
    # innermost: turned in the model's frame
    scorer, looks_record = with_rotation_looks(scorer, rotation_looks_deg, "--rotation-looks-deg")
    if looks_record is not None:
        looks_record["chosen_by"] = looks_by
    mirror_record = None
    chosen_by = "--mirror" if mirror is not None else "the model card"
    if mirror is None:
        mirror = measured_with_mirror(scorer.card)
    if mirror:  # inside the sun alignment: mirrored in the model's frame
        scorer, mirror_record = mirrored_for_model(scorer)
        mirror_record["chosen_by"] = chosen_by
    unturned = scorer  # heading alignment turns by its own angle, the quarter turns included
    scorer, sun = sun_alignment(scorer, sun_align, map_path, geo_path, map_sun_azimuth_deg)
    maps = map_candidates(map_path, geo_path, window_m, step_m, scorer.input_hw, dtm_path)
    searches = HeadingSearches(unturned, scorer, maps, sun, heading_align, heading_step_deg)
    heading = {"applied": False, "reason": "a query image (no views to turn)"}
    if rover_query is not None:
        turn, heading, scorer, maps = searches.at(rover_query.yaw_deg)
        query_image, query_info = rover_query(window_m, turn)
    query = query_input(query_image, scorer.input_hw, str(query_info["query"]))
    grid, xy_m, (rows, cols) = maps.grid, maps.xy_m, maps.cand.shape
    out = Path(out_dir)
    meta = {"grid": grid, "model": str(model_dir), "map": str(map_path)}
    try:
        proj, index_path, built, t_index = cached_index(
            scorer, out, maps.pixels, grid, xy_m, maps.windows, meta, batch_size
        )
        refiner = None
        if refine_top:
            refiner, record = sub_cell_refiner(scorer, maps, scorer.input_hw, refine_top, divisions)
            refine_record.update(record)
        ranked = rank(scorer, query, proj, xy_m, top, nms_m, refiner)
        coordinates = add_map_coordinates(ranked["top"], maps)
        prebuilt = searches.prebuild(out, meta, batch_size) if prebuild_heading_bins else None
    finally:
        maps.close()
    result = {
        "model": str(model_dir),
        "map": str(map_path),
        **query_info,
        "window_m": window_m,
        "step_m": float(step_m),
        "grid_shape": [rows, cols],
        "index": str(index_path),
        "index_built": built,
        "index_seconds": round(t_index, 4),
        "nms_m": float(nms_m),
        **ranked,
        **maps.report(scorer.input_hw),
    }
    result["sun_align"] = sun
    result["heading_align"] = heading
    if prebuilt is not None:
        result["heading_bins"] = prebuilt
    result["mirror"] = mirror_record
    result["rotation_looks"] = looks_record
    result["refine"] = refine_record if refine_top else None
    result["frame"].update(coordinates)
    if dtm_path is not None:
        result["dtm"] = str(dtm_path)
    write_json_atomic(out / "localise.json", result)
    return result


def read_views(paths: list[str], size_hw: tuple[int, int]) -> np.ndarray:
    """(1, 4, H, W) query from the 4 view images (front, right, rear, left).

    Each image is the model's size, or larger with the same aspect ratio (the camera's own
    images: 256 x 144 px for a 128 x 72 px model), shrunk here with ``cv2.INTER_AREA`` as the
    training loaders shrink the stored views.
    """
    if len(paths) != 4:
        raise InputError(f"--views gives {len(paths)} images; a v1 model takes 4 (front, right, rear, left)")
    h, w = size_hw
    views = []
    for path in paths:
        img = read_grey(path, "view")
        ih, iw = img.shape
        if (ih, iw) != (h, w):
            if ih < h or iw < w or abs(iw / ih - w / h) > 0.01 * w / h:
                raise InputError(
                    f"view {path} is {iw} x {ih} px; the model expects {w} x {h} px views (or larger ones "
                    f"of the same aspect ratio, shrunk here)"
                )
            img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        views.append(img)
    return np.stack(views)[None].astype(np.float32)


def localise_views(
    model_dir: str | Path,
    view_paths: list[str],
    candidates_path: str | Path,
    top: int = 5,
    out_dir: str | Path = "localise_out",
    threads: int = 0,
    batch_size: int = 64,
    yaw_deg: float | None = None,
    nms_m: float = 0.0,
) -> dict[str, Any]:
    """v1: the 4 rover views against pre-rendered twin-world candidates (thesis 4.4.1.4).

    First pass: every candidate of the file at the rover's heading ``yaw_deg`` (None: the
    file's one heading) is scored; offset correction: each of the top N comes with the
    predicted offset (dx east, dy north) m and the estimate candidate + offset. The
    refinement that renders new candidates where the offsets point needs the twin renderer
    and stays on the ground side (``planet_nn.search.hybrid``).
    """
    check_search_flags(top=top, threads=threads, nms_m=nms_m)
    if yaw_deg is not None and not np.isfinite(yaw_deg):
        raise InputError(f"--yaw-deg must be a finite heading in degrees, got {yaw_deg}")
    scorer = OnnxScorer(model_dir, threads=threads)
    check_model_kind(scorer.card, model_dir, "v1")
    query = read_views(view_paths, scorer.input_hw)
    cands = read_candidates(candidates_path, scorer.input_hw, yaw_deg, model_name=f"model {scorer.name}")
    views, xy_m = cands.views, cands.xy_m
    grid = {"candidates": str(Path(candidates_path).name), "yaw_deg": cands.yaw_deg, "n": len(xy_m)}
    out = Path(out_dir)
    meta = {"model": str(model_dir), "candidates": str(candidates_path)}
    what = f"the candidate views of {candidates_path}"
    proj, index_path, built, t_index = cached_index(
        scorer, out, views, grid, xy_m, lambda idx: to_unit_float(views[idx], what), meta, batch_size
    )
    result = {
        "model": str(model_dir),
        "views": [str(p) for p in view_paths],
        "candidates_file": str(candidates_path),
        "candidates_in_file": cands.total,
        "heading_deg": cands.yaw_deg,
        "heading_source": cands.heading_source,
        "candidate_meta": cands.meta,
        "index": str(index_path),
        "index_built": built,
        "index_seconds": round(t_index, 4),
        "nms_m": float(nms_m),
        "refinement": "first pass + offset correction (hybrid refinement: ground side, needs the renderer)",
        **rank(scorer, query, proj, xy_m, top, nms_m),
    }
    write_json_atomic(out / "localise.json", result)
    return result


def model_kind(card: dict[str, Any]) -> str:
    """ "v1" for a MatchOffsetNet export (4 stacked views, offset head), else "v0"."""
    return "v1" if card.get("has_offset") or int(card["input"]["channels"]) != 1 else "v0"


def check_model_kind(card: dict[str, Any], model_dir: str | Path, want: str) -> None:
    """InputError, one line, when the model is not of the kind the chosen flags search with."""
    kind = model_kind(card)
    if kind == want:
        return
    name = card.get("name", "?")
    if kind == "v1":
        raise InputError(
            f"model {model_dir} is v1 ({name}: the rover's 4 views against twin-world views): it cannot "
            "search an orbital map; pass --views FRONT RIGHT REAR LEFT and --candidates CANDIDATES.npz "
            "instead of --map/--query"
        )
    raise InputError(
        f"model {model_dir} is v0 ({name}: a top-down query against orbital windows): it takes no "
        "pre-rendered candidates; pass --map MAP.png with --query QUERY.png (or --rig RIG.yaml --views ...) "
        "instead of --candidates"
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", required=True, help="folder written by planet-nn export")
    parser.add_argument(
        "--map",
        default=None,
        help="v0: orbital map: a GeoTIFF (north up, metres), or a grey PNG/TIFF with a .json sidecar",
    )
    parser.add_argument(
        "--dtm", default=None, help="v0: a DTM GeoTIFF in the map's CRS: each place gets its height z_m"
    )
    parser.add_argument(
        "--geo", default=None, help="v0: georeference sidecar (default: the map path with .json)"
    )
    parser.add_argument("--query", default=None, help="v0: square top-down reprojection of the rover's views")
    parser.add_argument(
        "--views",
        nargs="+",
        default=None,
        metavar="VIEW",
        help="the rover's camera images in the rig's order (front, right, rear, left): v0 with --rig "
        "(reprojected here onto the ground), v1 with --candidates (as the model takes them)",
    )
    parser.add_argument(
        "--rig",
        default=None,
        help="v0: rig YAML of the cameras that took --views (configs/rig/*.yaml format)",
    )
    parser.add_argument(
        "--yaw-deg",
        type=float,
        default=None,
        help="rover heading (first view's azimuth), deg clockwise from north: v0 with --rig (default 0); "
        "v1: checked against the candidates' heading (default: the candidate file's one heading)",
    )
    parser.add_argument(
        "--candidates",
        default=None,
        help="v1: .npz of pre-rendered twin-world candidates: views (N, 4, H, W) uint8 at the model's "
        "input size, xy_m (N, 2), yaw_deg (N,) (planet_nn.search.candidates_file)",
    )
    parser.add_argument("--top", type=int, default=5, help="how many best candidates to print (default 5)")
    parser.add_argument(
        "--nms-m",
        type=float,
        default=0.0,
        help="return distinct places, no two closer than this many metres (default 0: off)",
    )
    parser.add_argument(
        "--step-m", type=float, default=5.0, help="v0: candidate spacing in metres (default 5)"
    )
    parser.add_argument(
        "--window-m", type=float, default=None, help="v0: window side in metres (default: card)"
    )
    parser.add_argument(
        "--sun-align",
        default="auto",
        choices=SUN_ALIGN_MODES,
        help="v0: turn query and map windows so the map's sun comes from the model's training sun "
        "(auto: when both are known; default auto)",
    )
    parser.add_argument(
        "--heading-align",
        default="auto",
        choices=SUN_ALIGN_MODES,
        help="v0 with --rig --views: turn query and windows by the heading modulo 90 deg, so the cameras "
        "lie along the image axes as in training (auto: when the model card measured it, for a heading "
        "off the axes; README 'Rovers that do not face north'; default auto)",
    )
    parser.add_argument(
        "--heading-step-deg",
        type=float,
        default=0.0,
        help="heading alignment: round the turn to a multiple of this (a divisor of 90, e.g. 5), so "
        "the map needs one cached index per bin (90 / step at most) instead of one per heading; "
        "the cameras then lie up to half a step off the image axes (default 0: the heading itself)",
    )
    parser.add_argument(
        "--prebuild-heading-bins",
        action="store_true",
        help="with --heading-step-deg: also build every bin's map index into --out now, so later "
        "searches from that folder build none at any heading (one per bin, 90 / step)",
    )
    parser.add_argument(
        "--mirror",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="v0: also score the query and each window mirrored across the line to the model's "
        "training sun, rank by the mean (twice the encoder cost; README 'Two looks at every place'); "
        "default: as the model card's held-out results were measured",
    )
    add_rotation_looks_argument(parser)
    parser.add_argument(
        "--refine-top",
        type=int,
        default=None,
        metavar="K",
        help="v0: re-rank the top K cells by the best of 3 x 3 windows inside each (README 'Re-ranking "
        "the top five within their cells'; 0 = off); default: as the model card's held-out results "
        "were measured",
    )
    parser.add_argument(
        "--map-sun-azimuth-deg",
        type=float,
        default=None,
        help="v0: the orbital image's sun azimuth, degrees clockwise from north (default: the sidecar's)",
    )
    parser.add_argument("--out", default="localise_out", help="folder for localise.json and the cached index")
    parser.add_argument("--threads", type=int, default=0, help="onnxruntime threads (0 = all cores)")
    parser.add_argument(
        "--batch-size", type=int, default=64, help="candidates per map_tower call (default 64)"
    )


def run(args: argparse.Namespace) -> int:
    from planet_nn.search.onnx_scorer import read_model_card

    if args.batch_size < 1:
        raise InputError(f"--batch-size must be >= 1, got {args.batch_size}")
    card = read_model_card(Path(args.model))  # which search the flags must fit: v0 or v1
    v0_flags = [args.map, args.query, args.rig, args.geo, args.dtm, args.window_m, args.map_sun_azimuth_deg]
    v0_flags.append(args.rotation_looks_deg)
    if model_kind(card) == "v1" and (any(f is not None for f in v0_flags) or args.mirror or args.refine_top):
        check_model_kind(card, args.model, "v0")
    if model_kind(card) == "v0" and args.candidates is not None:
        check_model_kind(card, args.model, "v1")
    rover_query = None
    if model_kind(card) == "v0" and (args.rig is not None or args.yaw_deg is not None):
        from planet_nn.runtime.rover_views import check_rover_flags, make_rover_query

        check_rover_flags(args)  # v0 from the rover's camera images
        rover_query = make_rover_query(args.views, args.rig, args.yaw_deg or 0.0, args.out)
    if model_kind(card) == "v1":
        if args.views is None or args.candidates is None:
            raise InputError(
                f"model {args.model} is v1: give the rover's 4 views with --views FRONT RIGHT REAR LEFT "
                "and the pre-rendered twin-world candidates with --candidates CANDIDATES.npz"
            )
        result = localise_views(
            args.model,
            args.views,
            args.candidates,
            args.top,
            args.out,
            args.threads,
            args.batch_size,
            yaw_deg=args.yaw_deg,
            nms_m=args.nms_m,
        )
        where = (
            f"{result['candidates']} pre-rendered candidates at heading {result['heading_deg']:g} deg "
            f"({result['heading_source']})"
        )
    elif args.views is not None and rover_query is None:
        raise InputError(
            "--views needs --rig RIG.yaml (v0: reprojected here and searched on --map) or "
            "--candidates CANDIDATES.npz of pre-rendered twin-world views (v1)"
        )
    else:
        if (args.query is None and rover_query is None) or args.map is None:
            raise InputError(
                "give --map MAP.png and --query QUERY.png or --rig RIG.yaml --views ... (v0), "
                "or --views and --candidates (v1)"
            )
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
            batch_size=args.batch_size,
            nms_m=args.nms_m,
            dtm_path=args.dtm,
            sun_align=args.sun_align,
            map_sun_azimuth_deg=args.map_sun_azimuth_deg,
            rover_query=rover_query,
            mirror=args.mirror,
            rotation_looks_deg=args.rotation_looks_deg,
            refine_top=args.refine_top,
            heading_align=args.heading_align,
            heading_step_deg=args.heading_step_deg,
            prebuild_heading_bins=args.prebuild_heading_bins,
        )
        where = f"{result['candidates']} candidates ({result['grid_shape'][0]} x {result['grid_shape'][1]})"
        rs, skipped = result["resampling"], result["skipped_nodata"]
        print(
            f"map {rs['map_res_m']:g} m/px: each {result['window_m']:g} m window ({rs['window_px']} px) "
            f"{rs['direction']} to {rs['input_px'][1]} px ({rs['model_res_m']:g} m/px) with {rs['method']}"
            + (f"; {skipped} windows skipped as mostly no-data" if skipped else "")
        )
        print(f"coordinates: {result['frame']['crs'] or result['frame']['axes']}")
        sun, heading = result["sun_align"], result["heading_align"]
        if heading["applied"]:
            axes = (
                f"{heading['cameras_off_axes_deg']:+.3g} deg off the image axes "
                f"({heading['step_deg']:g} deg bins)"
                if "step_deg" in heading
                else "on the image axes"
            )
            print(
                f"heading alignment: rover heading {heading['yaw_deg']:g} deg: query and windows turned "
                f"{heading['turn_deg']:g} deg counter-clockwise, its cameras {axes}"
                + (f", the map's light from {sun['seen_sun_azimuth_deg']:g} deg" if sun["applied"] else "")
            )
        elif sun["applied"] and sun["quarter_turns"]:
            print(
                f"sun alignment: map sun from {sun['map_sun_azimuth_deg']:g} deg, model trained under "
                f"{sun['model_sun_azimuth_deg']:g} deg: query and windows turned {sun['quarter_turns']} "
                "quarter turn(s) counter-clockwise"
            )
        if "heading_bins" in result:
            bins = result["heading_bins"]
            print(
                f"heading bins of {bins['step_deg']:g} deg: {len(bins['turns_deg'])} map indexes in "
                f"{args.out} ({bins['built']} built now, {bins['seconds']:g} s): "
                "later searches there build none"
            )
        if result["mirror"]:
            across = result["mirror"]["across_deg"]
            print(
                f"test-time mirror across the line to {across:g} deg: ranked by the mean of two looks "
                f"(chosen by {result['mirror']['chosen_by']})"
            )
        if result["rotation_looks"]:
            looks = result["rotation_looks"]
            print(
                f"rotation looks: each pair also turned {turns_text(looks)} deg, ranked by the mean of "
                f"{looks['looks']} looks (chosen by {looks['chosen_by']})"
            )
        if result["refine"]:
            r = result["refine"]
            print(
                f"sub-cell refinement: the top {r['top_k']} cells re-ranked by the best of "
                f"{r['divisions']} x {r['divisions']} windows {r['fine_step_m']:g} m apart inside each "
                f"(chosen by {r['chosen_by']})"
            )
    built = "built" if result["index_built"] else "cached"
    print(
        f"{where}, index {built} in {result['index_seconds']:.2f} s, "
        f"query {result['query_seconds'] * 1000:.1f} ms"
    )
    first = result["top"][0]
    has_est, has_ll, has_ref = "est_x_m" in first, "lat_deg" in first, "refined_x_m" in first
    print(
        "rank      x_m        y_m      score"
        + ("  refined_x  refined_y" if has_ref else "")
        + ("       dx_m       dy_m      est_x      est_y" if has_est else "")
        + ("     lat_deg     lon_deg" if has_ll else "")
    )
    for t in result["top"]:
        ref = f" {t['refined_x_m']:10.2f} {t['refined_y_m']:10.2f}" if has_ref else ""
        est = "".join(f" {t[k]:10.2f}" for k in ("dx_m", "dy_m", "est_x_m", "est_y_m")) if has_est else ""
        ll = f" {t['lat_deg']:11.6f} {t['lon_deg']:11.6f}" if has_ll else ""
        print(f"{t['rank']:4d} {t['x_m']:10.2f} {t['y_m']:10.2f} {t['score']:10.4f}{ref}{est}{ll}")
    if has_est:
        print("est = candidate + predicted offset (first pass + offset correction)")
    print(f"wrote {Path(args.out) / 'localise.json'}")
    return 0
