"""Classical baselines: OpenCV route vs scorer API, NCC finds an exact crop at rank 1."""

import numpy as np
import pytest
import torch

from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import InputError
from planet_nn.search.baselines import ClassicalScorer, NCCOffsetScorer, opencv_scores
from planet_nn.search.grid import crop_windows, make_grid
from planet_nn.search.torch_index import to_model_input


@pytest.fixture(scope="module")
def scene():
    rng = np.random.default_rng(7)
    image = (rng.random((160, 160)) * 255).astype(np.uint8)
    geo = MapGeo(x_min_m=0.0, y_max_m=80.0, res_m=0.5, width_px=160, height_px=160)
    return image, geo, make_grid(geo, 25.0, 2.5)  # 23 x 23, windows of 50 px


@pytest.mark.parametrize("route", ["window", "map"])
def test_ncc_finds_exact_orbital_crop_at_rank_1(scene, route):
    image, geo, grid = scene
    k = 200
    query = geo.crop(image, *grid.xy_m[k], 25.0)
    scores = opencv_scores("ncc", query, image, grid, ncc_route=route)
    assert int(np.argmax(scores)) == k and scores[k] == pytest.approx(1.0, abs=1e-4)
    assert (scores[np.arange(len(grid)) != k] < 0.9).all()


def test_ncc_routes_agree(scene):
    image, geo, grid = scene
    query = geo.crop(image, 40.0, 40.0, 25.0)
    a = opencv_scores("ncc", query, image, grid, ncc_route="window")
    b = opencv_scores("ncc", query, image, grid, ncc_route="map")
    np.testing.assert_allclose(a, b, atol=1e-4)


@pytest.mark.parametrize("kind", ["sad", "ssd", "ncc"])
def test_opencv_route_equals_scorer_api(scene, kind):
    image, geo, grid = scene
    query = geo.crop(image, 33.0, 47.0, 25.0)
    fast = opencv_scores(kind, query, image, grid)
    scorer = ClassicalScorer(kind)
    windows = crop_windows(image, grid, np.arange(len(grid)))
    cand = torch.from_numpy(windows.astype(np.float32))[:, None]
    q = torch.from_numpy(query.astype(np.float32))[None, None]
    api = scorer.score_projected(scorer.encode_query(q), scorer.project_map(scorer.encode_map(cand))).numpy()
    np.testing.assert_allclose(fast, api, rtol=1e-5, atol=1e-4)
    assert (fast <= (1.0001 if kind == "ncc" else 0.0)).all()  # higher is better: distances negated


def test_sad_ssd_rank_exact_crop_first(scene):
    image, geo, grid = scene
    query = geo.crop(image, *grid.xy_m[77], 25.0)
    for kind in ("sad", "ssd"):
        s = opencv_scores(kind, query, image, grid)
        assert int(np.argmax(s)) == 77 and s[77] == 0.0


def test_random_is_seeded(scene):
    image, geo, grid = scene
    q = geo.crop(image, 40.0, 40.0, 25.0)
    a, b = opencv_scores("random", q, image, grid, seed=3), opencv_scores("random", q, image, grid, seed=3)
    assert np.array_equal(a, b) and not np.array_equal(a, opencv_scores("random", q, image, grid, seed=4))
    s1 = ClassicalScorer("random", seed=5).score_projected(torch.zeros(1, 4), torch.zeros(10, 4))
    s2 = ClassicalScorer("random", seed=5).score_projected(torch.zeros(1, 4), torch.zeros(10, 4))
    assert torch.equal(s1, s2)


def test_unknown_baseline_and_wrong_query():
    with pytest.raises(InputError, match="unknown baseline"):
        ClassicalScorer("mse")
    geo = MapGeo(x_min_m=0.0, y_max_m=60.0, res_m=1.0, width_px=60, height_px=60)
    grid = make_grid(geo, 50.0, 5.0)
    with pytest.raises(InputError, match="grey"):
        opencv_scores("sad", np.zeros((50, 50, 3), np.uint8), np.zeros((60, 60), np.uint8), grid)


def test_phase_correlation_offset_points_to_the_query():
    rng = np.random.default_rng(0)
    image = torch.from_numpy(rng.random((200, 200)).astype(np.float32))
    image = torch.nn.functional.avg_pool2d(image[None, None], 3, 1, 1)[0, 0].numpy()
    geo = MapGeo(x_min_m=0.0, y_max_m=100.0, res_m=0.5, width_px=200, height_px=200)
    scorer = NCCOffsetScorer(0.5, (80, 80))
    q = to_model_input(geo.crop(image, 50.0, 50.0, 40.0)[None], 80)
    cand_xy = np.array([[55.0, 50.0], [50.0, 44.0], [46.5, 53.0]])
    cands = to_model_input(np.stack([geo.crop(image, x, y, 40.0) for x, y in cand_xy]), 80)
    off = scorer.offset_projected(
        scorer.encode_query(q), scorer.project_map(scorer.encode_map(cands))
    ).numpy()
    np.testing.assert_allclose(off, np.array([50.0, 50.0]) - cand_xy, atol=0.3)
