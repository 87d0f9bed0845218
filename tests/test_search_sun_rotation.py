"""Exact sun alignment (``search/sun_rotation.py``): turned windows and reprojected queries
agree with the quarter turns at multiples of 90 deg, and the evaluation records the turn."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planet_nn.base.camera import load_rig
from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import ConfigError, InputError
from planet_nn.geometry.config import ReprojectConfig
from planet_nn.geometry.ground import GroundProjector
from planet_nn.search.config import EvalConfig
from planet_nn.search.grid import crop_windows, make_grid
from planet_nn.search.sun_align import turn_name
from planet_nn.search.sun_rotation import (
    TurnedZone,
    alignment_angle_deg,
    binned_axis_turn_deg,
    camera_axis_turn_deg,
    check_heading_step,
    dataset_projector,
    exact_turn,
    heading_bins_deg,
    query_turns_deg,
    turned_crops,
    windows_beyond_map,
)

ROOT = Path(__file__).resolve().parents[1]


@given(st.floats(0, 360), st.floats(0, 360))
def test_the_angle_brings_the_light_onto_the_model_azimuth(light, model):
    psi = alignment_angle_deg(light, model)
    assert -180.0 <= psi < 180.0
    assert math.isclose((light - psi - model + 540.0) % 360.0 - 180.0, 0.0, abs_tol=1e-9)


def test_the_angle_refuses_nan():
    with pytest.raises(InputError, match="finite"):
        alignment_angle_deg(float("nan"), 90.0)


def small_map(seed: int = 0) -> tuple[np.ndarray, MapGeo]:
    rng = np.random.default_rng(seed)
    image = (rng.random((90, 90)) * 255).astype(np.uint8)
    return image, MapGeo(0.0, 90.0, 1.0, 90, 90)


@pytest.mark.parametrize(("angle", "k"), [(0.0, 0), (90.0, 1), (-90.0, 3), (180.0, 2)])
def test_turned_windows_equal_the_quarter_turns_at_right_angles(angle, k):
    image, geo = small_map()
    grid = make_grid(geo, window_m=21.0, step_m=7.0, region=(20.0, 20.0, 70.0, 70.0))
    ids = np.arange(len(grid))
    plain = crop_windows(image, grid, ids)
    np.testing.assert_array_equal(turned_crops(image, grid, ids, angle), np.rot90(plain, k, axes=(1, 2)))


def test_a_turned_window_is_the_turned_neighbourhood_of_its_centre():
    image, geo = small_map(1)
    grid = make_grid(geo, window_m=21.0, step_m=7.0, region=(20.0, 20.0, 70.0, 70.0))
    at_30 = turned_crops(image, grid, np.arange(len(grid)), 30.0).astype(np.float64)
    at_0 = crop_windows(image, grid, np.arange(len(grid))).astype(np.float64)
    # the centre pixel stays; the rest moved, so the window is not the plain crop
    np.testing.assert_array_equal(at_30[:, 10, 10], at_0[:, 10, 10])
    assert np.abs(at_30 - at_0).mean() > 20


def test_windows_beyond_the_map_are_counted():
    image, geo = small_map()
    edge = make_grid(geo, window_m=30.0, step_m=30.0)  # windows edge to edge over the map
    inner = make_grid(geo, window_m=30.0, step_m=10.0, region=(25.0, 25.0, 65.0, 65.0))
    assert windows_beyond_map(edge, 0.0) == 0 and windows_beyond_map(edge, 90.0) == 0
    assert windows_beyond_map(edge, 30.0) == len(edge) - 1  # all but the centre one touch an edge
    assert windows_beyond_map(inner, 45.0) == 0  # 21.2 m of half-diagonal fits in 25 m
    assert turned_crops(image, edge, np.arange(len(edge)), 30.0).shape == (len(edge), 30, 30)


def test_a_turned_query_is_the_reprojection_turned():
    from test_runtime_rover_views import rendered_views

    rig = load_rig(ROOT / "configs" / "rig" / "tiny.yaml")
    views = rendered_views(rig, 3.3, -2.1, 0.0)
    zone = SimpleNamespace(views=np.round(views * 255)[None].astype(np.uint8), yaw_rad=np.zeros(1))
    projector = GroundProjector(rig.cfg, ReprojectConfig())
    north_up = TurnedZone(zone, np.zeros(1), projector).query(0)
    assert north_up.std() > 10  # a textured image
    for angle, k in ((90.0, 1), (-90.0, 3)):
        turned = TurnedZone(zone, np.full(1, angle), projector).query(0).astype(np.int64)
        d = np.abs(turned - np.rot90(north_up, k))
        assert d.max() <= 1 and d.mean() <= 0.2, (angle, d.max(), d.mean())
    off = TurnedZone(zone, np.full(1, 30.0), projector).query(0).astype(np.int64)
    assert np.abs(off - north_up).mean() > 5  # any other angle is a different image


def test_exact_turns_are_recorded_and_named():
    record = exact_turn(None, 240.0, 86.0, "a map")
    assert record["rotation"] == "exact" and record["angle_deg"] == pytest.approx(154.0)
    assert record["seen_sun_azimuth_deg"] == pytest.approx(86.0)
    assert turn_name(record) == "154 deg" and turn_name({"quarter_turns": 2}) == "2 quarter turns"
    assert turn_name(None) is None
    with pytest.raises(InputError, match="orbital sun"):
        exact_turn(None, None, 86.0, "a map")


def test_exact_rotation_needs_sun_alignment():
    with pytest.raises(ConfigError, match="sun_align: true"):
        EvalConfig(sun_align_rotation="exact")
    with pytest.raises(ConfigError, match="sun_align_rotation"):
        EvalConfig(sun_align=True, sun_align_rotation="diagonal")
    assert EvalConfig(sun_align=True, sun_align_rotation="exact").sun_align_rotation == "exact"


@given(st.floats(-720, 720), st.floats(0, 360), st.floats(0, 360))
def test_heading_turns_lay_the_cameras_on_the_axes_and_bring_the_light_near(yaw_deg, light, model):
    yaw = np.array([math.radians(yaw_deg)])
    axis = camera_axis_turn_deg(yaw)[0]
    assert -45.0 <= axis < 45.0 and math.isclose(math.remainder(yaw_deg - axis, 90.0), 0.0, abs_tol=1e-6)
    turn = query_turns_deg(yaw, True, "quarter", light, model)[0]
    assert math.isclose(math.remainder(yaw_deg - turn, 90.0), 0.0, abs_tol=1e-6)  # cameras on the axes
    assert abs(math.remainder(light - turn - model, 360.0)) <= 45.0 + 1e-6  # light within 45 deg
    assert query_turns_deg(yaw, False, "none", None, None)[0] == 0.0


@given(st.floats(-720, 720), st.sampled_from([5.0, 10.0, 15.0, 30.0]), st.floats(0, 360), st.floats(0, 360))
def test_heading_bins_round_the_turn_to_the_nearest_multiple_of_the_step(yaw_deg, step, light, model):
    yaw = np.array([math.radians(yaw_deg)])
    binned = binned_axis_turn_deg(yaw, step)[0]
    assert math.isclose(math.remainder(binned, step), 0.0, abs_tol=1e-6) and -45.0 <= binned < 45.0
    assert binned in heading_bins_deg(step) and len(heading_bins_deg(step)) == round(90 / step)
    off = math.remainder(binned - camera_axis_turn_deg(yaw)[0], 90.0)
    assert abs(off) <= step / 2 + 1e-6  # the cameras within half a bin of the axes
    turn = query_turns_deg(yaw, True, "quarter", light, model, step)[0]
    assert math.isclose(math.remainder(turn - binned, 90.0), 0.0, abs_tol=1e-6)  # the bin plus quarter turns
    assert binned_axis_turn_deg(yaw, 0.0)[0] == camera_axis_turn_deg(yaw)[0]


def test_a_heading_step_must_divide_90_deg():
    assert check_heading_step(0) == 0.0 and check_heading_step(15) == 15.0
    for bad in (7.0, -5.0, 120.0):
        with pytest.raises(InputError, match="divide 90"):
            check_heading_step(bad)
    with pytest.raises(ConfigError, match="heading_step_deg"):
        EvalConfig(heading_align=True, heading_step_deg=7.0)
    with pytest.raises(ConfigError, match="heading_align"):
        EvalConfig(heading_step_deg=5.0)
    assert EvalConfig(heading_align=True, heading_step_deg=5.0).heading_step_deg == 5.0


def test_heading_alignment_cannot_go_with_exact_turns():
    with pytest.raises(InputError, match="heading"):
        query_turns_deg(np.zeros(2), True, "exact", 90.0, 90.0)
    with pytest.raises(ConfigError, match="heading_align"):
        EvalConfig(sun_align=True, heading_align=True, sun_align_rotation="exact")


@pytest.fixture(scope="module")
def any_heading(tmp_path_factory) -> Path:
    """A real dataset of 6 test locations, each rover at its own heading, on an 80 m zone."""
    from test_data_generate import SMALL, TINY

    from planet_nn.config import load_config
    from planet_nn.data.config import DataConfig
    from planet_nn.data.generate import generate

    root = tmp_path_factory.mktemp("any_heading")
    generate(
        load_config(DataConfig, TINY, [*SMALL, "zones={test: 6}", "random_yaw=true"]), root, progress=False
    )
    return root


def test_heading_alignment_scores_each_query_against_windows_turned_as_it_is(any_heading, tmp_path):
    """A sets evaluation of a real dataset whose rovers face anywhere (a random v0 model): each
    query is turned onto the axes, scored against windows turned as it is, and table 1 is
    followed by the slice of the queries by how far their cameras lie off the axes."""
    import torch
    import yaml

    from planet_nn.data.shards import load_zone
    from planet_nn.evaluation_sets import EvalSetConfig, EvalSetsConfig, evaluate_sets
    from planet_nn.models.config import preset
    from planet_nn.models.registry import build_model
    from planet_nn.search.grid import model_inputs

    torch.manual_seed(0)
    model = build_model(preset("v0_tiny")).eval()
    base = {
        "methods": ["model", "ncc"],
        "figures": False,
        "grid": {"window_m": 50.0, "step_m": 5.0},
        "sun_align": True,
        "heading_align": True,
        "model_sun_azimuth_deg": 90.0,
        "refine_top": 2,
    }
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    cfg = EvalSetsConfig(
        base=str(tmp_path / "base.yaml"),
        out=str(tmp_path / "out"),
        num_queries=6,
        sets=[EvalSetConfig("any", str(any_heading), "test")],
        heading_bins_deg=[0.0, 22.5, 45.0],
    )
    pooled = evaluate_sets(cfg, scorer=model, progress=False)["sets"]["any"]
    member = tmp_path / "out" / "any" / any_heading.name
    res = json.loads((member / "results.json").read_text())
    region = res["regions"]["zone"]
    headings, turns = np.array(region["query_heading_deg"]), np.array(region["query_turn_deg"])
    assert len(set(np.round(headings, 3))) == len(headings) > 1  # every rover its own heading
    assert np.allclose(np.remainder(headings - turns + 45.0, 90.0), 45.0)  # cameras on the axes
    assert res["sun_align"]["rotation"] == "heading" and region["refine"]["top_k"] == 2
    assert res["heading_align"]["turn_range_deg"] == [turns.min(), turns.max()]
    # the slice by how far each rover's cameras lie off the axes
    off = np.abs(np.remainder(headings + 45.0, 90.0) - 45.0)
    rows = pooled["heading_slice"]
    assert [r["n_queries"] for r in rows] == [int((off < 22.5).sum()), int((off >= 22.5).sum())]
    assert "cameras off the image axes" in (tmp_path / "out" / "table.md").read_text()
    # the first query's coarse scores, by hand: its views reprojected turned, windows turned alike
    zone = load_zone(any_heading, "test")
    q = int(np.flatnonzero(zone.index == region["query_ids"][0])[0])
    turned = TurnedZone(zone, np.full(len(zone), turns[0]), dataset_projector(any_heading))
    grid = make_grid(zone.orbital_geo, 50.0, 5.0, tuple(region["bounds_m"]))
    windows = turned.windows(grid, 64, turns[0])(np.arange(len(grid)))
    with torch.inference_mode():
        f_q = model.encode_query(torch.from_numpy(model_inputs(turned.query(q)[None], (64, 64))))
        by_hand = model.score_projected(f_q, model.project_map(model.encode_map(torch.from_numpy(windows))))
    by_hand = by_hand.numpy()
    with np.load(member / "scores_zone.npz") as z:
        stored = z["scores_model"][0]
    rest = np.argsort(-by_hand)[2:]  # the refinement re-scored the top 2 cells
    np.testing.assert_allclose(stored[rest], by_hand[rest], rtol=1e-5, atol=1e-5)
