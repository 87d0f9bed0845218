"""The rover runtime: no torch, OnnxScorer, and `planet-nn localise` end to end (onnxruntime)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest
import torch
from conftest import heavy_imports

from planet_nn.base.mapgeo import MapGeo
from planet_nn.export.onnx import export_onnx
from planet_nn.models.config import preset
from planet_nn.models.registry import build_model

RES_M, SIZE_PX = 0.5, 240  # a 120 m x 120 m synthetic map; 50 m windows are 100 px


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """An exported tiny v0 model and a smooth random orbital map with its sidecar."""
    root = tmp_path_factory.mktemp("rt")
    torch.manual_seed(0)
    model = build_model(preset("v0_tiny", input_hw=[64, 64])).eval()
    export_onnx(model, root / "model")
    rng = np.random.default_rng(0)
    image = cv2.GaussianBlur(rng.random((SIZE_PX, SIZE_PX)).astype(np.float32), (0, 0), 3)
    image = cv2.normalize(image, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    cv2.imwrite(str(root / "map.png"), image)
    geo = MapGeo(x_min_m=1000.0, y_max_m=2000.0, res_m=RES_M, width_px=SIZE_PX, height_px=SIZE_PX)
    geo.save(root / "map.json")
    # the query: the exact 50 m window centred at (1045, 1935) m, at 1000 px like a reprojection
    crop = geo.crop(image, 1045.0, 1935.0, 50.0)
    cv2.imwrite(str(root / "query.png"), cv2.resize(crop, (200, 200), interpolation=cv2.INTER_LINEAR))
    return {"root": root, "model": model, "image": image, "geo": geo}


def localise_cmd(root, *extra, check_torch=False):
    args = [
        "localise",
        "--model",
        str(root / "model"),
        "--map",
        str(root / "map.png"),
        "--query",
        str(root / "query.png"),
        "--out",
        str(root / "out"),
        *map(str, extra),
    ]
    code = (
        "import sys; from planet_nn.cli import main; rc = main(sys.argv[1:]); "
        "print('TORCH_IMPORTED', 'torch' in sys.modules); sys.exit(rc)"
    )
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True)


def test_runtime_and_every_module_it_imports_never_import_torch():
    # import every runtime module, then each planet_nn module that pulled in, in a fresh process
    walk = (
        "import importlib, pkgutil, sys, planet_nn.runtime as r; "
        "[importlib.import_module(m.name) for m in pkgutil.walk_packages(r.__path__, 'planet_nn.runtime.')]; "
        "print(' '.join(sorted(m for m in sys.modules if m.startswith('planet_nn'))))"
    )
    res = subprocess.run([sys.executable, "-c", walk], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    modules = res.stdout.split()
    assert "planet_nn.runtime.localise" in modules and "planet_nn.search.index" in modules
    assert "planet_nn.runtime.rover_views" in modules and "planet_nn.geometry.ground" in modules
    for module in modules:
        heavy = heavy_imports(module)
        assert heavy == "[]", f"{module} imports {heavy}"


def test_localise_end_to_end_and_cached_index(world):
    root = world["root"]
    res = localise_cmd(root, "--top", 3, "--step-m", 10)
    assert res.returncode == 0, res.stderr
    assert "TORCH_IMPORTED False" in res.stdout
    out = json.loads((root / "out" / "localise.json").read_text())
    assert out["candidates"] == 64 and out["grid_shape"] == [8, 8] and out["index_built"]
    assert [t["rank"] for t in out["top"]] == [1, 2, 3]
    scores = [t["score"] for t in out["top"]]
    assert scores == sorted(scores, reverse=True)
    # the same ranking as the eager torch model's plain forward over every (query, window) pair
    model, image, geo = world["model"], world["image"], world["geo"]
    grey = image.astype(np.float32) / 255.0  # the runtime resizes float images in [0, 1]
    query = cv2.imread(str(root / "query.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0
    query = cv2.resize(query, (64, 64), interpolation=cv2.INTER_AREA)
    xs = 1025.0 + 10 * np.arange(8)
    ys = 2000.0 - 25.0 - 10 * np.arange(8)
    centres = [(x, y) for y in ys for x in xs]
    windows = np.stack(
        [cv2.resize(geo.crop(grey, x, y, 50.0), (64, 64), interpolation=cv2.INTER_AREA) for x, y in centres]
    )
    with torch.no_grad():
        q = torch.from_numpy(query)[None, None].expand(64, -1, -1, -1)
        plain = model.match_score(model(q, torch.from_numpy(windows)[:, None])).numpy()
    best = np.argsort(-plain)[:3]
    assert [(t["x_m"], t["y_m"]) for t in out["top"]] == [centres[i] for i in best]
    np.testing.assert_allclose(scores, plain[best], rtol=1e-4, atol=1e-4)
    # a second run reuses the index and prints the same answer
    res2 = localise_cmd(root, "--top", 3, "--step-m", 10)
    assert res2.returncode == 0, res2.stderr
    out2 = json.loads((root / "out" / "localise.json").read_text())
    assert not out2["index_built"] and out2["top"] == out["top"]


def test_corrupt_index_is_refused(world, tmp_path):
    root = world["root"]
    res = localise_cmd(root, "--step-m", 20)
    assert res.returncode == 0, res.stderr
    index = json.loads((root / "out" / "localise.json").read_text())["index"]
    with open(index, "r+b") as f:
        f.seek(0)
        f.write(b"garbage!")
    res = localise_cmd(root, "--step-m", 20)
    assert res.returncode == 2 and "corrupt" in res.stderr and len(res.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("setup", "extra", "message"),
    [
        ("nonsquare_query", [], "must be the square top-down"),
        ("small_map", [], "smaller than one 50 m window"),
        (None, ["--step-m", 0], "--step-m must be positive"),
        (None, ["--step-m", -5], "--step-m must be positive"),
        ("no_sidecar", [], "sidecar"),
        (None, ["--top", 0], "--top must be >= 1"),
    ],
)
def test_bad_input_exits_2_with_one_line(world, tmp_path, setup, extra, message):
    src = world["root"]
    root = tmp_path
    (root / "model").symlink_to(src / "model")
    image, geo = world["image"], world["geo"]
    query = cv2.imread(str(src / "query.png"), cv2.IMREAD_GRAYSCALE)
    if setup == "nonsquare_query":
        query = query[:, :150]
    if setup == "small_map":
        image, geo = image[:80, :80], geo.sub(0, 0, 80, 80)
    cv2.imwrite(str(root / "query.png"), query)
    cv2.imwrite(str(root / "map.png"), image)
    if setup != "no_sidecar":
        geo.save(root / "map.json")
    res = localise_cmd(root, *extra)
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], res.stderr
    assert not (root / "out" / "localise.json").exists()


def test_v1_model_is_refused_by_the_runtime(tmp_path):
    torch.manual_seed(0)
    export_onnx(build_model(preset("v1_tiny", input_hw=[48, 80])), tmp_path / "model")
    cv2.imwrite(str(tmp_path / "map.png"), np.zeros((240, 240), np.uint8))
    MapGeo(0.0, 120.0, 0.5, 240, 240).save(tmp_path / "map.json")
    cv2.imwrite(str(tmp_path / "query.png"), np.zeros((64, 64), np.uint8))
    res = localise_cmd(tmp_path)
    assert res.returncode == 2 and "v1" in res.stderr


def test_v1_views_against_prerendered_candidates(tmp_path):
    from planet_nn.search.candidates_file import write_candidates

    torch.manual_seed(0)
    model = build_model(preset("v1_tiny")).eval()
    h, w = model.cfg.input_hw
    export_onnx(model, tmp_path / "model")
    rng = np.random.default_rng(3)
    views = (rng.random((12, 4, h, w)) * 255).astype(np.uint8)
    xy = np.stack([np.arange(12) * 5.0, np.arange(12) * -2.0], axis=1)
    # 12 candidates at heading 0 and 3 more at 90 deg, which a rover heading 0 never searches
    more = (rng.random((3, 4, h, w)) * 255).astype(np.uint8)
    yaw = np.r_[np.zeros(12), np.full(3, 90.0)]
    write_candidates(tmp_path / "cands.npz", np.concatenate([views, more]), np.r_[xy, xy[:3]], yaw, zone="t")
    for k in range(4):
        cv2.imwrite(str(tmp_path / f"view{k}.png"), views[7, k])
    view_args = [str(tmp_path / f"view{k}.png") for k in range(4)]
    code = (
        "import sys; from planet_nn.cli import main; rc = main(sys.argv[1:]); "
        "print('T', 'torch' in sys.modules); sys.exit(rc)"
    )
    base = [
        sys.executable,
        "-c",
        code,
        "localise",
        "--model",
        str(tmp_path / "model"),
        "--out",
        str(tmp_path / "out"),
    ]
    res = subprocess.run(
        [
            *base,
            "--views",
            *view_args,
            "--candidates",
            str(tmp_path / "cands.npz"),
            "--top",
            "4",
            "--yaw-deg",
            "0",
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert "T False" in res.stdout
    out = json.loads((tmp_path / "out" / "localise.json").read_text())
    assert out["candidates"] == 12 and out["candidates_in_file"] == 15 and out["heading_deg"] == 0.0
    assert "est = candidate + predicted offset" in res.stdout
    with torch.no_grad():
        q = torch.from_numpy(views[7:8].astype(np.float32) / 255).expand(12, -1, -1, -1)
        plain = model(q, torch.from_numpy(views.astype(np.float32) / 255))
    best = np.argsort(-model.match_score(plain).numpy())[:4]
    assert [(t["x_m"], t["y_m"]) for t in out["top"]] == [tuple(xy[i]) for i in best]
    for t, i in zip(out["top"], best, strict=True):
        np.testing.assert_allclose([t["dx_m"], t["dy_m"]], plain["offset"][i].numpy(), rtol=1e-4, atol=1e-4)
        assert t["est_x_m"] == pytest.approx(t["x_m"] + t["dx_m"])
    # a view of the wrong size, or --views without --candidates: exit 2, one line
    cv2.imwrite(str(tmp_path / "view0.png"), views[7, 0, :, :60])
    res = subprocess.run(
        [*base, "--views", *view_args, "--candidates", str(tmp_path / "cands.npz")],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2 and f"the model expects {w} x {h} px views" in res.stderr
    res = subprocess.run([*base, "--views", *view_args], capture_output=True, text=True)
    assert res.returncode == 2 and "--candidates" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_onnx_scorer_checks_inputs_and_files(world, tmp_path):
    from planet_nn.errors import DataError, InputError
    from planet_nn.search.onnx_scorer import OnnxScorer

    scorer = OnnxScorer(world["root"] / "model")
    with pytest.raises(InputError, match=r"shape \(1, 1, 32, 64\).*\(B, 1, 64, 64\)"):
        scorer.encode_query(np.zeros((1, 1, 32, 64), np.float32))
    bad = np.zeros((1, 1, 64, 64), np.float32)
    bad[0, 0, 1, 1] = np.nan
    with pytest.raises(InputError, match="NaN"):
        scorer.encode_map(bad)
    with pytest.raises(InputError, match="predicts no offset"):
        scorer.offset_projected(np.zeros(scorer.query_dim), np.zeros((2, scorer.projected_dim)))
    with pytest.raises(InputError, match="rebuild the index"):
        scorer.score_projected(np.zeros(scorer.query_dim), np.zeros((2, scorer.projected_dim + 1)))
    shutil.copytree(world["root"] / "model", tmp_path / "model")
    with open(tmp_path / "model" / "head.onnx", "ab") as f:
        f.write(b"\x00")
    with pytest.raises(DataError, match="sha256"):
        OnnxScorer(tmp_path / "model")


class TestTopPlaces:
    """Non-maximum suppression of the top N the runtime prints (numpy only)."""

    xy = np.array([[0.0, 0.0], [5.0, 0.0], [50.0, 0.0], [10.0, 0.0], [100.0, 0.0]])
    scores = np.array([5.0, 4.0, 3.0, 2.0, 1.0])

    def test_off_is_the_plain_top_n(self):
        from planet_nn.search.ranking import top_places

        assert top_places(self.scores, self.xy, 3).tolist() == [0, 1, 2]

    def test_skips_places_closer_than_the_radius(self):
        from planet_nn.search.ranking import top_places

        # 1 (5 m) and 3 (10 m) lie within 12 m of candidate 0; 2 and 4 are distinct places
        assert top_places(self.scores, self.xy, 3, nms_m=12.0).tolist() == [0, 2, 4]

    def test_radius_exactly_between_is_kept(self):
        from planet_nn.search.ranking import top_places

        assert top_places(self.scores, self.xy, 2, nms_m=5.0).tolist() == [0, 1]


def test_sun_alignment_turns_query_and_windows_for_a_map_lit_from_elsewhere(world, tmp_path):
    """A map lit from 270 deg and a model trained under 90 deg: two quarter turns, and the
    scores are the eager model's on the turned query and windows; ``off`` and a card
    without ``training_sun`` leave them unturned."""
    root = tmp_path
    shutil.copytree(world["root"] / "model", root / "model")
    shutil.copy(world["root"] / "map.png", root / "map.png")
    shutil.copy(world["root"] / "query.png", root / "query.png")
    world["geo"].save(root / "map.json", extra={"sun": {"elevation_deg": 20.0, "azimuth_deg": 270.0}})
    res = localise_cmd(root, "--top", 64, "--step-m", 10)
    assert res.returncode == 0, res.stderr
    out = json.loads((root / "out" / "localise.json").read_text())
    assert out["sun_align"] == {"applied": False, "reason": "auto: the model card's training_sun unknown"}
    card_path = root / "model" / "model_card.json"
    card = json.loads(card_path.read_text())
    card_path.write_text(json.dumps({**card, "training_sun": {"azimuth_deg": 90.0, "elevation_deg": 30.0}}))
    res = localise_cmd(root, "--top", 64, "--step-m", 10, "--out", root / "turned")
    assert res.returncode == 0, res.stderr
    assert "turned 2 quarter turn(s)" in res.stdout
    turned = json.loads((root / "turned" / "localise.json").read_text())
    assert turned["sun_align"]["applied"] and turned["sun_align"]["quarter_turns"] == 2
    model, image, geo = world["model"], world["image"], world["geo"]
    grey = image.astype(np.float32) / 255.0
    query = cv2.imread(str(root / "query.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0
    query = np.rot90(cv2.resize(query, (64, 64), interpolation=cv2.INTER_AREA), 2).copy()
    by_place = {(t["x_m"], t["y_m"]): t["score"] for t in turned["top"]}
    centres = sorted(by_place)
    windows = np.stack(
        [
            np.rot90(cv2.resize(geo.crop(grey, x, y, 50.0), (64, 64), interpolation=cv2.INTER_AREA), 2)
            for x, y in centres
        ]
    ).copy()
    with torch.no_grad():
        q = torch.from_numpy(query)[None, None].expand(len(centres), -1, -1, -1)
        plain = model.match_score(model(q, torch.from_numpy(windows)[:, None])).numpy()
    np.testing.assert_allclose([by_place[c] for c in centres], plain, rtol=1e-4, atol=1e-4)
    unturned = {(t["x_m"], t["y_m"]): t["score"] for t in out["top"]}
    assert not np.allclose([unturned[c] for c in centres], plain, atol=1e-3)
    res = localise_cmd(root, "--top", 3, "--step-m", 10, "--sun-align", "off", "--out", root / "off")
    assert res.returncode == 0, res.stderr
    assert json.loads((root / "off" / "localise.json").read_text())["sun_align"]["applied"] is False


def test_mirror_ranks_by_the_mean_of_the_turned_and_the_mirrored_look(world, tmp_path):
    """``--mirror`` with a map lit from 270 deg and a model trained under 90 deg: each score is
    the mean of the eager model's on the turned query and windows and on their north-south
    mirror (the mirror after the turn), with no torch in the process."""
    root = tmp_path
    shutil.copytree(world["root"] / "model", root / "model")
    shutil.copy(world["root"] / "map.png", root / "map.png")
    shutil.copy(world["root"] / "query.png", root / "query.png")
    world["geo"].save(root / "map.json", extra={"sun": {"elevation_deg": 20.0, "azimuth_deg": 270.0}})
    card_path = root / "model" / "model_card.json"
    card = json.loads(card_path.read_text())
    card_path.write_text(json.dumps({**card, "training_sun": {"azimuth_deg": 90.0, "elevation_deg": 30.0}}))
    res = localise_cmd(root, "--top", 64, "--step-m", 10, "--mirror")
    assert res.returncode == 0, res.stderr
    assert "test-time mirror across the line to 90 deg" in res.stdout and "TORCH_IMPORTED False" in res.stdout
    out = json.loads((root / "out" / "localise.json").read_text())
    assert out["mirror"] == {"across_deg": 90.0, "model_sun_azimuth_deg": 90.0, "chosen_by": "--mirror"}
    assert out["sun_align"]["quarter_turns"] == 2
    model, geo = world["model"], world["geo"]
    grey = world["image"].astype(np.float32) / 255.0
    query = cv2.imread(str(root / "query.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0
    query = np.rot90(cv2.resize(query, (64, 64), interpolation=cv2.INTER_AREA), 2)
    by_place = {(t["x_m"], t["y_m"]): t["score"] for t in out["top"]}
    centres = sorted(by_place)
    windows = np.stack(
        [
            np.rot90(cv2.resize(geo.crop(grey, x, y, 50.0), (64, 64), interpolation=cv2.INTER_AREA), 2)
            for x, y in centres
        ]
    )
    looks = []
    with torch.no_grad():
        for q, w in ((query, windows), (query[::-1], windows[:, ::-1])):  # rows flipped: north-south
            q_t = torch.from_numpy(q.copy())[None, None].expand(len(centres), -1, -1, -1)
            looks.append(model.match_score(model(q_t, torch.from_numpy(w.copy())[:, None])).numpy())
    mean = (looks[0] + looks[1]) / 2
    np.testing.assert_allclose([by_place[c] for c in centres], mean, rtol=1e-4, atol=1e-4)
    assert not np.allclose(looks[0], looks[1], atol=1e-3)
    # the mirrored index is its own file: a search without the mirror never reads it
    res = localise_cmd(root, "--top", 3, "--step-m", 10)
    assert res.returncode == 0, res.stderr
    plain = json.loads((root / "out" / "localise.json").read_text())
    assert plain["index_built"] is True and plain["mirror"] is None  # this card says nothing of it
    # a card whose held-out results were measured with the mirror gets it by default
    card_path.write_text(json.dumps({**json.loads(card_path.read_text()), "heldout": {"mirror": True}}))
    res = localise_cmd(root, "--top", 64, "--step-m", 10)
    assert res.returncode == 0, res.stderr
    assert "(chosen by the model card)" in res.stdout
    by_card = json.loads((root / "out" / "localise.json").read_text())
    assert by_card["mirror"]["chosen_by"] == "the model card" and by_card["index_built"] is False
    assert by_card["top"] == out["top"]
    res = localise_cmd(root, "--top", 3, "--step-m", 10, "--no-mirror")
    assert res.returncode == 0, res.stderr
    assert json.loads((root / "out" / "localise.json").read_text())["mirror"] is None


def test_rotation_looks_rank_by_the_mean_of_the_turned_looks_without_torch(world, tmp_path):
    """``--rotation-looks-deg 12``: each score is the mean of the eager model's on the query and
    windows as they are and turned by +12 and -12 deg, with no torch in the process; a card
    measured with them gives them by default, the flag alone turns them off, and an angle past
    45 deg is refused before any work."""
    from planet_nn.base.image_turn import rotated

    root = tmp_path
    shutil.copytree(world["root"] / "model", root / "model")
    shutil.copy(world["root"] / "map.png", root / "map.png")
    shutil.copy(world["root"] / "query.png", root / "query.png")
    shutil.copy(world["root"] / "map.json", root / "map.json")
    res = localise_cmd(root, "--top", 64, "--step-m", 10, "--rotation-looks-deg", 12)
    assert res.returncode == 0, res.stderr
    assert "rotation looks: each pair also turned +12, -12 deg" in res.stdout
    assert "TORCH_IMPORTED False" in res.stdout
    out = json.loads((root / "out" / "localise.json").read_text())
    assert out["rotation_looks"] == {
        "angles_deg": [12.0],
        "turns_deg": [0.0, 12.0, -12.0],
        "looks": 3,
        "chosen_by": "--rotation-looks-deg",
    }
    model, geo = world["model"], world["geo"]
    grey = world["image"].astype(np.float32) / 255.0
    query = cv2.imread(str(root / "query.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0
    query = cv2.resize(query, (64, 64), interpolation=cv2.INTER_AREA)[None, None]
    by_place = {(t["x_m"], t["y_m"]): t["score"] for t in out["top"]}
    centres = sorted(by_place)
    windows = np.stack(
        [cv2.resize(geo.crop(grey, x, y, 50.0), (64, 64), interpolation=cv2.INTER_AREA) for x, y in centres]
    )[:, None]
    looks = []
    with torch.no_grad():
        for angle in (0.0, 12.0, -12.0):
            q = torch.from_numpy(rotated(query, angle)).expand(len(centres), -1, -1, -1)
            looks.append(model.match_score(model(q, torch.from_numpy(rotated(windows, angle)))).numpy())
    np.testing.assert_allclose([by_place[c] for c in centres], np.mean(looks, axis=0), rtol=1e-4, atol=1e-4)
    assert not np.allclose(looks[0], looks[1], atol=1e-3)
    # a card whose held-out results were measured with them gets them by default
    card_path = root / "model" / "model_card.json"
    card = json.loads(card_path.read_text())
    card_path.write_text(json.dumps({**card, "heldout": {"rotation_looks_deg": [12.0]}}))
    res = localise_cmd(root, "--top", 64, "--step-m", 10)
    assert res.returncode == 0, res.stderr
    by_card = json.loads((root / "out" / "localise.json").read_text())
    assert by_card["rotation_looks"]["chosen_by"] == "the model card" and by_card["index_built"] is False
    assert by_card["top"] == out["top"]
    res = localise_cmd(root, "--top", 3, "--step-m", 10, "--rotation-looks-deg")
    assert res.returncode == 0, res.stderr
    plain = json.loads((root / "out" / "localise.json").read_text())
    assert plain["rotation_looks"] is None and plain["index_built"] is True  # its own index
    res = localise_cmd(root, "--top", 3, "--rotation-looks-deg", 50)
    assert res.returncode == 2 and "--rotation-looks-deg: each angle once, in (0, 45] deg" in res.stderr


def test_camera_size_views_are_shrunk_like_the_training_loaders(tmp_path):
    """256 x 144 px camera images for a 128 x 72 px model: within 1 grey level of the
    loaders' uint8 shrink (data/datasets.py resize_stack); another aspect ratio is refused."""
    from planet_nn.data.datasets import resize_stack
    from planet_nn.errors import InputError
    from planet_nn.runtime.localise import read_views

    rng = np.random.default_rng(5)
    noise = rng.integers(0, 256, (4, 144, 256)).astype(np.uint8)
    views = np.stack([cv2.GaussianBlur(v, (0, 0), 1.5) for v in noise])
    paths = []
    for k, view in enumerate(views):
        cv2.imwrite(str(tmp_path / f"v{k}.png"), view)
        paths.append(str(tmp_path / f"v{k}.png"))
    got = read_views(paths, (72, 128))
    want = resize_stack(views, (72, 128)).astype(np.float32) / 255.0
    assert got.shape == (1, 4, 72, 128)
    assert np.abs(got[0] - want).max() <= 1.0 / 255 + 1e-6
    cv2.imwrite(str(tmp_path / "v3.png"), views[3][:, :200])
    with pytest.raises(InputError, match="200 x 144 px; the model expects 128 x 72 px views"):
        read_views(paths, (72, 128))


def test_a_candidate_file_in_the_layout_of_planet_nn_candidates_is_read(tmp_path):
    """views, xy_m and a meta JSON with the heading in it (no yaw_deg array), as the
    evaluation's candidate command writes them; a meta of another format is refused."""
    from planet_nn.errors import DataError
    from planet_nn.search.candidates_file import read_candidates

    rng = np.random.default_rng(4)
    views = rng.integers(0, 256, (5, 4, 72, 128), dtype=np.uint8)
    xy = rng.uniform(0, 50, (5, 2))
    meta = {"format": "planet_nn.candidates/1", "zone": "test", "step_m": 5.0, "yaw_deg": 0.0}
    meta.update(input_hw=[72, 128], grid={"rows": 1, "cols": 5}, twin_sha256="x", dataset="d")
    np.savez(tmp_path / "c.npz", views=views, xy_m=xy, meta=np.array(json.dumps(meta)))
    cands = read_candidates(tmp_path / "c.npz", (72, 128), rover_yaw_deg=359.0)
    assert cands.heading_source == "checked against --yaw-deg" and cands.meta["zone"] == "test"
    np.testing.assert_array_equal(cands.views, views)
    np.testing.assert_array_equal(cands.xy_m, xy)
    np.savez(tmp_path / "old.npz", views=views, xy_m=xy, meta=np.array(json.dumps({**meta, "format": "x/9"})))
    with pytest.raises(DataError, match="has format 'x/9'; this runtime reads planet_nn.candidates/1"):
        read_candidates(tmp_path / "old.npz", (72, 128))


def test_refine_top_rescores_the_top_cells_by_their_best_sub_cell_window(world, tmp_path):
    """``--refine-top 20`` on a 10 m grid: each of the 20 best cells takes the best of the eager
    model's scores on the 3 x 3 windows 3.33 m apart around its centre (the fine grid from the
    map's north-west corner), every other cell keeps its own score; no torch in the process;
    a card measured with refinement turns it on by default."""
    root = tmp_path
    shutil.copytree(world["root"] / "model", root / "model")
    for name in ("map.png", "map.json"):
        shutil.copy(world["root"] / name, root / name)
    model, geo = world["model"], world["geo"]
    off_grid = geo.crop(world["image"], 1025.0 + 7 * 10 / 3, 1975.0 - 13 * 10 / 3, 50.0)  # between centres
    cv2.imwrite(str(root / "query.png"), off_grid)
    plain_run = localise_cmd(root, "--top", 64, "--step-m", 10)
    assert plain_run.returncode == 0, plain_run.stderr
    plain = json.loads((root / "out" / "localise.json").read_text())
    assert plain["refine"] is None and "refined_x_m" not in plain["top"][0]
    res = localise_cmd(root, "--top", 64, "--step-m", 10, "--refine-top", 20)
    assert res.returncode == 0, res.stderr
    assert "TORCH_IMPORTED False" in res.stdout and "the top 20 cells re-ranked" in res.stdout
    out = json.loads((root / "out" / "localise.json").read_text())
    assert out["refine"] == {"chosen_by": "--refine-top", "top_k": 20, "divisions": 3, "fine_step_m": 10 / 3}
    grey = world["image"].astype(np.float32) / 255.0
    query = cv2.imread(str(root / "query.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0
    query = torch.from_numpy(cv2.resize(query, (64, 64), interpolation=cv2.INTER_AREA))[None, None]

    def eager(centres):
        crops = [geo.crop(grey, x, y, 50.0) for x, y in centres]
        w = torch.from_numpy(np.stack([cv2.resize(c, (64, 64), interpolation=cv2.INTER_AREA) for c in crops]))
        with torch.no_grad():
            return model.match_score(model(query.expand(len(w), -1, -1, -1), w[:, None])).numpy()

    coarse = {(t["x_m"], t["y_m"]): t["score"] for t in plain["top"]}
    best = sorted(coarse, key=coarse.get, reverse=True)[:20]
    refined = {(t["x_m"], t["y_m"]): t for t in out["top"]}
    step = 10 / 3
    for x, y in best:
        subs = [(x + i * step, y + j * step) for j in (1, 0, -1) for i in (-1, 0, 1)]
        subs = [(a, b) for a, b in subs if geo.contains_window(a, b, 50.0)]
        scores = eager(subs)
        row = refined[(x, y)]
        assert row["score"] == pytest.approx(max(float(scores.max()), coarse[(x, y)]), abs=1e-4)
        assert row["score"] >= coarse[(x, y)] - 1e-6
        if scores.max() > coarse[(x, y)] + 1e-4:
            np.testing.assert_allclose((row["refined_x_m"], row["refined_y_m"]), subs[int(scores.argmax())])
    for place, row in refined.items():
        if place not in best:
            assert row["score"] == pytest.approx(coarse[place], abs=1e-6)
            assert (row["refined_x_m"], row["refined_y_m"]) == place
    assert any(refined[p]["score"] > coarse[p] + 1e-4 for p in best)  # some cell found a better window
    # a card whose held-out results were measured with refinement gets it by default; --refine-top 0 is off
    card_path = root / "model" / "model_card.json"
    card = json.loads(card_path.read_text())
    card_path.write_text(json.dumps({**card, "heldout": {"refine_top": 20, "refine_divisions": 3}}))
    res = localise_cmd(root, "--top", 64, "--step-m", 10)
    assert res.returncode == 0, res.stderr
    by_card = json.loads((root / "out" / "localise.json").read_text())
    assert by_card["refine"]["chosen_by"] == "the model card" and by_card["top"] == out["top"]
    res = localise_cmd(root, "--top", 64, "--step-m", 10, "--refine-top", 0)
    assert res.returncode == 0, res.stderr
    off = json.loads((root / "out" / "localise.json").read_text())
    assert off["refine"] is None and [t["score"] for t in off["top"]] == [t["score"] for t in plain["top"]]
    bad = localise_cmd(root, "--refine-top", -1)
    assert bad.returncode == 2 and "--refine-top must be >= 0" in bad.stderr
