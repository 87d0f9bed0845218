"""Sun alignment: the quarter turn that brings the map's light to the model's, checked
against the real shading renderer, and what it does to a scorer and an evaluation."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from shading import crater_field, ncc, shaded

from planet_nn.errors import InputError
from planet_nn.search.sun_align import SunAlignedScorer, align, quarter_turns, turn, turned_azimuth


@pytest.mark.parametrize(
    ("light", "model", "k"),
    [(90, 90, 0), (240, 90, 2), (180, 90, 1), (0, 90, 3), (100, 90, 0), (136, 90, 1), (359, 0, 0)],
)
def test_quarter_turns_bring_the_light_within_45_deg(light, model, k):
    assert quarter_turns(light, model) == k
    seen = turned_azimuth(light, k)
    assert abs((seen - model + 180) % 360 - 180) <= 45


def test_quarter_turns_refuse_nan():
    with pytest.raises(InputError, match="finite"):
        quarter_turns(float("nan"), 90.0)


@pytest.mark.parametrize("light", [0.0, 180.0, 240.0, 300.0])
def test_turned_shading_is_the_shading_under_the_model_sun(light):
    """turn(render(T, sun a), k) == render(turn(T, k), sun a - 90 k): the turn the module
    picks is the one a renderer agrees with, and the opposite turn is not."""
    height = crater_field()
    k = quarter_turns(light, 90.0)
    seen = turned_azimuth(light, k)
    turned = turn(shaded(height, light), k)
    right = shaded(np.ascontiguousarray(np.rot90(height, k)), seen)
    wrong = shaded(np.ascontiguousarray(np.rot90(height, k)), (seen + 180.0) % 360.0)
    assert ncc(turned, right) > 0.95
    assert ncc(turned, wrong) < 0.5


class _Recorder:
    """A scorer that returns what it was given, to see the turn."""

    def fingerprint(self):
        return "recorder"

    def encode_query(self, q):
        return q

    def encode_map(self, c):
        return c

    def project_map(self, f):
        return f

    def score_projected(self, f, p):
        return f


@pytest.mark.parametrize("as_torch", [False, True])
def test_the_wrapper_turns_both_sides_and_names_the_turn(as_torch):
    x = np.arange(2 * 1 * 3 * 3, dtype=np.float32).reshape(2, 1, 3, 3)
    x = torch.from_numpy(x) if as_torch else x
    s = SunAlignedScorer(_Recorder(), 2)
    want = np.rot90(np.asarray(x), 2, axes=(-2, -1))
    assert np.array_equal(np.asarray(s.encode_query(x)), want)
    assert np.array_equal(np.asarray(s.encode_map(x)), want)
    assert s.fingerprint() != SunAlignedScorer(_Recorder(), 1).fingerprint()


def test_align_leaves_a_zero_turn_unwrapped_and_needs_both_suns():
    inner = _Recorder()
    same, record = align(inner, 80.0, 90.0, "map")
    assert same is inner and record["quarter_turns"] == 0
    turned, record = align(inner, 240.0, 90.0, "map")
    assert isinstance(turned, SunAlignedScorer) and record["seen_sun_azimuth_deg"] == 60.0
    with pytest.raises(InputError, match="trained under"):
        align(inner, 240.0, None, "map")
    with pytest.raises(InputError, match="orbital sun of map"):
        align(inner, None, 90.0, "map")


def test_training_sun_is_the_circular_mean_of_the_datasets_suns(tmp_path):
    from planet_nn.data.roots import training_sun

    for name, az in (("a", 350.0), ("b", 30.0)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "world.yaml").write_text(f"sun: {{elevation_deg: 20.0, azimuth_deg: {az}}}\n")
    sun = training_sun([str(tmp_path / "a"), str(tmp_path / "b")])
    assert sun["azimuth_deg"] == pytest.approx(10.0) and sun["azimuth_spread_deg"] == pytest.approx(20.0)
    assert sun["elevation_deg"] == 20.0
    assert training_sun(str(tmp_path / "missing")) is None
