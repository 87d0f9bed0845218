"""Test-time mirror: score each (query, window) pair and its mirror, rank by the mean.

The mirror runs across the line to the model's training sun (``base/sun_mirror.py``; for a
sun from the east, a north-south flip), so the mirrored pair is lit as the model learnt and
is one more look at the same place: the mean of the two scores is a two-member ensemble
of one network, at twice the encoder cost. Query and window are mirrored together, so which
place matches which and every candidate position are unchanged.

Wrap *inside* sun alignment (``SunAlignedScorer(MirroredScorer(m), k)``): the map is turned
toward the model's sun first, then mirrored in the model's frame. Mirrored first, a sun a
quarter turn away would be mirrored onto the far side.

Features and scores as every multi-look scorer's (``search/looks.py``): the two looks side
by side, ranked by the mean; numpy or torch, no torch import, so it runs on the rover.
"""

from __future__ import annotations

from typing import Any

from planet_nn.base.sun_mirror import mirror, mirror_axis, nearest_mirror_line
from planet_nn.errors import InputError
from planet_nn.search.looks import MultiLookScorer
from planet_nn.search.sun_align import model_sun_azimuth


class MirroredScorer(MultiLookScorer):
    """A Siamese scorer that averages the scores of a pair and of its mirror across the line to
    ``sun_azimuth_deg`` (the model's training sun, degrees clockwise from north)."""

    n_looks = 2

    def __init__(self, inner: Any, sun_azimuth_deg: float) -> None:
        mirror_axis(sun_azimuth_deg)  # an InputError now for a line a square cannot mirror across
        super().__init__(inner)
        self.sun_azimuth_deg = float(sun_azimuth_deg)

    def look(self, images: Any, i: int) -> Any:
        return images if i == 0 else mirror(images, self.sun_azimuth_deg)

    def fingerprint_suffix(self) -> str:
        return f"mirror_across_deg={self.sun_azimuth_deg:g}"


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
