"""Pair samplers: the thesis's v0 pairing, hard negatives, v1 offsets; seeded and deterministic."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from planet_nn.data.datasets import synthetic_zone
from planet_nn.data.pairs import (
    KIND_EXACT,
    KIND_FAR,
    KIND_LOOKALIKE,
    KIND_NEAR,
    KIND_RANDOM,
    PairConfig,
    _small_map,
    _small_squares,
    nearest_locations,
    orbital_square,
    sample_pairs,
)
from planet_nn.errors import ConfigError


@pytest.fixture(scope="module")
def zone():
    return synthetic_zone("train", n_locations=200, square_px=64, seed=3)


def tables_equal(a, b) -> bool:
    return all(
        np.array_equal(getattr(a, f), getattr(b, f))
        for f in ("query", "label", "cand_row", "cand_xy_m", "kind")
    )


class TestV0:
    def test_thesis_pairing_half_exact_half_non_overlapping(self, zone):
        cfg = PairConfig(pairs_per_location=10)
        t = sample_pairs(zone, "v0", cfg, seed=0)
        assert len(t) == 2000
        assert abs(t.label.mean() - 0.5) < 0.05
        pos, neg = t.label == 1, t.label == 0
        assert np.all(t.kind[pos] == KIND_EXACT) and np.all(t.kind[neg] == KIND_RANDOM)
        # exact matches: the query's own square
        assert np.array_equal(t.cand_row[pos], t.query[pos])
        np.testing.assert_allclose(t.cand_xy_m[pos], zone.xy_m[t.query[pos]])
        np.testing.assert_allclose(t.offset_m[pos], 0.0)
        # negatives never overlap the query's square and lie inside the map
        cheb = np.abs(t.cand_xy_m[neg] - zone.xy_m[t.query[neg]]).max(axis=1)
        assert cheb.min() >= zone.square_m
        for x, y in t.cand_xy_m[neg][:50]:
            assert zone.orbital_geo.contains_window(x, y, zone.square_m)
        assert np.all(t.cand_row[neg] == -1)

    def test_same_seed_same_table_other_epoch_differs(self, zone):
        cfg = PairConfig(near_fraction=0.3, lookalike_fraction=0.3)
        a = sample_pairs(zone, "v0", cfg, seed=5, epoch=2)
        b = sample_pairs(zone, "v0", cfg, seed=5, epoch=2)
        c = sample_pairs(zone, "v0", cfg, seed=5, epoch=3)
        d = sample_pairs(zone, "v0", cfg, seed=6, epoch=2)
        assert tables_equal(a, b)
        assert not tables_equal(a, c) and not tables_equal(a, d)

    def test_near_negatives_close_but_not_overlapping(self, zone):
        cfg = PairConfig(positive_fraction=0.2, near_fraction=1.0, near_max_m=75.0, pairs_per_location=3)
        t = sample_pairs(zone, "v0", cfg, seed=1)
        near = t.kind == KIND_NEAR
        assert near.sum() > 300 and np.all(t.label[near] == 0)
        cheb = np.abs(t.cand_xy_m[near] - zone.xy_m[t.query[near]]).max(axis=1)
        assert cheb.min() >= zone.square_m and cheb.max() <= 75.0

    def test_lookalike_negatives_are_more_similar_than_random(self, zone):
        cfg = PairConfig(positive_fraction=0.0, lookalike_fraction=0.5, lookalike_candidates=16)
        t = sample_pairs(zone, "v0", cfg, seed=2)
        look, rand = t.kind == KIND_LOOKALIKE, t.kind == KIND_RANDOM
        assert look.sum() > 50 and rand.sum() > 50
        cheb = np.abs(t.cand_xy_m[look] - zone.xy_m[t.query[look]]).max(axis=1)
        assert cheb.min() >= zone.square_m
        small, res = _small_map(zone)

        def ncc(rows):
            ref = _small_squares(small, res, zone, zone.xy_m[t.query[rows]]).reshape(rows.sum(), -1)
            cand = _small_squares(small, res, zone, t.cand_xy_m[rows]).reshape(rows.sum(), -1)
            return (ref * cand).sum(axis=1)

        assert ncc(look).mean() > ncc(rand).mean() + 0.1

    def test_orbital_square_is_the_stored_crop(self, zone):
        i = 7
        x, y = zone.xy_m[i]
        assert np.array_equal(orbital_square(zone, x, y, 64), zone.orbital[i])
        assert orbital_square(zone, x, y, 32).shape == (32, 32)

    def test_positive_offset_moves_only_the_positives_within_the_half_cell(self, zone):
        cfg = PairConfig(pairs_per_location=10, near_fraction=0.3, lookalike_fraction=0.2)
        exact = sample_pairs(zone, "v0", cfg, seed=4, epoch=1)
        moved = sample_pairs(zone, "v0", dataclasses.replace(cfg, positive_offset_m=2.5), seed=4, epoch=1)
        pos = moved.label == 1
        assert np.array_equal(moved.label, exact.label) and np.array_equal(moved.kind, exact.kind)
        assert np.array_equal(moved.cand_xy_m[~pos], exact.cand_xy_m[~pos])  # negatives untouched
        shift = moved.cand_xy_m[pos] - zone.xy_m[moved.query[pos]]
        assert np.abs(shift).max() <= 2.5 and np.abs(shift).max() > 2.3  # U(-2.5, 2.5) per axis
        assert abs(shift.mean()) < 0.1 and 1.3 < shift.std() < 1.6  # uniform: std 2.5 / sqrt(3)
        np.testing.assert_allclose(moved.offset_m[pos], -shift, atol=1e-5)
        again = sample_pairs(zone, "v0", dataclasses.replace(cfg, positive_offset_m=2.5), seed=4, epoch=1)
        assert np.array_equal(again.cand_xy_m, moved.cand_xy_m)
        k = int(np.flatnonzero(pos)[np.abs(shift).max(axis=1).argmax()])  # the square moved most
        x, y = moved.cand_xy_m[k]
        assert not np.array_equal(orbital_square(zone, x, y, 64), zone.orbital[moved.query[k]])

    def test_positive_offset_errors(self, zone):
        with pytest.raises(ConfigError, match="positive_offset_m must be >= 0"):
            PairConfig(positive_offset_m=-1.0)
        with pytest.raises(ConfigError, match="positive_from_map"):
            PairConfig(positive_offset_m=2.5, positive_from_map=False)
        with pytest.raises(ConfigError, match="quarter"):
            sample_pairs(zone, "v0", PairConfig(positive_offset_m=zone.square_m / 4), seed=0)

    def test_bad_fractions_are_config_errors(self):
        with pytest.raises(ConfigError, match="positive_fraction"):
            PairConfig(positive_fraction=1.5)
        with pytest.raises(ConfigError, match="near_fraction"):
            PairConfig(near_fraction=0.7, lookalike_fraction=0.7)


class TestV1:
    def test_offsets_labels_and_nearest_candidates(self, zone):
        cfg = PairConfig(
            v1_offset_sigma_m=5.0,
            v1_far_fraction=0.2,
            v1_far_min_m=60.0,
            match_radius_m=5.0,
            pairs_per_location=5,
        )
        t = sample_pairs(zone, "v1", cfg, seed=0)
        rover = zone.xy_m[t.query]
        np.testing.assert_allclose(t.offset_m, rover - zone.xy_m[t.cand_row], atol=1e-4)
        dist = np.linalg.norm(t.offset_m, axis=1)
        assert np.array_equal(t.label, (dist < 5.0).astype(int))
        assert 0.1 < t.label.mean() < 0.9
        far = t.kind == KIND_FAR
        assert abs(far.mean() - 0.2) < 0.05
        # far candidates: nearest location to a point >= 60 m away, so well beyond the radius
        assert np.median(dist[far]) > 40 and np.all(t.label[far] == 0)
        # Gaussian candidates stay close
        assert np.median(dist[~far]) < 12

    def test_nearest_locations_matches_brute_force(self):
        rng = np.random.default_rng(0)
        xy = rng.uniform(0, 100, (300, 2))
        pts = rng.uniform(0, 100, (50, 2))
        got = nearest_locations(xy, pts, chunk=7)
        want = np.array([np.argmin(((xy - p) ** 2).sum(1)) for p in pts])
        assert np.array_equal(got, want)

    def test_deterministic(self, zone):
        cfg = PairConfig()
        assert tables_equal(sample_pairs(zone, "v1", cfg, 4, 1), sample_pairs(zone, "v1", cfg, 4, 1))
        assert not tables_equal(sample_pairs(zone, "v1", cfg, 4, 1), sample_pairs(zone, "v1", cfg, 4, 2))


def test_v1_warns_when_headings_differ(zone):
    turned = dataclasses.replace(zone, yaw_rad=np.linspace(0, 3, len(zone)))
    with pytest.warns(UserWarning, match="random_yaw=false"):
        sample_pairs(turned, "v1", PairConfig(), seed=0)
