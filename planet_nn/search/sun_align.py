"""Sun alignment: turn the query and every map window together so the light comes from where
the model learnt it (numpy core; torch tensors are turned with their own ``rot90``).

A v0 model matches shading: trained under a sun from the east, it ranks the true place
*below chance* under a sun from the west-south-west, because every crater's lit rim moved
to the other side (README, "Held-out worlds"). The sun's azimuth is known on both sides (the
orbital image's metadata; the rover's ephemeris), so the search can undo most of it: turning
a north-up window by ``k`` counter-clockwise quarter turns (``np.rot90(w, k)``) moves light
from azimuth ``a`` to ``a - 90 k`` (azimuths clockwise from north, degrees). Turning the query
and each candidate window about its own centre by the same ``k`` keeps which place matches
which, so candidate positions and the ranking are untouched; only the model sees a sun at
most 45 deg from the one it learnt. Pixel baselines (SAD, SSD, NCC) are unchanged by a
common turn, so only the learned scorer is wrapped.

``k`` comes from the *map's* sun, which fixes the map index for every query on that map.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.errors import InputError


def quarter_turns(light_azimuth_deg: float, model_azimuth_deg: float) -> int:
    """The ``k`` in 0..3 whose turn brings light from ``light_azimuth_deg`` nearest to
    ``model_azimuth_deg`` (degrees clockwise from north); ties go to the smaller ``k``."""
    for name, v in (("map sun azimuth", light_azimuth_deg), ("model sun azimuth", model_azimuth_deg)):
        if not math.isfinite(v):
            raise InputError(f"the {name} must be a finite number of degrees, got {v}")
    return int(math.floor((light_azimuth_deg - model_azimuth_deg) / 90.0 + 0.5)) % 4


def turned_azimuth(light_azimuth_deg: float, k: int) -> float:
    """Where light from ``light_azimuth_deg`` comes from after ``k`` quarter turns, [0, 360)."""
    return (light_azimuth_deg - 90.0 * k) % 360.0


def turn(images: Any, k: int) -> Any:
    """``images`` (..., H, W) turned by ``k`` counter-clockwise quarter turns (numpy or torch)."""
    if k % 4 == 0:
        return images
    if type(images).__module__.startswith("torch"):
        return images.rot90(k, (-2, -1)).contiguous()
    return np.ascontiguousarray(np.rot90(images, k, axes=(-2, -1)))


def inner_fingerprint(inner: Any) -> str:
    """What a wrapper's fingerprint builds on: the wrapped scorer's own ``fingerprint()``, or
    for a torch model (which has none) the hash of its weights."""
    own = inner.fingerprint() if callable(getattr(inner, "fingerprint", None)) else None
    if own is not None:
        return own
    from planet_nn.search.torch_index import scorer_hash  # torch models hash their weights

    return scorer_hash(inner)


class SunAlignedScorer:
    """A Siamese scorer whose inputs (query and map windows) are first turned by ``k``.

    Everything else (``cfg``, ``input_hw``, ``card``, ...) is the wrapped scorer's. The
    fingerprint names ``k``, so a map index built with one turn is never reused for another.
    """

    def __init__(self, inner: Any, k: int) -> None:
        self.inner, self.k = inner, int(k) % 4

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def fingerprint(self) -> str:
        return f"{inner_fingerprint(self.inner)}|sun_quarter_turns={self.k}"

    def encode_query(self, query: Any) -> Any:
        return self.inner.encode_query(turn(query, self.k))

    def encode_map(self, candidates: Any) -> Any:
        return self.inner.encode_map(turn(candidates, self.k))

    def project_map(self, f_map: Any) -> Any:
        return self.inner.project_map(f_map)

    def score_projected(self, f_query: Any, p_map: Any) -> Any:
        return self.inner.score_projected(f_query, p_map)


def map_sun_azimuth(sidecar: str | Path) -> float | None:
    """The orbital sun's azimuth (degrees) recorded in a map's JSON sidecar, or None."""
    try:
        sun = json.loads(Path(sidecar).read_text()).get("sun")
    except (OSError, json.JSONDecodeError, AttributeError):
        return None
    if isinstance(sun, dict) and isinstance(sun.get("azimuth_deg"), (int, float)):
        return float(sun["azimuth_deg"])
    return None


def model_sun_azimuth(scorer: Any) -> float | None:
    """The sun azimuth a model was trained under: its model card's ``training_sun`` (exported
    models) or the ``training_sun`` a checkpoint was loaded with (``search/adapters.py``),
    looked up through every wrapper (``.inner``) down to the model."""
    obj = scorer
    while obj is not None:
        card = getattr(obj, "card", None)
        sun = card.get("training_sun") if isinstance(card, dict) else getattr(obj, "training_sun", None)
        if isinstance(sun, dict) and isinstance(sun.get("azimuth_deg"), (int, float)):
            return float(sun["azimuth_deg"])
        obj = getattr(obj, "inner", None)
    return None


def known_azimuths(
    scorer: Any, map_azimuth_deg: float | None, model_azimuth_deg: float | None, what: str
) -> tuple[float, float]:
    """(map, model) sun azimuths in degrees; ``model_azimuth_deg`` None: read from the model
    card. Either unknown is an InputError that says how to give it (``what`` names the map)."""
    model_az = model_azimuth_deg if model_azimuth_deg is not None else model_sun_azimuth(scorer)
    if model_az is None:
        raise InputError(
            "sun alignment needs the sun azimuth the model was trained under: its model card has no "
            "training_sun; give it (e.g. model_sun_azimuth_deg=90) or turn sun alignment off"
        )
    if map_azimuth_deg is None:
        raise InputError(
            f"sun alignment needs the orbital sun of {what}: its sidecar has no sun.azimuth_deg; "
            "give it or turn sun alignment off"
        )
    return float(map_azimuth_deg), float(model_az)


def align(
    scorer: Any, map_azimuth_deg: float | None, model_azimuth_deg: float | None, what: str
) -> tuple[Any, dict[str, Any]]:
    """``scorer`` wrapped for the map's sun, and a record of the turn for results files
    (azimuths as :func:`known_azimuths`)."""
    map_az, model_az = known_azimuths(scorer, map_azimuth_deg, model_azimuth_deg, what)
    k = quarter_turns(map_az, model_az)
    record = {
        "map_sun_azimuth_deg": map_az,
        "model_sun_azimuth_deg": model_az,
        "quarter_turns": k,
        "seen_sun_azimuth_deg": turned_azimuth(map_az, k),
    }
    return (SunAlignedScorer(scorer, k) if k else scorer), record


def turn_name(record: dict[str, Any] | None) -> str | None:
    """What a results file's ``sun_align`` record turned by, as a comparable name (``"2 quarter
    turns"``, ``"-31.5 deg"``), or None when nothing was aligned."""
    if record is None:
        return None
    if record.get("rotation") == "exact":
        return f"{record['angle_deg']:g} deg"
    if record.get("rotation") == "heading":  # turned per query, toward the model's sun
        return f"per heading, toward {record['model_sun_azimuth_deg']:g} deg"
    return f"{int(record['quarter_turns'])} quarter turns"
