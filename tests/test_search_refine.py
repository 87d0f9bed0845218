"""Sub-cell refinement: the cells' fine windows, the re-ranking of the top K, and the
evaluation that runs it (a tiny MatchNet on an in-memory zone)."""

import numpy as np
import pytest
from test_search_evaluate import config, make_zone, model  # noqa: F401 - model is a fixture

from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import InputError
from planet_nn.evaluation import evaluate
from planet_nn.search.grid import make_grid
from planet_nn.search.ranking import rank
from planet_nn.search.refine import cell_members, refine_top

GEO = MapGeo(x_min_m=0.0, y_max_m=200.0, res_m=0.5, width_px=400, height_px=400)


@pytest.mark.parametrize("divisions", [3, 5])
@pytest.mark.parametrize("region", [(10.0, 20.0, 150.0, 170.0), (0.0, 0.0, 200.0, 200.0)])
def test_a_cell_holds_every_fine_centre_within_half_a_step_its_own_centre_in_the_middle(divisions, region):
    coarse = make_grid(GEO, 50.0, 5.0, region)
    fine = make_grid(GEO, 50.0, 5.0 / divisions, coarse.region)
    members = cell_members(coarse.shape, fine.shape, divisions)
    assert members.shape == (len(coarse), divisions**2)
    cheb = np.abs(coarse.xy_m[:, None, :] - fine.xy_m[None, :, :]).max(-1)
    for i in range(len(coarse)):
        assert set(members[i][members[i] >= 0]) == set(np.flatnonzero(cheb[i] <= 2.5 + 1e-6))
    np.testing.assert_allclose(fine.xy_m[members[:, divisions**2 // 2]], coarse.xy_m, atol=1e-9)
    assert (members == -1).any()  # the edge cells reach past the windows' extent


def test_cell_members_refuse_an_even_division_and_a_fine_grid_that_does_not_hold_the_coarse():
    with pytest.raises(InputError, match="odd"):
        cell_members((4, 4), (16, 16), 4)
    with pytest.raises(InputError, match="does not hold"):
        cell_members((4, 4), (9, 10), 3)


def test_refinement_reranks_only_the_top_k_by_their_cells_best_and_never_lowers_a_cell():
    rng = np.random.default_rng(3)
    coarse = make_grid(GEO, 50.0, 5.0, (0.0, 0.0, 120.0, 120.0))
    fine = make_grid(GEO, 50.0, 5.0 / 3, coarse.region)
    members = cell_members(coarse.shape, fine.shape, 3)
    scores = rng.normal(size=len(coarse)).astype(np.float32)
    fine_scores = rng.normal(size=len(fine)).astype(np.float32)
    asked = []

    def fine_scores_of(ids):
        asked.append(ids)
        return fine_scores[ids]

    refined, best_fine = refine_top(scores, members, fine_scores_of, top_k=6)
    top = rank(scores)[:6]
    rest = np.setdiff1d(np.arange(len(coarse)), top)
    np.testing.assert_array_equal(refined[rest], scores[rest])
    np.testing.assert_array_equal(best_fine[rest], members[rest, 4])
    for i in top:  # the best of the cell's fine windows, its own centre counted as ranked
        cell = members[i][members[i] >= 0]
        assert refined[i] == max(scores[i], fine_scores[np.setdiff1d(cell, members[i, 4])].max())
        assert refined[i] == scores[i] or fine_scores[best_fine[i]] == refined[i]
    assert refined[top].min() >= scores[rest].max()  # the top K stay on top
    assert len(asked) == 1 and len(asked[0]) <= 6 * 9  # one call, only the top cells' windows
    with pytest.raises(InputError, match="at least 1"):
        refine_top(scores, members, fine_scores_of, top_k=0)


def test_refined_evaluation_changes_only_the_top_k_and_reuses_its_fine_index(tmp_path, model, texture):  # noqa: F811
    """``refine_top: 20``: every query's scores equal the plain run's but for its top 20, raised
    to the best of their cells' fine windows; the fine index is cached; results say so."""
    one_region = {"regions": [{"name": "zone", "size_m": None, "num_queries": 5}], "methods": ["model"]}
    zone = make_zone(texture)
    plain = evaluate(config(tmp_path / "plain", **one_region), scorer=model, zone=zone, progress=False)
    cfg = config(tmp_path / "refined", **one_region, refine_top=20)
    refined = evaluate(cfg, scorer=model, zone=zone, progress=False)
    a = np.load(tmp_path / "plain" / "eval" / "scores_zone.npz")["scores_model"]
    b = np.load(tmp_path / "refined" / "eval" / "scores_zone.npz")["scores_model"]
    for qa, qb in zip(a, b, strict=True):
        top = rank(qa)[:20]
        rest = np.setdiff1d(np.arange(len(qa)), top)
        np.testing.assert_array_equal(qb[rest], qa[rest])
        assert (qb[top] >= qa[top]).all()
    assert (b != a).any()  # some cell's fine window beat its centre
    record = refined["regions"]["zone"]["refine"]
    assert (record["top_k"], record["divisions"]) == (20, 3)
    assert record["fine_step_m"] == pytest.approx(10 / 3) and record["fine_candidates"] == 31 * 31
    assert "refine" not in plain["regions"]["zone"]
    fine_index = tmp_path / "refined" / "eval" / "index" / "zone_model_fine.npz"
    assert fine_index.is_file()
    stamp = fine_index.stat().st_mtime_ns
    again = evaluate(cfg, scorer=model, zone=zone, progress=False)
    assert fine_index.stat().st_mtime_ns == stamp
    xy = np.asarray(again["regions"]["zone"]["per_query"]["model"]["top1_refined_xy_m"])
    top1 = np.asarray(again["regions"]["zone"]["per_query"]["model"]["top1_xy_m"])
    assert xy.shape == (5, 2) and (np.abs(xy - top1).max(axis=1) <= 5.0 + 1e-6).all()  # inside its cell


@pytest.mark.parametrize("bad", [{"refine_top": -1}, {"refine_divisions": 4}, {"refine_divisions": 1}])
def test_the_evaluation_config_refuses_a_negative_top_k_and_an_even_or_single_division(bad):
    from planet_nn.config import from_dict
    from planet_nn.errors import ConfigError
    from planet_nn.search.config import EvalConfig

    with pytest.raises(ConfigError, match="refine_"):
        from_dict(EvalConfig, bad)


def test_refinement_scores_with_the_query_the_coarse_pass_encoded(tmp_path, model, texture, monkeypatch):  # noqa: F811
    """Each query is encoded once, refined or not: the fine windows reuse its features."""
    one_region = {"regions": [{"name": "zone", "size_m": None, "num_queries": 5}], "methods": ["model"]}
    encoded = []
    real = model.encode_query
    monkeypatch.setattr(model, "encode_query", lambda q: encoded.append(len(q)) or real(q))
    cfg = config(tmp_path, **one_region, refine_top=3)
    evaluate(cfg, scorer=model, zone=make_zone(texture), progress=False)
    assert encoded == [1] * 5
