"""Twin views anywhere (``TwinViewRenderer``) and the v1 offset renders built from them."""

from __future__ import annotations

import numpy as np
import pytest

from planet_nn.data.pairs import KIND_FAR, KIND_RENDERED, PairConfig, sample_pairs
from planet_nn.data.twin_offsets import (
    TwinOffsetConfig,
    cache_path,
    draw_offsets,
    ensure_twin_offsets,
)

HW = (36, 64)  # the 64 x 36 px views of the small dataset below, halved again


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A real generated dataset: 4 locations of the val zone, 2 per shard, 64 px squares."""
    from test_data_generate import _cfg

    from planet_nn.data.generate import generate
    from planet_nn.data.shards import load_zone

    out = tmp_path_factory.mktemp("twin")
    generate(_cfg("zones={val: 4}"), out, progress=False)
    return out, load_zone(out, "val")


def test_renderer_reproduces_the_stored_twin_views(small):
    from planet_nn.data.twin_views import TwinViewRenderer

    root, zone = small
    views = TwinViewRenderer(root, "val").render(zone.xy_m, zone.yaw_rad)
    assert views.dtype == np.uint8 and views.shape == zone.twin_views.shape
    assert np.array_equal(views, zone.twin_views)


def test_offsets_are_drawn_as_configured():
    cfg = TwinOffsetConfig(
        positives=50, hard=50, sigma_m=3.0, max_positive_m=4.0, hard_min_m=10, hard_max_m=30
    )
    off = draw_offsets(cfg, 7)
    r = np.hypot(off[:, 0], off[:, 1])
    assert off.shape == (100, 2)
    assert (r[:50] < 4.0).all() and r[:50].std() > 0.5
    assert ((r[50:] >= 10) & (r[50:] <= 30)).all()
    assert np.array_equal(off, draw_offsets(cfg, 7)) and not np.array_equal(off, draw_offsets(cfg, 8))


def test_offset_renders_are_cached_and_resume(small):
    root, zone = small
    cfg = TwinOffsetConfig(positives=2, hard=1, part_size=2)
    got = ensure_twin_offsets(root, zone, cfg, HW, progress=False)
    assert got.views.shape == (4, 3, 4, *HW) and got.offset_m.shape == (4, 3, 2)
    assert np.array_equal(got.index, zone.index)
    # an offset render differs from the render at the rover's own place
    own = ensure_twin_offsets(
        root, zone, TwinOffsetConfig(positives=1, hard=0, sigma_m=1e-3), HW, progress=False
    )
    assert np.abs(got.views[:, 2].astype(int) - own.views[:, 0]).mean() > 1.0

    # an interrupted build (only its first part on disk) finishes with the same arrays
    path = cache_path(root, "val", cfg, HW)
    first = path.with_name(f"{path.stem}.parts") / "part_00000.npy"  # 2 locations x 3 renders
    first.parent.mkdir()
    np.save(first, got.views[:2].reshape(6, 4, *HW))
    path.unlink()
    again = ensure_twin_offsets(root, zone, cfg, HW, progress=False)
    assert np.array_equal(again.views, got.views) and np.array_equal(again.offset_m, got.offset_m)
    assert not first.exists()


def test_rendered_pairs_label_by_distance(small):
    root, zone = small
    zone.twin_offsets = ensure_twin_offsets(
        root, zone, TwinOffsetConfig(positives=2, hard=1), HW, progress=False
    )
    try:
        cfg = PairConfig(pairs_per_location=50, v1_far_fraction=0.2, v1_far_min_m=0.0, match_radius_m=5.0)
        t = sample_pairs(zone, "v1", cfg, seed=0, epoch=0)
    finally:
        zone.twin_offsets = None
    dist = np.hypot(t.offset_m[:, 0], t.offset_m[:, 1])
    assert np.array_equal(t.label, (dist < 5.0).astype(int))
    rendered = t.kind == KIND_RENDERED
    assert rendered.any() and (t.kind == KIND_FAR).any()
    assert (t.cand_k[rendered] >= 0).all() and (t.cand_k[~rendered] == -1).all()
    assert set(np.unique(t.label[rendered])) == {0, 1}  # matches and 10-30 m near misses
