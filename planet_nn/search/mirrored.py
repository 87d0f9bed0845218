"""Test-time mirror: score each (query, window) pair and its mirror, rank by the mean.

The mirror runs across the line to the model's training sun (``base/sun_mirror.py``; for a
sun from the east, a north-south flip), so the mirrored pair is lit as the model learnt and
is one more look at the same place: the mean of the two scores is a two-member ensemble
of one network, at twice the encoder cost. Query and window are mirrored together, so which
place matches which and every candidate position are unchanged.

Wrap *inside* sun alignment (``SunAlignedScorer(MirroredScorer(m), k)``): the map is turned
toward the model's sun first, then mirrored in the model's frame. Mirrored first, a sun a
quarter turn away would be mirrored onto the far side.

Features are the two looks side by side, as an ensemble's members (``search/ensemble.py``):
``encode_query`` (B, C, H, W) -> (B, 2 Dq), ``encode_map`` (N, C, H, W) -> (N, 2 Dm),
``project_map`` (N, 2 Dm) -> (N, 2 P), ``score_projected`` -> (N,) the mean. numpy or torch,
whichever the wrapped scorer works in; no torch import, so it runs on the rover.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planet_nn.base.sun_mirror import mirror, mirror_axis, nearest_mirror_line
from planet_nn.errors import InputError
from planet_nn.search.sun_align import inner_fingerprint, model_sun_azimuth


def _side_by_side(parts: list[Any]) -> Any:
    """The two looks' features (..., D) each -> (..., 2 D)."""
    if type(parts[0]).__module__.startswith("torch"):
        import torch  # only reached with torch tensors: the rover's numpy path never imports it

        return torch.cat(parts, dim=-1)
    return np.concatenate(parts, axis=-1)


def _halves(features: Any) -> tuple[Any, Any]:
    """(..., 2 D) -> the two (..., D) looks."""
    d = features.shape[-1] // 2
    return features[..., :d], features[..., d:]


class MirroredScorer:
    """A Siamese scorer that averages the scores of a pair and of its mirror across the line to
    ``sun_azimuth_deg`` (the model's training sun, degrees clockwise from north)."""

    def __init__(self, inner: Any, sun_azimuth_deg: float) -> None:
        mirror_axis(sun_azimuth_deg)  # an InputError now for a line a square cannot mirror across
        self.inner, self.sun_azimuth_deg = inner, float(sun_azimuth_deg)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    @property
    def query_dim(self) -> int:
        return 2 * int(self.inner.query_dim)

    @property
    def projected_dim(self) -> int:
        return 2 * int(self.inner.projected_dim)

    def fingerprint(self) -> str:
        return f"{inner_fingerprint(self.inner)}|mirror_across_deg={self.sun_azimuth_deg:g}"

    def _both(self, encode: Any, images: Any) -> Any:
        return _side_by_side([encode(images), encode(mirror(images, self.sun_azimuth_deg))])

    def encode_query(self, query: Any) -> Any:
        return self._both(self.inner.encode_query, query)

    def encode_map(self, candidates: Any) -> Any:
        return self._both(self.inner.encode_map, candidates)

    def project_map(self, f_map: Any) -> Any:
        return _side_by_side([self.inner.project_map(half) for half in _halves(f_map)])

    def score_projected(self, f_query: Any, p_map: Any) -> Any:
        (q_plain, q_mirror), (p_plain, p_mirror) = _halves(f_query), _halves(p_map)
        plain = self.inner.score_projected(q_plain, p_plain)
        mirrored = self.inner.score_projected(q_mirror, p_mirror)
        if isinstance(plain, np.ndarray):
            return (0.5 * (plain.astype(np.float64) + mirrored)).astype(np.float32)
        return 0.5 * (plain + mirrored)


def mirrored_for_model(scorer: Any, model_azimuth_deg: float | None = None) -> tuple[MirroredScorer, dict]:
    """``scorer`` with the test-time mirror across the line nearest its training sun (within
    15 deg: ``base/sun_mirror.nearest_mirror_line``), and the record for results files.
    ``model_azimuth_deg`` None: the model card's ``training_sun``."""
    az = model_azimuth_deg if model_azimuth_deg is not None else model_sun_azimuth(scorer)
    if az is None:
        raise InputError(
            "the test-time mirror runs across the line to the model's training sun: its model card "
            "has no training_sun; give it (e.g. model_sun_azimuth_deg=90) or turn mirror off"
        )
    line = nearest_mirror_line(az)
    return MirroredScorer(scorer, line), {"across_deg": line, "model_sun_azimuth_deg": float(az)}


def measured_with_mirror(card: dict) -> bool:
    """Whether the model card's held-out results were measured with the test-time mirror: the
    search a runtime should default to for that model (``card["heldout"]["mirror"]``)."""
    return bool((card.get("heldout") or {}).get("mirror", False))
