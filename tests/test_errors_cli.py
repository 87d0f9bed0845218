"""Every user mistake of issue 14 as one row: a real ``python -m planet_nn.cli`` subprocess on
real files, and what it must print (one ``error:`` line, exit 2) or leave behind.

To add a case, add a :class:`Case` to ``CASES``: ``argv`` is formatted with ``{tmp}`` (a fresh
folder per case), ``{file}`` (an existing plain file) and ``{ro}`` (a folder on a read-only
file system: the case then runs inside ``unshare -m``). ``error`` lists words the one line
must hold; ``check(tmp, proc)`` asserts what the case must (not) leave on disk.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import os
import re
import shutil
import subprocess
import sys
import typing
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import check_one_line_error

import planet_nn

# the tree whose planet_nn is imported (PYTHONPATH): subprocesses run there, so the same file
# can be pointed at another checkout to see which cases it fails
REPO = Path(planet_nn.__file__).resolve().parents[1]
WORLD = "configs/world/tiny.yaml"
PIT_WORLD = "configs/world/real_tranquillitatis_pit.yaml"  # a world on the real DTM
DATA = "configs/data/luna_tiny.yaml"
RUN = "configs/model/v0_tiny.yaml"
EVAL = "configs/search/eval_tiny.yaml"
# training on synthetic zones: no dataset needed, a few seconds
SYNTH = [
    "data.synthetic=true",
    "data.synthetic_locations=16",
    "train.batch_size=8",
    "data.max_val_pairs=16",
    "train.threads=1",
    "train.progress=false",
    "train.warmup_steps=0",
]


@dataclasses.dataclass
class Case:
    id: str
    argv: list[str]
    error: list[str] = dataclasses.field(default_factory=list)  # words of the one error line
    absent: list[str] = dataclasses.field(default_factory=list)  # words it must not print
    check: Callable[[Path, subprocess.CompletedProcess], None] | None = None
    setup: Callable[[Path, Path], None] | None = None  # setup(tmp, assets) prepares files first
    rc: int = 2  # 2: the one-line error; another code: ``error`` words are looked for in stderr


def _nothing_written(tmp: Path, proc) -> None:
    assert not (tmp / "w").exists(), "refused before any work, so no partial output"


def _demo_did_no_work(tmp: Path, proc) -> None:
    assert not proc.stdout.strip(), f"refused before building the world, but it printed {proc.stdout!r}"
    assert not (tmp / "d").exists() or not any((tmp / "d").iterdir())


def _no_model_written(tmp: Path, proc) -> None:
    assert not (tmp / "m").exists() or not any((tmp / "m").iterdir()), "a refused export writes nothing"


def _held_model(tmp: Path, assets: Path) -> None:
    (tmp / "m").mkdir()
    (tmp / "m" / "model_card.json").write_text("{}\n")


def _corrupt_model(tmp: Path, assets: Path) -> None:
    shutil.copytree(REPO / "models" / "v0_tiny", tmp / "cm")
    graph = tmp / "cm" / "query_tower.onnx"
    graph.write_bytes(graph.read_bytes()[:1000])


def _no_result(tmp: Path, proc) -> None:
    assert not (tmp / "o" / "localise.json").exists(), "no ranking with NaN scores is written"


def _no_best(tmp: Path, proc) -> None:
    assert not (tmp / "r" / "best.pt").exists(), "a non-finite model must never become best.pt"


# One minimal valid command line per command, with its --out replaced by OUT.
COMMANDS = {
    "world": ["world", "--config", WORLD, "--out", "OUT"],
    "generate": ["generate", "--config", DATA, "--out", "OUT"],
    "train": ["train", "--config", RUN, "--out", "OUT"],
    "evaluate": ["evaluate", "--config", EVAL, "--out", "OUT", "methods=[sad]"],
    "export": ["export", "--checkpoint", "{file}", "--out", "OUT"],
    "localise": [
        "localise",
        "--model",
        "models/v0_tiny",
        "--map",
        "{file}",
        "--query",
        "{file}",
        "--out",
        "OUT",
    ],
    "demo": ["demo", "--out", "OUT"],
    "ensemble": ["ensemble", "models/v0_tiny", "models/v0_tiny_worlds", "--out", "OUT"],
    "coregister": ["coregister", "--moving", "{file}", "--fixed", "{file}", "--out", "OUT"],
    "realism": ["realism", "--world", "{file}", "--real", "{file}", "--out", "OUT"],
}


def _with_out(name: str, out: str) -> list[str]:
    return [out if a == "OUT" else a for a in COMMANDS[name]]


LOCALISE = ["localise", "--model", "models/v0_tiny", "--map", "{assets}/map.png", "--out", "{tmp}/o"]
VIEWS = ["{tmp}/front.png", "{tmp}/right.png", "{tmp}/rear.png", "{tmp}/left.png"]
ROVER = [*LOCALISE, "--rig", "{tmp}/rig.yaml", "--views"]


def _rover(edit: Callable[[dict], None] | None = None, right_px: tuple[int, int] = (256, 144)):
    """setup(tmp, assets): configs/rig/tiny.yaml as tmp/rig.yaml after ``edit``, and one grey
    image per view of it (the right one ``right_px`` = (width, height))."""

    def setup(tmp: Path, assets: Path) -> None:
        import cv2
        import numpy as np
        import yaml

        rig = yaml.safe_load((REPO / "configs" / "rig" / "tiny.yaml").read_text())
        if edit is not None:
            edit(rig)
        (tmp / "rig.yaml").write_text(yaml.safe_dump(rig))
        for name in ("front", "right", "rear", "left"):
            w, h = right_px if name == "right" else (256, 144)
            cv2.imwrite(str(tmp / f"{name}.png"), np.full((h, w), 100, np.uint8))

    return setup


CASES = [
    # --- config values: numbers as a user writes them, NaN / inf named, list items
    Case(
        "sci_notation_train_lr",
        ["train", "--config", RUN, "--out", "{tmp}/r", "train.lr=1e-3", "train.min_lr=2e-3"],
        error=["min_lr must be in [0, train.lr]"],  # 1e-3 and 2e-3 were read and compared as numbers
        absent=["must be a number"],
    ),
    Case(
        "sci_notation_res_m",
        ["world", "--config", WORLD, "--out", "{tmp}/w", "orbital.res_m=2e-1", "size_m=100"],
        error=["zones need a world"],  # the config was read up to its last check
        absent=["must be a number"],
    ),
    Case(
        "nan_sun_azimuth_up_front",
        ["world", "--config", WORLD, "--out", "{tmp}/w", "sun.azimuth_deg=.nan"],
        error=["sun.azimuth_deg", "finite"],
        check=_nothing_written,
    ),
    Case(
        "dtm_world_missing_dem",
        ["world", "--config", PIT_WORLD, "--out", "{tmp}/w", "terrain.dem={tmp}/no_such_dtm.png"],
        error=["terrain.dem", "does not exist"],
    ),
    Case(
        "dtm_world_size_is_not_the_footprint",
        ["world", "--config", PIT_WORLD, "--out", "{tmp}/w", "size_m=600"],
        error=["size_m", "footprint_m"],
        check=_nothing_written,
    ),
    Case(
        "inf_res_m_names_key",
        ["world", "--config", WORLD, "--out", "{tmp}/w", "orbital.res_m=.inf"],
        error=["orbital.res_m", "finite"],
        check=_nothing_written,
    ),
    Case(
        "inf_lr",
        ["train", "--config", RUN, "--out", "{tmp}/r", "train.lr=.inf"],
        error=["train.lr", "finite"],
    ),
    Case(
        "list_item_override",
        [
            "evaluate",
            "--config",
            EVAL,
            "--out",
            "{tmp}/e",
            "regions[0].num_queries=5",
            "methods=[sad]",
            "dataset={tmp}/nodata",
        ],
        error=["nodata"],  # the override was accepted; the missing dataset is what stops it
        absent=["unknown key"],
    ),
    Case(
        "list_item_out_of_range",
        ["evaluate", "--config", EVAL, "--out", "{tmp}/e", "regions[7].num_queries=5"],
        error=["regions has 2 items"],
    ),
    # --- training: non-finite loss, --stop-at-step
    Case(
        "nonfinite_loss_stops_training",
        [
            "train",
            "--config",
            RUN,
            "--out",
            "{tmp}/r",
            *SYNTH,
            "train.lr=1e30",
            "train.steps=10",
            "train.val_every=1",
            "train.max_skipped_steps=1",
        ],
        error=["not finite", "2 steps in a row", "train.lr"],
        check=_no_best,
    ),
    Case(
        "stop_at_step_negative",
        ["train", "--config", RUN, "--out", "{tmp}/r", "--stop-at-step", "-1", *SYNTH],
        error=["--stop-at-step", "at least 1"],
    ),
]
CASES += [
    # --- export
    Case(
        "export_opset_3",
        ["export", "--checkpoint", "{file}", "--out", "{tmp}/m", "--opset", "3"],
        error=["--opset"],
    ),
    Case(
        "export_refuses_to_overwrite",
        ["export", "--checkpoint", "{file}", "--out", "{tmp}/m"],
        error=["already holds an exported model", "--force"],
        setup=_held_model,
    ),
    Case(
        "random_file_as_checkpoint",
        ["export", "--checkpoint", "{file}", "--out", "{tmp}/m"],
        error=["cannot be read", "not a planet_nn checkpoint"],
        absent=["weights_only"],
    ),
    Case(
        "export_refuses_nonfinite_model",
        ["export", "--checkpoint", "{assets}/nan.pt", "--out", "{tmp}/m"],
        error=["non-finite"],
        check=_no_model_written,
    ),
    # --- localise
    Case(
        "localise_threads_negative",
        [*LOCALISE, "--query", "{assets}/query.png", "--threads", "-2"],
        error=["--threads"],
    ),
    Case(
        "localise_geo_missing_names_it",
        [*LOCALISE, "--query", "{assets}/query.png", "--geo", "{tmp}/nothere.json"],
        error=["--geo", "nothere.json", "does not exist"],
        absent=["pass --geo"],
    ),
    Case(
        "localise_sun_align_on_needs_the_map_sun",
        [*LOCALISE, "--query", "{assets}/query.png", "--sun-align", "on"],
        error=["sun alignment", "orbital sun", "--map-sun-azimuth-deg"],
        check=_no_result,
    ),
    Case(
        "localise_map_sun_azimuth_nan",
        [*LOCALISE, "--query", "{assets}/query.png", "--map-sun-azimuth-deg", "nan"],
        error=["--map-sun-azimuth-deg", "finite"],
        check=_no_result,
    ),
    Case(
        "localise_heading_step_not_dividing_90",
        [*LOCALISE, "--query", "{assets}/query.png", "--heading-step-deg", "7"],
        error=["--heading-step-deg", "divide 90"],
        check=_no_result,
    ),
    Case(
        "localise_prebuild_heading_bins_without_bins",
        [*LOCALISE, "--query", "{assets}/query.png", "--prebuild-heading-bins"],
        error=["--prebuild-heading-bins", "--heading-step-deg"],
        check=_no_result,
    ),
    Case(
        "localise_float_query_0_255",
        [*LOCALISE, "--query", "{assets}/q_float_0_255.tiff"],
        error=["float image", "[0, 1]", "255"],
    ),
    Case(
        "localise_never_prints_nan",
        [*LOCALISE[:2], "{assets}/nan_model", *LOCALISE[3:], "--query", "{assets}/query.png"],
        error=["non-finite"],
        check=_no_result,
    ),
    # --- localise from the rover's camera images and its rig YAML (v0)
    Case(
        "rover_rig_view_lacks_a_field",
        [*ROVER, *VIEWS],
        error=["rig.yaml", "views[3].yaw_deg", "missing"],
        setup=_rover(lambda rig: rig["views"][3].pop("yaw_deg")),
    ),
    Case(
        "rover_rig_has_no_views",
        [*ROVER, *VIEWS],
        error=["rig.yaml", "views", "non-empty list"],
        setup=_rover(lambda rig: rig.update(views=[])),
    ),
    Case(
        "rover_views_count_vs_rig",
        [*ROVER, *VIEWS[:3]],
        error=["--views gives 3 images", "4 views", "front, right, rear, left"],
        setup=_rover(),
    ),
    Case(
        "rover_rig_misses_a_view",
        [*ROVER, *VIEWS],
        error=["--views gives 4 images", "3 views", "front, right, rear"],
        setup=_rover(lambda rig: rig["views"].pop()),
    ),
    Case(
        "rover_image_size_vs_calibration",
        [*ROVER, *VIEWS],
        error=["right view", "200 x 100 px", "256 x 144 px"],
        setup=_rover(right_px=(200, 100)),
    ),
    Case(
        "rover_rig_negative_mast_height",
        [*ROVER, *VIEWS],
        error=["mast_height_m", "positive", "-1"],
        setup=_rover(lambda rig: rig.update(mast_height_m=-1.0)),
    ),
    Case(
        "rover_rig_nan_tilt",
        [*ROVER, *VIEWS],
        error=["tilt_deg", "finite"],
        setup=_rover(lambda rig: rig["views"][0].update(tilt_deg=float("nan"))),
    ),
    Case(
        "rover_rig_duplicate_view_names",
        [*ROVER, *VIEWS],
        error=["view names must be unique"],
        setup=_rover(lambda rig: rig["views"][1].update(name="front")),
    ),
    Case(
        "rover_yaw_without_rig",
        [*LOCALISE, "--views", *VIEWS, "--yaw-deg", "10"],
        error=["--yaw-deg", "--rig"],
    ),
    Case(
        "rover_views_without_rig_or_candidates",
        [*LOCALISE, "--views", *VIEWS],
        error=["--views needs --rig", "--candidates"],
    ),
    Case(
        "rover_rig_with_query",
        [*ROVER, *VIEWS, "--query", "{assets}/query.png"],
        error=["either --query", "not both"],
        setup=_rover(),
    ),
    Case(
        "rover_nonfinite_yaw",
        [*ROVER, *VIEWS, "--yaw-deg", "nan"],
        error=["--yaw-deg", "finite"],
        setup=_rover(),
    ),
    # --- demo: every flag and the model checked before the world is built
    *[
        Case(f"demo_{name}", ["demo", "--out", "{tmp}/d", *flags], error=words, check=_demo_did_no_work)
        for name, flags, words in [
            ("top_0", ["--top", "0"], ["--top"]),
            ("step_m_0", ["--step-m", "0"], ["--step-m"]),
            ("nms_m_negative", ["--nms-m", "-1"], ["--nms-m"]),
            ("seed_negative", ["--seed", "-1"], ["--seed"]),
        ]
    ],
    Case(
        "demo_corrupt_model",
        ["demo", "--out", "{tmp}/d", "--model", "{tmp}/cm"],
        error=["query_tower.onnx"],
        check=_demo_did_no_work,
        setup=_corrupt_model,
    ),
]
# --- v1 (MatchOffsetNet) on the rover: the model kind, the candidate file (assets: _v1_assets)
V1_VIEWS = ["{tmp}/v_front.png", "{tmp}/v_right.png", "{tmp}/v_rear.png", "{tmp}/v_left.png"]
V1 = ["localise", "--model", "{assets}/v1", "--out", "{tmp}/o"]
V1_LOCALISE = [*V1, "--views", *V1_VIEWS, "--candidates"]


def _no_twin_world(tmp: Path, proc) -> None:
    assert not (tmp / "d" / "twin").exists(), "refused before the twin world is built"


def _v1_views(tmp: Path, assets: Path) -> None:
    """The rover's 4 views at the v1_tiny input size (128 x 72 px)."""
    import cv2
    import numpy as np

    for name in ("front", "right", "rear", "left"):
        cv2.imwrite(str(tmp / f"v_{name}.png"), np.full((72, 128), 90, np.uint8))


CASES += [
    Case(
        "v1_model_given_map_and_query",
        [*V1, "--map", "{assets}/map.png", "--query", "{assets}/query.png"],
        error=["is v1", "--views FRONT RIGHT REAR LEFT", "--candidates", "instead of --map/--query"],
        check=_no_result,
    ),
    Case(
        "v1_model_given_rig_and_views",
        [*V1, "--rig", "{tmp}/rig.yaml", "--views", *VIEWS],
        error=["is v1", "--candidates", "instead of --map/--query"],
        setup=_rover(),
        check=_no_result,
    ),
    Case(
        "v0_model_given_candidates",
        [*LOCALISE[:3], "--out", "{tmp}/o", "--views", *V1_VIEWS, "--candidates", "{assets}/cands.npz"],
        error=["models/v0_tiny is v0", "no pre-rendered candidates", "--map", "instead of --candidates"],
        setup=_v1_views,
        check=_no_result,
    ),
    Case(
        "v1_views_without_candidates",
        [*V1, "--views", *V1_VIEWS],
        error=["is v1", "--candidates CANDIDATES.npz"],
        setup=_v1_views,
    ),
    Case(
        "v1_candidates_missing",
        [*V1_LOCALISE, "{tmp}/nothere.npz"],
        error=["nothere.npz does not exist"],
        setup=_v1_views,
    ),
    Case(
        "v1_candidates_of_another_size",
        [*V1_LOCALISE, "{assets}/cands_64.npz"],
        error=["holds 64 x 64 px views", "takes 128 x 72 px", "model's input size"],
        setup=_v1_views,
        check=_no_result,
    ),
    Case(
        "v1_candidates_at_another_heading",
        [*V1_LOCALISE, "{assets}/cands_yaw90.npz", "--yaw-deg", "0"],
        error=["rendered at heading 90 deg", "the rover heads 0 deg (--yaw-deg)"],
        setup=_v1_views,
        check=_no_result,
    ),
    Case(
        "v1_candidates_without_heading",
        [*V1_LOCALISE, "{assets}/cands_noyaw.npz"],
        error=["gives no heading", "yaw_deg", "re-render"],
        setup=_v1_views,
        check=_no_result,
    ),
    Case(
        "v1_candidates_at_two_headings_need_yaw",
        [*V1_LOCALISE, "{assets}/cands_two.npz"],
        error=["2 headings (0, 90 deg)", "--yaw-deg"],
        setup=_v1_views,
        check=_no_result,
    ),
    Case(
        "v1_nonfinite_yaw",
        [*V1_LOCALISE, "{assets}/cands.npz", "--yaw-deg", "nan"],
        error=["--yaw-deg", "finite"],
        setup=_v1_views,
        check=_no_result,
    ),
    Case(
        "v1_model_given_window_m",
        [*V1_LOCALISE, "{assets}/cands.npz", "--window-m", "50"],
        error=["is v1", "instead of --map/--query"],
        setup=_v1_views,
        check=_no_result,
    ),
    Case(
        "demo_v1_step_leaves_no_candidate",
        ["demo", "--out", "{tmp}/d", "--model", "{assets}/v1", "--step-m", "500"],
        error=["--step-m 500", "no candidate", "smaller step"],
        check=_no_twin_world,
    ),
    Case(
        "demo_v1_mirror",
        ["demo", "--out", "{tmp}/d", "--model", "{assets}/v1", "--mirror"],
        error=["--mirror", "v1 model"],
        check=_demo_did_no_work,
    ),
    Case(
        "demo_v1_step_m_0",
        ["demo", "--out", "{tmp}/d", "--model", "{assets}/v1", "--step-m", "0"],
        error=["--step-m"],
        check=_demo_did_no_work,
    ),
]
EVAL_FAKE = [
    "evaluate",
    "--config",
    EVAL,
    "--out",
    "{tmp}/e",
    "methods=[sad]",
    "grid.step_m=10.0",
    "overlay_queries=0",
    "dataset={tmp}/data",
]


def _changed_zone_file(tmp: Path, assets: Path) -> None:
    """The dataset with its orbital map replaced by another valid PNG of the same size."""
    import cv2
    import numpy as np

    shutil.copytree(assets / "data", tmp / "data")
    png = tmp / "data" / "zones" / "test_orbital.png"
    cv2.imwrite(str(png), 255 - cv2.imread(str(png), cv2.IMREAD_UNCHANGED).astype(np.uint8))


CASES += [
    Case(
        "zone_file_changed_is_refused",
        [*EVAL_FAKE, "regions=[{name: zone, size_m: null, num_queries: 4}]"],
        error=["zones/test_orbital.png", "sha256"],
        setup=_changed_zone_file,
    ),
    Case(
        "num_queries_larger_than_zone_says_so",
        [*EVAL_FAKE[:-1], "dataset={assets}/data", "regions=[{name: zone, size_m: null, num_queries: 500}]"],
        error=["num_queries=500 but only 8"],
        rc=0,
    ),
]
# --out that is an existing file, and --out on a read-only file system, for every command
CASES += [Case(f"out_is_a_file_{n}", _with_out(n, "{file}"), error=["is an existing file"]) for n in COMMANDS]
CASES += [
    Case(f"out_read_only_{n}", _with_out(n, "{ro}/out"), error=["read-only file system"]) for n in COMMANDS
]
# `index build --out` names a file: a folder there is refused, a read-only folder too
INDEX = ["index", "build", "--map", "{assets}/map.png", "--scorer", "sad", "--out"]
CASES += [
    Case("index_out_is_a_folder", [*INDEX, "{tmp}"], error=["is a folder"]),
    Case("index_out_read_only", [*INDEX, "{ro}/i.npz"], error=["read-only file system"]),
    Case(
        "index_map_float_0_255",
        ["index", "build", "--map", "{assets}/q_float_0_255.tiff", "--scorer", "sad", "--out", "{tmp}/i.npz"],
        error=["float image", "[0, 1]"],
    ),
]
# ensembles of models that cannot be searched as one (the other refusals: tests/test_search_ensemble.py)
CASES += [
    Case(
        "ensemble_v1_member",
        ["ensemble", "models/v0_tiny", "models/v1_tiny", "--out", "{tmp}/w"],
        error=["models/v1_tiny", "v1 model"],
        check=_nothing_written,
    ),
    Case(
        "ensemble_one_member",
        ["ensemble", "models/v0_tiny", "--out", "{tmp}/w"],
        error=["at least two"],
        check=_nothing_written,
    ),
]
# merge-shards on something that is not the output of `generate --shard K/N` runs (the cases
# that need real parts are in tests/test_data_merge.py)
CASES += [
    Case("merge_shards_no_folder", ["merge-shards", "{tmp}/nothing"], error=["is not a folder"]),
    Case("merge_shards_no_parts", ["merge-shards", "{tmp}"], error=["no manifest.K-of-N.json", "--shard"]),
]


# --- v1 and v0 models where the other kind belongs; `candidates` on what it cannot render
EVAL_V1 = "configs/search/eval_v1_tiny.yaml"
CANDIDATES = ["candidates", "--data", "{assets}/data", "--zone", "test", "--out", "{tmp}/c.npz"]


def _nothing_evaluated(tmp: Path, proc) -> None:
    assert not (tmp / "e").exists(), "the model is checked before any work"


def _no_candidates(tmp: Path, proc) -> None:
    assert not (tmp / "c.npz").exists(), "a refused run writes no candidate file"


CASES += [
    Case(
        "evaluate_v1_config_with_a_v0_model",
        ["evaluate", "--config", EVAL_V1, "--out", "{tmp}/e", "--onnx", "models/v0_tiny"],
        error=["--onnx models/v0_tiny is a v0 model", "needs a v1 model"],
        check=_nothing_evaluated,
    ),
    Case(
        "evaluate_v0_config_with_a_v1_model",
        ["evaluate", "--config", EVAL, "--out", "{tmp}/e", "--checkpoint", "{assets}/v1.pt"],
        error=["is a v1 model", "eval_v1_tiny.yaml"],
    ),
    Case(
        "evaluate_v1_with_a_v1_model_as_v0_row",
        [
            "evaluate",
            "--config",
            EVAL_V1,
            "--out",
            "{tmp}/e",
            "--checkpoint",
            "{assets}/v1.pt",
            "--v0-model",
            "{assets}/v1.pt",
        ],
        error=["--v0-model", "is a v1 model", "needs a v0 model"],
    ),
    Case(
        "evaluate_fresh_on_one_zone",
        ["evaluate", "--config", EVAL, "--out", "{tmp}/e", "--onnx", "models/v0_tiny", "--fresh"],
        error=["--fresh", "config with sets:"],
        check=_nothing_evaluated,
    ),
    Case(
        "evaluate_v0_config_with_a_v0_row",
        ["evaluate", "--config", EVAL, "--out", "{tmp}/e", "--onnx", "models/v0_tiny", "--v0-model", "x"],
        error=["--v0-model", "v1 evaluation"],
    ),
    Case(
        "candidates_with_a_v0_model",
        [*CANDIDATES, "--model", "models/v0_tiny"],
        error=["--model models/v0_tiny is a v0 model", "needs a v1 model"],
        check=_no_candidates,
    ),
    Case(
        "candidates_without_a_size",
        CANDIDATES,
        error=["--model", "--input-hw"],
        check=_no_candidates,
    ),
    Case(
        "candidates_dataset_without_twin_files",
        [*CANDIDATES, "--input-hw", "72", "128"],
        error=["test_twin_dem", "planet-nn generate"],
        check=_no_candidates,
    ),
    Case(
        "candidates_step_zero",
        [*CANDIDATES, "--input-hw", "72", "128", "--step-m", "0"],
        error=["--step-m", "positive"],
        check=_no_candidates,
    ),
    Case(
        "candidates_out_is_a_folder",
        [*CANDIDATES[:-1], "{tmp}", "--input-hw", "72", "128"],
        error=["is a folder"],
    ),
]

# --- real maps (GeoTIFF, written by rasterio in the assets): one line each, exit 2
GEO_LOCALISE = [*LOCALISE[:4], "{assets}/geo/moon.tif", *LOCALISE[5:], "--query", "{assets}/query.png"]
CASES += [
    Case(
        "geotiff_without_georeferencing",
        [*LOCALISE[:4], "{assets}/geo/nogeo.tif", *LOCALISE[5:], "--query", "{assets}/query.png"],
        error=["no georeferencing", "--geo"],
    ),
    *[
        Case(
            f"geotiff_pixel_type_{dtype}",
            [*INDEX[:3], f"{{assets}}/geo/{dtype}.tif", *INDEX[4:], "{tmp}/i.npz"],
            error=[dtype, "uint8, uint16"],
        )
        for dtype in ("int32", "complex64")
    ],
    Case(
        "geotiff_rotated_not_flipped",
        [*LOCALISE[:4], "{assets}/geo/rotated.tif", *LOCALISE[5:], "--query", "{assets}/query.png"],
        error=["rotated or sheared", "north up"],
    ),
    Case(
        "dtm_in_another_crs_than_the_map",
        [*GEO_LOCALISE, "--dtm", "{assets}/geo/dtm_clon180.tif"],
        error=["DTM", "is in", "but the map is in", "reproject"],
        check=_no_result,
    ),
    Case(
        "localise_map_entirely_nodata",
        [*LOCALISE[:4], "{assets}/geo/nodata.tif", *LOCALISE[5:], "--query", "{assets}/query.png"],
        error=["more than 50% no-data"],
        check=_no_result,
    ),
    Case(
        "index_region_entirely_nodata",
        [*INDEX[:3], "{assets}/geo/east_nodata.tif", *INDEX[4:], "{tmp}/i.npz", "--region", "70,0,128,64"],
        error=["more than 50% no-data", "--region"],
    ),
]


def _all_nodata_mask(tmp: Path, assets: Path) -> None:
    import cv2
    import numpy as np

    cv2.imwrite(str(tmp / "mask.png"), np.full((256, 256), 255, np.uint8))


# --- coregister: inputs that cannot be co-registered, refused before any output
COREG = ["coregister", "--fixed", "{assets}/map.png", "--out", "{tmp}/c"]


def _no_coreg_output(tmp: Path, proc) -> None:
    assert not (tmp / "c" / "coregister.json").exists(), "a refused co-registration writes nothing"


CASES += [
    Case(
        "coregister_sizes_differ",
        [*COREG, "--moving", "{assets}/query.png"],
        error=["224 x 224", "256 x 256", "same size"],
        check=_no_coreg_output,
    ),
    Case(
        "coregister_missing_file",
        [*COREG, "--moving", "{tmp}/nothere.pgm"],
        error=["--moving", "nothere.pgm", "does not exist"],
        check=_no_coreg_output,
    ),
    Case(
        "coregister_mask_of_another_size",
        [*COREG, "--moving", "{assets}/map.png", "--moving-mask", "{assets}/query.png"],
        error=["--moving-mask", "224 x 224", "256 x 256"],
        check=_no_coreg_output,
    ),
    Case(
        "coregister_all_nodata_mask",
        [*COREG, "--moving", "{assets}/map.png", "--fixed-mask", "{tmp}/mask.png"],
        error=["--fixed-mask", "every pixel as no-data", "--mask-nonzero valid"],
        setup=_all_nodata_mask,
        check=_no_coreg_output,
    ),
]


def _geotiffs(root: Path, rng) -> None:
    """Small GeoTIFFs in the Moon's equirectangular CRS (and broken ones) for the rows above."""
    import numpy as np
    import rasterio
    from rasterio.transform import Affine, from_origin

    root.mkdir()

    def write(name, data, crs="IAU_2015:30110", transform=None, **kw):
        transform = from_origin(0.0, 64.0, 0.25, 0.25) if transform is None else transform
        h, w = data.shape
        profile = {"driver": "GTiff", "width": w, "height": h, "count": 1, "dtype": data.dtype.name}
        with rasterio.open(root / name, "w", crs=crs, transform=transform, **profile, **kw) as f:
            f.write(data, 1)

    image = rng.integers(1, 256, (256, 256), dtype=np.uint8)
    write("moon.tif", image)
    write("nogeo.tif", image, crs=None, transform=Affine.identity())
    write("int32.tif", image.astype(np.int32))
    write("complex64.tif", image.astype(np.complex64))
    write("rotated.tif", image, transform=Affine(0.25, 0.05, 0.0, 0.0, -0.25, 64.0))
    write("dtm_clon180.tif", image.astype(np.float32), crs="IAU_2015:30115")
    write("nodata.tif", np.zeros_like(image), nodata=0)
    east = np.concatenate([image, np.zeros_like(image)], axis=1)  # x 64..128 m is no-data
    write("east_nodata.tif", east, nodata=0)


def _crops_named_test(tmp: Path, assets: Path) -> None:
    (tmp / "test").mkdir()
    shutil.copy(assets / "map.png", tmp / "test" / "crop.png")


# --- realism: the evaluation-only crops and a folder that is no world
CASES += [
    Case(
        "realism_refuses_test_crops",
        ["realism", "--world", "{tmp}", "--real", "{tmp}/test", "--out", "{tmp}/r"],
        error=["test", "evaluation only", "train"],
        setup=_crops_named_test,
    ),
    Case(
        "realism_world_is_not_a_world",
        ["realism", "--world", "{tmp}/test", "--real", "{tmp}/train", "--out", "{tmp}/r"],
        error=["--world", "neither a finished world folder", "planet-nn world"],
        setup=lambda tmp, assets: (
            [(tmp / d).mkdir() for d in ("test", "train")]
            and shutil.copy(assets / "map.png", tmp / "train" / "crop.png")
        ),
    ),
]


def run_case(case: Case, tmp: Path, assets: Path) -> subprocess.CompletedProcess | None:
    """Run the case's subprocess in ``tmp`` (None: it cannot run on this machine)."""
    tmp.mkdir(parents=True, exist_ok=True)
    file = tmp / "existing.txt"
    file.write_text("not a folder\n")
    ro = tmp / "ro"
    ro.mkdir(exist_ok=True)
    if case.setup is not None:
        case.setup(tmp, assets)
    places = {"{tmp}": tmp, "{file}": file, "{ro}": ro, "{assets}": assets}
    argv = [
        functools.reduce(lambda a, kv: a.replace(kv[0], str(kv[1])), places.items(), a) for a in case.argv
    ]
    cmd = [sys.executable, "-m", "planet_nn.cli", *argv]
    if any("{ro}" in a for a in case.argv):
        if not _can_unshare():
            return None
        mount = f'mount -t tmpfs -o ro tmpfs {ro} && exec "$@"'
        cmd = ["unshare", "-m", "sh", "-c", mount, "sh", *cmd]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, env=env, timeout=300)


@functools.cache
def _can_unshare() -> bool:
    return shutil.which("unshare") is not None and subprocess.run(["unshare", "-m", "true"]).returncode == 0


@pytest.fixture(scope="module")
def assets(tmp_path_factory) -> Path:
    """Shared inputs: a small map with its sidecar, queries, a NaN checkpoint and ONNX model."""
    import cv2
    import numpy as np

    a = tmp_path_factory.mktemp("assets")
    rng = np.random.default_rng(0)
    cv2.imwrite(str(a / "map.png"), rng.integers(0, 256, (256, 256), dtype=np.uint8))
    _write_geo(a / "map.json", x_min_m=0.0, y_max_m=64.0, res_m=0.25, width_px=256, height_px=256)
    query = rng.integers(0, 256, (224, 224), dtype=np.uint8)
    cv2.imwrite(str(a / "query.png"), query)
    cv2.imwrite(str(a / "q_float_0_255.tiff"), query.astype(np.float32))  # 0..255 in a float file
    _write_geo(a / "q_float_0_255.json", x_min_m=0.0, y_max_m=56.0, res_m=0.25, width_px=224, height_px=224)
    _geotiffs(a / "geo", np.random.default_rng(13))
    _fake_dataset(a / "data", rng)
    _nan_checkpoint(a / "nan.pt")
    _v1_checkpoint(a / "v1.pt")
    _nan_onnx_model(REPO / "models" / "v0_tiny", a / "nan_model")
    _v1_assets(a)
    return a


def _v1_assets(a: Path) -> None:
    """A v1_tiny export (random weights) and candidate files that fit it or not."""
    import numpy as np
    import torch

    from planet_nn.export.onnx import export_onnx
    from planet_nn.models.config import preset
    from planet_nn.models.registry import build_model
    from planet_nn.search.candidates_file import write_candidates

    torch.manual_seed(0)
    export_onnx(build_model(preset("v1_tiny", input_hw=[72, 128])), a / "v1")
    views, xy = np.full((3, 4, 72, 128), 100, np.uint8), np.arange(6.0).reshape(3, 2)
    write_candidates(a / "cands.npz", views, xy, 0.0)
    write_candidates(a / "cands_64.npz", views[..., :64, :64], xy, 0.0)
    write_candidates(a / "cands_yaw90.npz", views, xy, 90.0)
    write_candidates(a / "cands_two.npz", views, xy, [0.0, 90.0, 90.0])
    np.savez(a / "cands_noyaw.npz", views=views, xy_m=xy)


def _write_geo(path: Path, **fields) -> None:
    """A MapGeo JSON sidecar (x_min_m, y_max_m, res_m, width_px, height_px)."""
    import json

    path.write_text(json.dumps(fields))


def _fake_dataset(root: Path, rng) -> None:
    """A dataset folder as ``generate`` writes it, without rendering: zone "test", 8 locations
    in one shard on a 200 m map, its zone files listed with sha256 in manifest.json."""
    import json

    import cv2
    import numpy as np

    from planet_nn.data import shards
    from planet_nn.fileio import sha256_file

    (root / "zones").mkdir(parents=True)
    side, res = 256, 200.0 / 256
    orbital_map = rng.integers(0, 256, (side, side), dtype=np.uint8)
    cv2.imwrite(str(root / "zones" / "test_orbital.png"), orbital_map)
    _write_geo(
        root / "zones" / "test_orbital.json",
        x_min_m=0.0,
        y_max_m=200.0,
        res_m=res,
        width_px=side,
        height_px=side,
    )
    n, s = 8, 64
    arrays = {
        "index": np.arange(n),
        "xy_m": rng.uniform(80.0, 120.0, (n, 2)),
        "z_m": np.zeros(n),
        "yaw_rad": np.zeros(n),
        "views": np.zeros((n, 4, 8, 8), np.uint8),
        "topdown": rng.integers(0, 256, (n, s, s), dtype=np.uint8),
        "orbital": rng.integers(0, 256, (n, s, s), dtype=np.uint8),
        "twin_views": np.zeros((n, 4, 8, 8), np.uint8),
    }
    sha = shards.write_shard(root / "test" / "shard_00000.npz", arrays)
    (root / "config.yaml").write_text(
        "square_m: 50.0\norbital_margin_m: 50.0\nshard_size: 8\nzones: {test: 8}\n"
    )
    entry = {
        "path": "test/shard_00000.npz",
        "sha256": sha,
        "locations": n,
        "zone": "test",
        "shard": 0,
        "number": 0,
        "first_id": 0,
    }
    files = {f"zones/{p.name}": sha256_file(p) for p in sorted((root / "zones").iterdir())}
    manifest = {
        "version": shards.DATASET_VERSION,
        "config_hash": "fake",
        "shards": {"test/0": entry},
        "files": files,
    }
    (root / "manifest.json").write_text(json.dumps(manifest))


def _nan_checkpoint(path: Path) -> None:
    """A v0_tiny checkpoint whose first conv holds NaN (what a diverged run leaves)."""
    import torch

    from planet_nn.config import load_config, to_dict
    from planet_nn.models.checkpoint import save_checkpoint
    from planet_nn.models.registry import build_model
    from planet_nn.train.config import RunConfig

    cfg = load_config(RunConfig, REPO / RUN)
    model = build_model(cfg.model)
    with torch.no_grad():
        next(model.parameters()).fill_(float("nan"))
    best = {"metric": "auc", "value": 0.5, "step": 1}
    save_checkpoint(path, {"config": to_dict(cfg), "model": model.state_dict(), "step": 1, "best": best})


def _v1_checkpoint(path: Path) -> None:
    """An untrained v1_tiny checkpoint (MatchOffsetNet, 4 views)."""
    import torch
    from conftest import save_tiny_checkpoint

    from planet_nn.models.config import preset
    from planet_nn.models.registry import build_model

    torch.manual_seed(0)
    save_tiny_checkpoint(path, build_model(preset("v1_tiny")))


def _nan_onnx_model(src: Path, dst: Path) -> None:
    """The shipped model with NaN in one head weight; its card's sha256 updated to match."""
    import json

    import numpy as np
    import onnx
    from onnx import numpy_helper

    from planet_nn.fileio import sha256_file

    shutil.copytree(src, dst)
    graph = onnx.load(str(dst / "head.onnx"))
    init = next(t for t in graph.graph.initializer if t.data_type == onnx.TensorProto.FLOAT)
    init.CopyFrom(numpy_helper.from_array(np.full_like(numpy_helper.to_array(init), np.nan), init.name))
    onnx.save(graph, str(dst / "head.onnx"))
    card = json.loads((dst / "model_card.json").read_text())
    card["files"]["head.onnx"]["sha256"] = sha256_file(dst / "head.onnx")
    (dst / "model_card.json").write_text(json.dumps(card))


@pytest.fixture(scope="module")
def started(request, tmp_path_factory, assets):
    """The selected cases run a few at a time in the background: they mostly wait on imports,
    so they overlap; a few, not all, to bound memory (each imports torch or onnxruntime)."""
    params = [getattr(getattr(item, "callspec", None), "params", {}) for item in request.session.items]
    selected = {p["case"].id for p in params if isinstance(p.get("case"), Case)}  # this file's cases
    with concurrent.futures.ThreadPoolExecutor(max_workers=4) as pool:
        futures = {}
        for case in CASES:
            if case.id in selected:
                tmp = tmp_path_factory.mktemp(case.id)
                futures[case.id] = (tmp, pool.submit(run_case, case, tmp, assets))
        yield futures
        pool.shutdown(cancel_futures=True)  # -x or a failure: do not run the rest


PROGRESS = re.compile(r"\d+%\|")  # a tqdm bar line ("map index:  40%|####  | 2/5")


def assert_one_line_error(proc: subprocess.CompletedProcess, words: list[str]) -> str:
    """The CLI's promise (conftest's check), progress bars printed before the error aside."""
    lines = [x for x in proc.stderr.splitlines() if x.strip() and not PROGRESS.search(x)]
    kept = subprocess.CompletedProcess(proc.args, proc.returncode, proc.stdout, "\n".join(lines))
    return check_one_line_error(kept, *words)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_case(case: Case, started) -> None:
    tmp, future = started[case.id]
    proc = future.result()
    if proc is None:
        pytest.skip("needs unshare -m to mount a read-only file system")
    if case.rc == 2:
        said = assert_one_line_error(proc, case.error)
    else:
        assert proc.returncode == case.rc, proc.stderr[-3000:]
        said = proc.stderr
        for w in case.error:
            assert w in said, said[-3000:]
    for w in case.absent:
        assert w not in said, said
    if case.check is not None:
        case.check(tmp, proc)


def _float_keys(cls: type, prefix: str = "") -> list[str]:
    """Dotted keys of every float field of a config dataclass, nested sections included."""
    keys = []
    for f in dataclasses.fields(cls):
        hint = typing.get_type_hints(cls)[f.name]
        args = [a for a in typing.get_args(hint) if a is not type(None)] or [hint]
        if float in args:
            keys.append(f"{prefix}{f.name}")
        elif dataclasses.is_dataclass(hint):
            keys += _float_keys(hint, f"{prefix}{f.name}.")
    return keys


def _config_classes():
    from planet_nn.base.rig_config import RigConfig
    from planet_nn.data.config import DataConfig
    from planet_nn.search.config import EvalConfig
    from planet_nn.train.config import RunConfig
    from planet_nn.world.config import WorldConfig

    return [WorldConfig, DataConfig, RunConfig, EvalConfig, RigConfig]


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_every_float_field_refuses_non_finite(value: str) -> None:
    """In-process companion of the CLI cases: NaN and inf refused in each float field, key named."""
    from planet_nn.config import load_config
    from planet_nn.errors import ConfigError

    checked = 0
    for cls in _config_classes():
        for key in _float_keys(cls):
            with pytest.raises(ConfigError, match=re.escape(key)):
                load_config(cls, None, [f"{key}={value}"])
            checked += 1
    assert checked > 50


def test_readme_says_which_commands_take_overrides() -> None:
    """The README's list of commands with key=value overrides is what their --help shows."""
    from planet_nn.cli import COMMANDS, build_parser

    text = (REPO / "README.md").read_text()
    assert "Every command takes `key=value`" not in text
    sentence = re.search(r"((?:`\w+`,? (?:and )?)+)take `key=value` overrides", text)
    assert sentence, "README must say which commands take key=value overrides"
    claimed = set(re.findall(r"`(\w+)`", sentence.group(1)))
    takes = set()
    for name in COMMANDS:
        sub = build_parser(name)._subparsers._group_actions[0].choices[name]
        if any(a.dest == "overrides" for a in sub._actions):
            takes.add(name)
    assert claimed == takes
