"""Several looks at every pair: score a (query, window) pair under a few transforms that keep
which place matches which, and rank by the mean of the scores.

Each look applies one transform to the query and to every map window alike, so candidate
positions and the truth are unchanged; only what the network sees differs. The mean of the
looks' scores is an ensemble of one network at ``len(looks)`` times its encoder cost. Two kinds:

- the test-time mirror across the model's sun line (``search/mirrored.py``: 2 looks);
- rotation looks (:class:`RotatedLooksScorer`): the pair also turned by +a and -a degrees
  about each image's centre (``base/image_turn.py``), for every ``a`` in
  ``rotation_looks_deg``. The light turns with the images, so the angles stay small (the
  two-sun training families' azimuths spread 45 deg around the model's sun).

Features are the looks side by side, as an ensemble's members (``search/ensemble.py``):
``encode_query`` (B, C, H, W) -> (B, L Dq), ``encode_map`` (N, C, H, W) -> (N, L Dm),
``project_map`` (N, L Dm) -> (N, L P), ``score_projected`` -> (N,) the mean over the L looks.
numpy or torch, whichever the wrapped scorer works in; torch is imported only for torch
inputs, so the rover's onnxruntime path runs it with numpy and OpenCV alone.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from planet_nn.base.image_turn import rotated
from planet_nn.errors import InputError
from planet_nn.search.config import ROTATION_LOOKS_RULE, are_rotation_looks
from planet_nn.search.sun_align import inner_fingerprint


def _is_torch(x: Any) -> bool:
    return type(x).__module__.startswith("torch")


def side_by_side(parts: list[Any]) -> Any:
    """The looks' features (..., D) each -> (..., L D)."""
    if _is_torch(parts[0]):
        import torch  # only reached with torch tensors: the rover's numpy path never imports it

        return torch.cat(parts, dim=-1)
    return np.concatenate(parts, axis=-1)


def split_looks(features: Any, n_looks: int) -> list[Any]:
    """(..., L D) -> the L looks' (..., D) features."""
    d = features.shape[-1] // n_looks
    return [features[..., i * d : (i + 1) * d] for i in range(n_looks)]


class MultiLookScorer(ABC):
    """A Siamese scorer that ranks by the mean score of ``n_looks`` looks at each pair.

    Subclasses give ``n_looks``, ``look(images, i)`` (look 0 is the identity) and
    ``fingerprint_suffix``; everything else (``cfg``, ``input_hw``, ``card``, ...) is the
    wrapped scorer's.
    """

    n_looks: int

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    @property
    def query_dim(self) -> int:
        return self.n_looks * int(self.inner.query_dim)

    @property
    def projected_dim(self) -> int:
        return self.n_looks * int(self.inner.projected_dim)

    @abstractmethod
    def look(self, images: Any, i: int) -> Any:
        """Look ``i`` of ``images`` (..., H, W), the same type back; look 0 is the images as they are."""

    @abstractmethod
    def fingerprint_suffix(self) -> str:
        """What sets these looks apart in a map index's fingerprint."""

    def fingerprint(self) -> str:
        """The wrapped scorer's, plus the looks: an index built with other looks is never reused."""
        return f"{inner_fingerprint(self.inner)}|{self.fingerprint_suffix()}"

    def _all(self, encode: Any, images: Any) -> Any:
        return side_by_side([encode(self.look(images, i)) for i in range(self.n_looks)])

    def encode_query(self, query: Any) -> Any:
        return self._all(self.inner.encode_query, query)

    def encode_map(self, candidates: Any) -> Any:
        return self._all(self.inner.encode_map, candidates)

    def project_map(self, f_map: Any) -> Any:
        return side_by_side([self.inner.project_map(part) for part in split_looks(f_map, self.n_looks)])

    def score_projected(self, f_query: Any, p_map: Any) -> Any:
        pairs = zip(split_looks(f_query, self.n_looks), split_looks(p_map, self.n_looks), strict=True)
        scores = [self.inner.score_projected(q, p) for q, p in pairs]
        if isinstance(scores[0], np.ndarray):  # summed in float64: the order of looks cannot matter
            return (np.sum([s.astype(np.float64) for s in scores], axis=0) / self.n_looks).astype(np.float32)
        return sum(scores) / self.n_looks


def check_rotation_looks(angles_deg: Any, name: str = "rotation_looks_deg") -> tuple[float, ...]:
    """``angles_deg`` as a tuple of floats when they are rotation looks' angles
    (``search.config.are_rotation_looks``); else an InputError."""
    angles = tuple(float(a) for a in angles_deg)
    if not are_rotation_looks(list(angles)):
        rule = f"{name}: {ROTATION_LOOKS_RULE}; the light turns with the images"
        raise InputError(f"{rule}; got {list(angles)}")
    return angles


class RotatedLooksScorer(MultiLookScorer):
    """Ranks by the mean score of the pair as it is and turned by +a and -a degrees for every
    ``a`` in ``angles_deg``: 1 + 2 len(angles_deg) looks."""

    def __init__(self, inner: Any, angles_deg: Any) -> None:
        super().__init__(inner)
        angles = check_rotation_looks(angles_deg)
        self.angles_deg = angles
        self.turns_deg = (0.0, *(s * a for a in angles for s in (1.0, -1.0)))
        self.n_looks = len(self.turns_deg)

    def look(self, images: Any, i: int) -> Any:
        return images if i == 0 else rotated(images, self.turns_deg[i])

    def fingerprint_suffix(self) -> str:
        return "rotation_looks_deg=" + ",".join(f"{a:g}" for a in self.angles_deg)


def with_rotation_looks(
    scorer: Any, angles_deg: Any, name: str = "rotation_looks_deg"
) -> tuple[Any, dict | None]:
    """``scorer`` wrapped for ``angles_deg`` (unchanged when empty) and the record for results
    files: {"angles_deg", "turns_deg", "looks"} or None; bad angles are an InputError naming
    ``name``."""
    angles = check_rotation_looks(angles_deg, name)
    if not angles:
        return scorer, None
    wrapped = RotatedLooksScorer(scorer, angles)
    record = {"angles_deg": list(angles), "turns_deg": list(wrapped.turns_deg), "looks": wrapped.n_looks}
    return wrapped, record


def turns_text(record: dict) -> str:
    """The turned looks of a ``with_rotation_looks`` record for a person: "+12, -12"."""
    return ", ".join(f"{t:+g}" for t in record["turns_deg"][1:])


def measured_rotation_looks(card: dict) -> tuple[float, ...]:
    """The rotation looks a model card's held-out results were measured with (its
    ``heldout.rotation_looks_deg``; none for a card without): a runtime's default."""
    return tuple(float(a) for a in (card.get("heldout") or {}).get("rotation_looks_deg") or ())


def add_rotation_looks_argument(parser: Any) -> None:
    """``--rotation-looks-deg A ...`` on an argparse parser (``localise`` and ``demo``): None
    when absent (the model card decides), [] for the flag alone (off)."""
    parser.add_argument(
        "--rotation-looks-deg",
        type=float,
        nargs="*",
        default=None,
        metavar="A",
        help="v0: also score the query and each window turned by +A and -A deg for each A (at most 45), "
        "rank by the mean of the looks (README 'Turned looks'; 1 + 2 x as many A times the encoder "
        "cost); the flag alone turns them off; default: as the model card's held-out results were measured",
    )
