"""Sliding-window search: top N, NMS, score map, bad queries."""

import numpy as np
import pytest
import torch

from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import InputError
from planet_nn.search.baselines import ClassicalScorer
from planet_nn.search.grid import make_grid
from planet_nn.search.ranking import rank, select_top, top_order
from planet_nn.search.sliding import score_all, score_map_image, sliding_search
from planet_nn.search.torch_index import build_index, orbital_candidates, to_model_input


@pytest.fixture(scope="module")
def ncc_index():
    rng = np.random.default_rng(3)
    image = (rng.random((120, 120)) * 255).astype(np.uint8)
    geo = MapGeo(x_min_m=0.0, y_max_m=120.0, res_m=1.0, width_px=120, height_px=120)
    grid = make_grid(geo, 40.0, 4.0)  # 21 x 21
    scorer = ClassicalScorer("ncc")
    meta = {"grid": grid.params()}
    index = build_index(scorer, orbital_candidates(image, grid, 40), grid.xy_m, "fp", meta, progress=False)
    return scorer, image, geo, grid, index


def test_exact_crop_found_first_and_score_map_orientation(ncc_index):
    scorer, image, geo, grid, index = ncc_index
    k = 5 * 21 + 13  # row 5 (south of the top), column 13
    query = to_model_input(geo.crop(image, *grid.xy_m[k], 40.0)[None], 40)
    r = sliding_search(scorer, query, index, top_n=10)
    assert r.indices[0] == k and r.top()[:2] == tuple(grid.xy_m[k])
    assert r.scores[0] == pytest.approx(1.0, abs=1e-5)
    smap = r.score_map()
    assert np.unravel_index(np.argmax(smap), smap.shape) == (5, 13)
    img = score_map_image(smap)
    assert img.shape == (21, 21, 3) and img.dtype == np.uint8 and img.max() > img.min()


def test_nms_returns_distinct_places(ncc_index):
    scorer, image, geo, grid, index = ncc_index
    query = to_model_input(geo.crop(image, 60.0, 60.0, 40.0)[None], 40)
    plain = sliding_search(scorer, query, index, top_n=8)
    nms = sliding_search(scorer, query, index, top_n=8, nms_radius_m=15.0)
    assert len(nms.indices) == 8 and nms.indices[0] == plain.indices[0]
    d = np.hypot(*(nms.xy_m[:, None] - nms.xy_m[None]).transpose(2, 0, 1))
    assert d[~np.eye(8, dtype=bool)].min() >= 15.0
    assert np.all(np.diff(nms.scores) <= 0)
    plain_d = np.hypot(*(plain.xy_m[:, None] - plain.xy_m[None]).transpose(2, 0, 1))
    assert plain_d[~np.eye(8, dtype=bool)].min() < 15.0  # without NMS neighbours crowd the top


def test_chunking_does_not_change_scores(ncc_index):
    scorer, image, geo, grid, index = ncc_index
    fq = scorer.encode_query(to_model_input(geo.crop(image, 50.0, 70.0, 40.0)[None], 40))
    a = score_all(scorer, fq, torch.from_numpy(index.proj), chunk_rows=7)
    b = score_all(scorer, fq, torch.from_numpy(index.proj), chunk_rows=4096)
    assert torch.allclose(a, b)
    assert select_top(np.array([3, 1, 2]), grid.xy_m, 2).tolist() == [3, 1]


@pytest.mark.parametrize("shape", [(1, 1, 39, 40), (1, 3, 40, 40), (2, 1, 40, 40), (40, 40)])
def test_query_of_wrong_size(ncc_index, shape):
    scorer, _, _, _, index = ncc_index
    with pytest.raises(InputError, match="query has shape"):
        sliding_search(scorer, torch.zeros(shape), index)


def test_nan_query_refused(ncc_index):
    scorer, _, _, _, index = ncc_index
    with pytest.raises(InputError, match="NaN"):
        sliding_search(scorer, torch.full((1, 1, 40, 40), float("nan")), index)


def test_top_order_equals_full_ranking_with_ties():
    rng = np.random.default_rng(0)
    scores = rng.integers(0, 20, 500).astype(np.float32)  # many exact ties
    for k in (1, 7, 100, 499, 500, 900):
        assert np.array_equal(top_order(scores, k), rank(scores)[:k])
