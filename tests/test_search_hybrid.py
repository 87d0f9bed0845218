"""Hybrid search (v1) on a tiny twin-like world, with the classical NCC + phase-correlation scorer.

The renderer is the orthographic top-down view of a Raster whose albedo is a seeded
multi-octave texture with its shading baked in (what a twin world is made of); it is
called inside the search loop exactly as the twin-world renderer would be.
"""

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.raster import Raster
from planet_nn.errors import InputError
from planet_nn.search.baselines import ClassicalScorer, NCCOffsetScorer
from planet_nn.search.config import HybridConfig
from planet_nn.search.hybrid import _Evaluator, hybrid_search, refine, topdown_renderer, uniform_candidates
from planet_nn.search.torch_index import build_index

RADIUS_M = 1.0  # the stated convergence radius
TRUTH = np.array([101.3, 88.7])  # off every grid


@pytest.fixture(scope="module")
def world():
    g = torch.Generator().manual_seed(11)
    n = 400
    tex = torch.zeros(1, 1, n, n)
    for s in (5, 20, 80, 200):
        tex += F.interpolate(torch.rand(1, 1, s, s, generator=g), size=(n, n), mode="bicubic") / s**0.3
    tex = ((tex - tex.min()) / (tex.max() - tex.min()))[0, 0]
    geo = MapGeo(x_min_m=0.0, y_max_m=200.0, res_m=0.5, width_px=n, height_px=n)
    raster = Raster(height_m=torch.zeros(n, n), albedo=tex, geo=geo, shading_baked=True)
    render = topdown_renderer(raster, window_m=50.0, size_px=100)
    scorer = NCCOffsetScorer(res_m=0.5, image_hw=(100, 100))
    query = render(TRUTH[None])
    return render, scorer, query


def test_renderer_is_north_up():
    geo = MapGeo(x_min_m=0.0, y_max_m=10.0, res_m=1.0, width_px=10, height_px=10)
    albedo = torch.arange(100, dtype=torch.float32).reshape(10, 10)
    r = Raster(height_m=torch.zeros(10, 10), albedo=albedo, geo=geo)
    img = topdown_renderer(r, 4.0, 4)(np.array([[5.0, 5.0]]))[0, 0]
    assert img[0, 0] == albedo[3, 3] and img[-1, -1] == albedo[6, 6]  # row 0 = north, col 0 = west


@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.6, -0.8), (-0.8, 0.6)])
def test_proximity_search_converges_from_20_m_off(world, direction):
    render, scorer, query = world
    start = TRUTH + 20.0 * np.array(direction)
    ev = _Evaluator(scorer, scorer.encode_query(query), render, tuple(query.shape[1:]))
    s0, o0 = ev.at(start[None])
    track = refine(ev, start, s0[0], o0[0], HybridConfig())
    assert np.hypot(*(track.estimate_xy_m - TRUTH)) < RADIUS_M
    assert track.path_scores[-1] > track.path_scores[0] + 0.3  # it climbed to the match
    assert (
        np.all(np.diff(track.path_scores) > 0) and len(track.path_xy_m) <= HybridConfig().max_iterations + 1
    )


def test_hybrid_search_over_a_region(world):
    render, scorer, query = world
    cfg = HybridConfig(density_step_m=15.0, top_n=3)
    result = hybrid_search(scorer, query, render, cfg, region=(25.0, 25.0, 175.0, 175.0))
    assert np.hypot(*(result.xy_m - TRUTH)) < RADIUS_M
    assert result.spread_m < 2.0 and result.score > 0.9
    first_pass = len(uniform_candidates((25.0, 25.0, 175.0, 175.0), 15.0))
    assert result.n_rendered > first_pass  # the renderer ran inside the loop
    assert len(result.tracks) == 3 and result.tracks[0].score >= result.tracks[-1].score


def test_hybrid_first_pass_from_a_prerendered_index(world):
    render, scorer, query = world
    xy = uniform_candidates((25.0, 25.0, 175.0, 175.0), 15.0)
    index = build_index(scorer, lambda idx: render(xy[idx]), xy, "fp", progress=False)
    result = hybrid_search(scorer, query, render, HybridConfig(top_n=2), index=index)
    assert np.hypot(*(result.xy_m - TRUTH)) < RADIUS_M
    assert result.n_scored >= len(xy) and result.n_rendered < len(xy)  # only the proximity renders


def test_hybrid_bad_input(world):
    render, scorer, query = world
    with pytest.raises(InputError, match="offset"):
        hybrid_search(ClassicalScorer("ncc"), query, render, region=(25.0, 25.0, 175.0, 175.0))
    with pytest.raises(InputError, match="either"):
        hybrid_search(scorer, query, render)
    with pytest.raises(InputError, match="empty"):
        hybrid_search(scorer, query, render, region=(50.0, 50.0, 50.0, 90.0))


def test_refined_starts_are_distinct_places_with_start_nms(world):
    render, scorer, query = world
    xy = uniform_candidates((25.0, 25.0, 175.0, 175.0), 5.0)  # dense: the best few are neighbours
    index = build_index(scorer, lambda idx: render(xy[idx]), xy, "fp", progress=False)
    cfg = HybridConfig(top_n=3, max_iterations=1)
    plain = hybrid_search(scorer, query, render, cfg, index=index)
    apart = hybrid_search(
        scorer, query, render, HybridConfig(top_n=3, max_iterations=1, start_nms_m=20.0), index=index
    )
    starts = [np.array([t.path_xy_m[0] for t in r.tracks]) for r in (plain, apart)]
    gaps = [min(np.hypot(*(a - b)) for i, a in enumerate(s) for b in s[i + 1 :]) for s in starts]
    assert gaps[0] < 20.0 <= gaps[1]  # neighbours without NMS, distinct places with it
    assert np.hypot(*(apart.xy_m - TRUTH)) < RADIUS_M  # the best start still finds the truth
