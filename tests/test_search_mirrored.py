"""The mirror across the sun's line: checked against the real shading renderer, then the
test-time mirror on a real exported model (onnxruntime), inside the sun alignment, and in
training's paired augmentation."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from shading import crater_field, ncc, shaded

from planet_nn.base.sun_mirror import mirror, mirror_axis, mirrored_azimuth
from planet_nn.errors import InputError
from planet_nn.search.mirrored import MirroredScorer, mirrored_for_model
from planet_nn.search.sun_align import SunAlignedScorer, turn

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "models" / "v0_tiny"  # a real exported v0 model, trained under a sun from 90 deg


@pytest.mark.parametrize(("axis_deg", "light"), [(90.0, 90.0), (90.0, 60.0), (270.0, 250.0), (0.0, 20.0)])
def test_mirrored_shading_is_the_shading_of_the_mirrored_terrain(axis_deg, light):
    """mirror(render(T, a)) == render(mirror(T), mirrored a): the light the module says a mirror
    leaves is the one the renderer agrees with; the other mirror of the square does not."""
    height = crater_field()
    mirrored = mirror(shaded(height, light), axis_deg)
    right = shaded(mirror(height, axis_deg), mirrored_azimuth(light, axis_deg))
    assert ncc(mirrored, right) > 0.99
    other_axis = (axis_deg + 90.0) % 360.0  # the other flip sends the light to the far side
    wrong = shaded(mirror(height, other_axis), mirrored_azimuth(light, axis_deg))
    assert ncc(mirror(shaded(height, light), other_axis), wrong) < 0.5


def test_mirror_axes_and_refusals():
    x = np.arange(12.0).reshape(1, 3, 4)
    assert mirror_axis(90.0) == mirror_axis(270.0) == mirror_axis(-90.0) == -2
    assert mirror_axis(0.0) == mirror_axis(180.0) == mirror_axis(360.0) == -1
    np.testing.assert_array_equal(mirror(x, 90.0), x[:, ::-1, :])
    np.testing.assert_array_equal(mirror(mirror(x, 0.0), 0.0), x)
    assert torch.equal(mirror(torch.from_numpy(x), 90.0), torch.from_numpy(np.ascontiguousarray(x[:, ::-1])))
    assert mirrored_azimuth(60.0, 90.0) == 120.0 and mirrored_azimuth(20.0, 0.0) == 340.0
    with pytest.raises(InputError, match="lies 45.0 deg from the nearest line"):
        mirror_axis(45.0)
    with pytest.raises(InputError, match="finite"):
        mirror_axis(float("nan"))


@pytest.fixture(scope="module")
def shipped():
    from planet_nn.search.onnx_scorer import OnnxScorer

    return OnnxScorer(SHIPPED, threads=1)


def _images(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).random((n, 1, 64, 64), dtype=np.float32)


def test_mirrored_scores_are_the_mean_of_the_two_looks(shipped):
    scorer, record = mirrored_for_model(shipped)  # the card's training sun: 90 deg
    assert record == {"across_deg": 90.0, "model_sun_azimuth_deg": 90.0}
    q, c = _images(1, 0), _images(5, 1)
    got = scorer.score_projected(scorer.encode_query(q), scorer.project_map(scorer.encode_map(c)))
    plain = shipped.score_projected(shipped.encode_query(q), shipped.encode_map(c))
    q_m, c_m = q[..., ::-1, :], c[..., ::-1, :]  # rows flipped: north <-> south
    flipped = shipped.score_projected(shipped.encode_query(q_m), shipped.encode_map(c_m))
    assert got.shape == (5,) and got.dtype == np.float32
    np.testing.assert_allclose(got, (plain + flipped) / 2, rtol=1e-6, atol=1e-6)
    assert not np.allclose(got, plain, atol=1e-4)  # the mirror is a second look, not the same one
    assert scorer.query_dim == 2 * shipped.query_dim and scorer.projected_dim == 2 * shipped.projected_dim
    assert scorer.fingerprint() != shipped.fingerprint()  # never reuses an unmirrored map index
    # through the torch view the searches use: the same numbers
    from planet_nn.search.adapters import torch_api

    t = MirroredScorer(torch_api(shipped), 90.0)
    f_q, p = t.encode_query(torch.from_numpy(q)), t.project_map(t.encode_map(torch.from_numpy(c)))
    np.testing.assert_allclose(t.score_projected(f_q, p).numpy(), got, rtol=1e-6, atol=1e-6)


class _Flatten:
    """A scorer whose features are its input pixels, to see what the model is shown."""

    def fingerprint(self):
        return "flatten"

    def encode_query(self, q):
        return q.reshape(len(q), -1)

    encode_map = encode_query


def test_inside_the_sun_alignment_the_mirror_comes_after_the_turn():
    x = np.arange(2 * 1 * 4 * 4, dtype=np.float32).reshape(2, 1, 4, 4)
    seen = SunAlignedScorer(MirroredScorer(_Flatten(), 90.0), 1).encode_query(x)
    turned = turn(x, 1)
    np.testing.assert_array_equal(seen[:, :16], turned.reshape(2, -1))
    np.testing.assert_array_equal(seen[:, 16:], mirror(turned, 90.0).reshape(2, -1))
    assert not np.array_equal(seen[:, 16:], turn(mirror(x, 90.0), 1).reshape(2, -1))


def test_mirrored_for_model_needs_a_training_sun_near_a_mirror_line():
    with pytest.raises(InputError, match="training_sun"):
        mirrored_for_model(_Flatten())
    # a family's circular mean near a line is mirrored across that line; 45 deg is refused
    scorer, record = mirrored_for_model(_Flatten(), 86.285)
    assert scorer.sun_azimuth_deg == 90.0 and record == {"across_deg": 90.0, "model_sun_azimuth_deg": 86.285}
    assert mirrored_for_model(_Flatten(), 352.0)[1]["across_deg"] == 0.0
    with pytest.raises(InputError, match="lies 45.0 deg from the nearest line"):
        mirrored_for_model(_Flatten(), 45.0)


def test_paired_mirror_mirrors_both_sides_of_a_pair_alike():
    from planet_nn.data.augment import AugmentConfig
    from planet_nn.data.datasets import PairDataset, synthetic_zone
    from planet_nn.data.pairs import PairConfig

    zone = synthetic_zone("train", n_locations=16, square_px=32, seed=3)
    plain = AugmentConfig(brightness=0, contrast=0, gamma=0, blur_probability=0, noise_std=0)
    mirrored = dataclasses.replace(plain, paired_mirror_deg=90.0)
    a = PairDataset(zone, "v0", PairConfig(), (32, 32), seed=0, augment=plain)
    b = PairDataset(zone, "v0", PairConfig(), (32, 32), seed=0, augment=mirrored)
    flips = []
    for k in range(len(a)):
        ra, rb = a[k], b[k]
        flipped = torch.equal(rb["query"], ra["query"].flip(-2))
        assert flipped or torch.equal(rb["query"], ra["query"]), k
        assert torch.equal(rb["map"], ra["map"].flip(-2) if flipped else ra["map"]), k
        flips.append(flipped)
    assert 0.2 < np.mean(flips) < 0.8  # half the pairs, drawn per pair
    with pytest.raises(Exception, match="paired_mirror_deg"):
        AugmentConfig(paired_mirror_deg=45.0)
    with pytest.raises(Exception, match="one of it and paired_mirror_deg"):
        AugmentConfig(paired_dihedral=True, paired_mirror_deg=90.0)
