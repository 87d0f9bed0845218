"""The evaluation protocol end to end on an in-memory zone (a tiny MatchNet and every baseline)."""

import json

import cv2
import numpy as np
import pytest
import torch

from planet_nn.base.image_turn import rotated
from planet_nn.base.mapgeo import MapGeo
from planet_nn.config import from_dict
from planet_nn.data.zone_arrays import ZoneArrays
from planet_nn.errors import DataError, InputError
from planet_nn.evaluation import evaluate, region_bounds
from planet_nn.models.config import preset
from planet_nn.models.registry import build_model
from planet_nn.search.config import EvalConfig
from planet_nn.search.grid import select_queries


def make_zone(texture, n_loc: int = 8, side_px: int = 64) -> ZoneArrays:
    """A 150 m zone inside a 250 m map (50 m margin) at 1 m/px; queries = noisy true crops."""
    geo = MapGeo(x_min_m=0.0, y_max_m=250.0, res_m=1.0, width_px=250, height_px=250)
    image = texture(250, 0)
    rng = np.random.default_rng(1)
    xy = rng.uniform(75.0, 175.0, size=(n_loc, 2))
    crops = [cv2.resize(geo.crop(image, x, y, 50.0), (side_px, side_px)) for x, y in xy]
    orbital = np.stack(crops)
    topdown = np.clip(orbital + rng.normal(0.0, 4.0, orbital.shape), 0, 255).astype(np.uint8)
    z = np.zeros((n_loc, 4, 8, 8), np.uint8)
    return ZoneArrays(
        zone="test",
        index=np.arange(100, 100 + n_loc),
        xy_m=xy,
        z_m=np.zeros(n_loc),
        yaw_rad=np.zeros(n_loc),
        views=z,
        topdown=topdown,
        orbital=orbital,
        twin_views=z,
        orbital_map=image,
        orbital_geo=geo,
        square_m=50.0,
    )


def config(tmp_path, **extra) -> EvalConfig:
    d = {
        "out": str(tmp_path / "eval"),
        "zone_margin_m": 50.0,
        "regions": [
            {"name": "sub", "size_m": 100.0, "num_queries": 4},
            {"name": "zone", "size_m": None, "num_queries": 6},
        ],
        "grid": {"window_m": 50.0, "step_m": 10.0},
        "overlay_queries": 1,
        "figures": False,  # drawn in test_evaluate_writes_results_and_figures only
        **extra,
    }
    return from_dict(EvalConfig, d)


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return build_model(preset("v0_tiny")).eval()


def test_evaluate_writes_results_and_figures(tmp_path, model, capsys, texture):
    cfg = config(tmp_path, figures=True)
    res = evaluate(cfg, scorer=model, zone=make_zone(texture), progress=False)
    out = tmp_path / "eval"
    for name in (
        "config.yaml",
        "results.json",
        "best_n.png",
        "overlay_sub.png",
        "heatmap_zone.png",
        "top1_zone.png",
    ):
        assert (out / name).stat().st_size > 0, name
    saved = json.loads((out / "results.json").read_text())
    assert saved["regions"]["sub"]["n_candidates"] == 36 and saved["regions"]["zone"]["n_candidates"] == 121
    for region in ("sub", "zone"):
        methods = saved["regions"][region]["methods"]
        assert sorted(methods) == ["model", "ncc", "random", "sad", "ssd"]
        for name in ("sad", "ssd", "ncc"):  # the queries are noisy true crops: classical methods nail them
            assert methods[name]["recall@1_10m"] == 1.0 and methods[name]["top1_error_median_m"] < 7.1
        # the top-1 positions the figures draw agree with the top-1 errors
        r = saved["regions"][region]
        pq = r["per_query"]["ncc"]
        err = np.hypot(*(np.array(pq["top1_xy_m"]) - np.array(r["query_xy_m"])).T)
        np.testing.assert_allclose(err, pq["top1_error_m"], atol=1e-9)
        assert methods["model"]["seconds_per_query_mean"] > 0
    table = capsys.readouterr().out
    assert "BestN@5m" in table and "random" in table
    assert res["regions"]["zone"]["query_ids"] == saved["regions"]["zone"]["query_ids"]
    # Second run, figures off: the map indexes are reused, the numbers are the same, no PNG drawn.
    for png in out.glob("*.png"):
        png.unlink()
    again = evaluate(config(tmp_path, figures=False), scorer=model, zone=make_zone(texture), progress=False)
    assert "reused" in capsys.readouterr().out
    assert not list(out.glob("*.png")) and (out / "results.json").is_file()
    assert (
        again["regions"]["zone"]["methods"]["model"]["best_n_mean"]
        == saved["regions"]["zone"]["methods"]["model"]["best_n_mean"]
    )


def test_evaluate_refuses_stale_index_and_mismatched_inputs(tmp_path, model, texture):
    cfg = config(tmp_path, methods=["model"], regions=[{"name": "sub", "size_m": 100.0, "num_queries": 3}])
    evaluate(cfg, scorer=model, zone=make_zone(texture), progress=False)
    other = build_model(preset("v0_tiny")).eval()
    with pytest.raises(DataError, match="another model"):
        evaluate(cfg, scorer=other, zone=make_zone(texture), progress=False)
    with pytest.raises(InputError, match="cover"):
        zone = make_zone(texture)
        zone.square_m = 40.0
        evaluate(config(tmp_path, methods=["ncc"]), zone=zone, progress=False)
    with pytest.raises(InputError, match="does not fit"):
        region_bounds((0.0, 0.0, 100.0, 100.0), 300.0)
    with pytest.raises(DataError, match="no location.s 50 m window"):
        select_queries(np.array([[10.0, 10.0]]), (0.0, 0.0, 100.0, 100.0), 50.0, 5, 0)


class _SecondLook:
    """The model shown only the north-south mirror of every image: the mirror's second look."""

    def __init__(self, model):
        self.model = model

    def __getattr__(self, name):
        return getattr(self.model, name)

    def fingerprint(self):
        return "second look"

    def encode_query(self, q):
        return self.model.encode_query(q.flip(-2))

    def encode_map(self, c):
        return self.model.encode_map(c.flip(-2))


def test_the_test_time_mirror_is_the_mean_of_two_looks_and_keeps_its_own_index(tmp_path, model, texture):
    """``mirror: true``: each score is the mean of the plain look and the mirrored one (the
    stored (Q, N) scores of two runs, one per look), the results name the mirror, and the
    plain run's map index is refused, never reused."""
    one_region = {"regions": [{"name": "zone", "size_m": None, "num_queries": 4}], "methods": ["model"]}
    zone = make_zone(texture)
    scores = tmp_path / "eval" / "scores_zone.npz"
    assert "mirror" not in evaluate(config(tmp_path, **one_region), scorer=model, zone=zone, progress=False)
    first = np.load(scores)["scores_model"]
    with pytest.raises(DataError, match="another model"):  # the plain run's index is not the mirror's
        evaluate(
            config(tmp_path, **one_region, mirror=True, model_sun_azimuth_deg=90.0), scorer=model, zone=zone
        )
    cfg = config(tmp_path / "mirror", **one_region, mirror=True, model_sun_azimuth_deg=90.0)
    assert evaluate(cfg, scorer=model, zone=zone, progress=False)["mirror"]["across_deg"] == 90.0
    mirrored = np.load(tmp_path / "mirror" / "eval" / "scores_zone.npz")["scores_model"]
    evaluate(config(tmp_path / "second", **one_region), scorer=_SecondLook(model), zone=zone, progress=False)
    second = np.load(tmp_path / "second" / "eval" / "scores_zone.npz")["scores_model"]
    np.testing.assert_allclose(mirrored, (first + second) / 2, rtol=1e-5, atol=1e-5)
    assert not np.allclose(first, second, atol=1e-4)


class _TurnedLook:
    """The model shown only every image turned by ``angle`` degrees: one rotation look."""

    def __init__(self, model, angle):
        self.model, self.angle = model, angle

    def __getattr__(self, name):
        return getattr(self.model, name)

    def fingerprint(self):
        return f"turned {self.angle}"

    def encode_query(self, q):
        return self.model.encode_query(rotated(q, self.angle))

    def encode_map(self, c):
        return self.model.encode_map(rotated(c, self.angle))


def test_rotation_looks_are_the_mean_of_the_turned_looks_and_are_recorded(tmp_path, model, texture):
    """``rotation_looks_deg: [10]``: each stored score is the mean of three runs, one per look
    (as it is, turned +10 and -10 deg); results.json and a sets table name the looks."""
    from planet_nn.evaluation_sets import format_tables

    one_region = {"regions": [{"name": "zone", "size_m": None, "num_queries": 4}], "methods": ["model"]}
    zone = make_zone(texture)
    res = evaluate(
        config(tmp_path / "looks", **one_region, rotation_looks_deg=[10.0]), scorer=model, zone=zone
    )
    assert res["rotation_looks"] == {"angles_deg": [10.0], "turns_deg": [0.0, 10.0, -10.0], "looks": 3}
    looked = np.load(tmp_path / "looks" / "eval" / "scores_zone.npz")["scores_model"]
    each = []
    for angle in (0.0, 10.0, -10.0):
        out = tmp_path / f"turned_{angle:g}"
        evaluate(config(out, **one_region), scorer=_TurnedLook(model, angle), zone=zone, progress=False)
        each.append(np.load(out / "eval" / "scores_zone.npz")["scores_model"])
    np.testing.assert_allclose(looked, np.mean(each, axis=0), rtol=1e-5, atol=1e-5)
    assert not np.allclose(each[0], each[1], atol=1e-4)
    table = format_tables({"sets": {}, "targets": {}, "rotation_looks": res["rotation_looks"]})
    assert "Rotation looks: each pair also scored turned +10, -10 deg, ranked by the mean" in table
