"""Rotation looks (``search/looks.py``): the turn itself against numpy's quarter turns, the
mean of the looks on a real exported model (onnxruntime), the refusals, and the numpy path
running without torch."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from planet_nn.base.image_turn import rotated
from planet_nn.errors import ConfigError, InputError
from planet_nn.search.config import EvalConfig
from planet_nn.search.looks import RotatedLooksScorer, measured_rotation_looks, with_rotation_looks
from planet_nn.search.mirrored import MirroredScorer

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "models" / "v0_tiny"  # a real exported v0 model


def _images(n: int, seed: int, side: int = 64) -> np.ndarray:
    return np.random.default_rng(seed).random((n, 1, side, side), dtype=np.float32)


@settings(max_examples=25, deadline=None)
@given(side=st.integers(3, 40), k=st.integers(-3, 3), seed=st.integers(0, 2**16))
def test_a_turn_by_quarters_is_numpys_counter_clockwise_rot90(side, k, seed):
    """The turn's sign and centre: 90 k deg moves every pixel exactly as ``np.rot90(x, k)``."""
    x = _images(2, seed, side)
    np.testing.assert_allclose(rotated(x, 90.0 * k), np.rot90(x, k, axes=(-2, -1)), atol=1e-5)


def test_a_small_turn_keeps_type_shape_and_centre_and_undoes_itself_inside_the_circle():
    x = _images(3, 0)
    y = rotated(x, 12.0)
    assert y.shape == x.shape and y.dtype == np.float32 and not np.allclose(y, x, atol=1e-2)
    back = rotated(y, -12.0)
    rows, cols = np.mgrid[:64, :64]
    inner = np.hypot(rows - 31.5, cols - 31.5) < 24  # away from the mirrored corners
    # bilinear twice blurs single pixels of white noise; a smooth image comes back nearly exactly
    smooth = np.broadcast_to(np.sin(cols / 6.0) * np.cos(rows / 7.0), (1, 1, 64, 64)).astype(np.float32)
    np.testing.assert_allclose(
        rotated(rotated(smooth, 12.0), -12.0)[..., inner], smooth[..., inner], atol=0.02
    )
    assert np.corrcoef(back[..., inner].ravel(), x[..., inner].ravel())[0, 1] > 0.6
    t = rotated(torch.from_numpy(x), 12.0)  # torch in, torch out: the same numbers
    assert isinstance(t, torch.Tensor) and t.dtype == torch.float32
    np.testing.assert_array_equal(t.numpy(), y)
    assert (
        np.isfinite(y).all() and y.min() >= x.min() - 1e-6 and y.max() <= x.max() + 1e-6
    )  # no black corners


@pytest.fixture(scope="module")
def shipped():
    from planet_nn.search.onnx_scorer import OnnxScorer

    return OnnxScorer(SHIPPED, threads=1)


def test_the_score_is_the_mean_of_the_pair_and_its_turned_looks(shipped):
    scorer, record = with_rotation_looks(shipped, [12.0, 6.0])
    assert record == {"angles_deg": [12.0, 6.0], "turns_deg": [0.0, 12.0, -12.0, 6.0, -6.0], "looks": 5}
    q, c = _images(1, 1), _images(6, 2)
    got = scorer.score_projected(scorer.encode_query(q), scorer.project_map(scorer.encode_map(c)))
    each = [
        shipped.score_projected(shipped.encode_query(rotated(q, a)), shipped.encode_map(rotated(c, a)))
        for a in (0.0, 12.0, -12.0, 6.0, -6.0)
    ]
    assert got.shape == (6,) and got.dtype == np.float32
    np.testing.assert_allclose(got, np.mean(each, axis=0), rtol=1e-5, atol=1e-6)
    assert not np.allclose(each[0], each[1], atol=1e-4)  # a turned look is another look
    assert scorer.query_dim == 5 * shipped.query_dim and scorer.projected_dim == 5 * shipped.projected_dim
    fingerprints = {
        shipped.fingerprint(),
        scorer.fingerprint(),
        RotatedLooksScorer(shipped, [12.0]).fingerprint(),
    }
    assert len(fingerprints) == 3  # never reuses a map index built with other looks
    # inside the mirror (the evaluation's order): the mean over the product of both looks
    both = MirroredScorer(RotatedLooksScorer(shipped, [12.0]), 90.0)
    f = both.score_projected(both.encode_query(q), both.project_map(both.encode_map(c)))
    flip = [
        shipped.score_projected(shipped.encode_query(rotated(m(q), a)), shipped.encode_map(rotated(m(c), a)))
        for m in (lambda x: x, lambda x: x[..., ::-1, :].copy())
        for a in (0.0, 12.0, -12.0)
    ]
    np.testing.assert_allclose(f, np.mean(flip, axis=0), rtol=1e-5, atol=1e-6)
    # through the torch view the searches use: the same numbers
    from planet_nn.search.adapters import torch_api

    t = RotatedLooksScorer(torch_api(shipped), [12.0, 6.0])
    f_q, p = t.encode_query(torch.from_numpy(q)), t.project_map(t.encode_map(torch.from_numpy(c)))
    np.testing.assert_allclose(t.score_projected(f_q, p).numpy(), got, rtol=1e-5, atol=1e-6)


def test_no_angles_leave_the_scorer_alone_and_bad_angles_are_refused(shipped):
    assert with_rotation_looks(shipped, []) == (shipped, None)
    for bad in ([0.0], [-5.0], [50.0], [float("nan")], [12.0, 12.0]):
        with pytest.raises(InputError, match="rotation_looks_deg: each angle once, in"):
            with_rotation_looks(shipped, bad)
        with pytest.raises(ConfigError, match="rotation_looks_deg: each angle once"):
            EvalConfig(rotation_looks_deg=bad)
    assert EvalConfig(rotation_looks_deg=[45.0, 12.0]).rotation_looks_deg == [45.0, 12.0]
    assert measured_rotation_looks({"heldout": {"rotation_looks_deg": [12]}}) == (12.0,)
    assert measured_rotation_looks({"heldout": {"mirror": True}}) == measured_rotation_looks({}) == ()


def test_the_numpy_path_runs_without_torch():
    code = (
        "import sys, numpy as np; from planet_nn.search.onnx_scorer import OnnxScorer; "
        "from planet_nn.search.looks import RotatedLooksScorer; "
        f"s = RotatedLooksScorer(OnnxScorer({str(SHIPPED)!r}, threads=1), [12.0]); "
        "x = np.random.default_rng(0).random((3, 1, 64, 64), dtype=np.float32); "
        "v = s.score_projected(s.encode_query(x[:1]), s.project_map(s.encode_map(x))); "
        "print(v.shape, 'torch' in sys.modules)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["(3,)", "False"]


def test_paired_rotation_turns_both_sides_of_a_pair_by_one_angle_in_range():
    """Training's counterpart of the rotation looks: query and map of a pair turned alike, by
    an angle drawn per pair from [-a, a] (found back by matching the turned query)."""
    import dataclasses

    from planet_nn.data.augment import AugmentConfig
    from planet_nn.data.datasets import PairDataset, synthetic_zone
    from planet_nn.data.pairs import PairConfig

    zone = synthetic_zone("train", n_locations=12, square_px=32, seed=3)
    plain = AugmentConfig(brightness=0, contrast=0, gamma=0, blur_probability=0, noise_std=0)
    a = PairDataset(zone, "v0", PairConfig(), (32, 32), seed=0, augment=plain)
    b = PairDataset(
        zone,
        "v0",
        PairConfig(),
        (32, 32),
        seed=0,
        augment=dataclasses.replace(plain, paired_rotation_deg=10.0),
    )
    grid = np.arange(-10.0, 10.01, 0.25)
    angles = []
    for k in range(len(a)):
        ra, rb = a[k], b[k]
        err = [float((rotated(ra["query"], g) - rb["query"]).abs().max()) for g in grid]
        angle = grid[int(np.argmin(err))]
        assert min(err) < 0.05, k  # some angle in range turns the query onto the augmented one
        assert float((rotated(ra["map"], angle) - rb["map"]).abs().max()) < 0.05, k  # and the map alike
        angles.append(angle)
    assert np.std(angles) > 2.0  # drawn per pair, not one angle for all
    with pytest.raises(ConfigError, match="paired_rotation_deg must be in"):
        AugmentConfig(paired_rotation_deg=60.0)
