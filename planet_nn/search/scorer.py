"""The Siamese scoring API every search in planet_nn works with.

Learned models (``planet_nn.models.siamese``) and classical baselines both implement it,
so the search code never knows which one it drives. The head's first layer acts on
``concat(f_q, f_m)`` and splits into ``W_q f_q + W_m f_m + b``: ``project_map`` computes
``W_m f_m`` once per map candidate (stored in the map index) and ``score_projected``
finishes the head for one query against many candidates.

Arrays are ``torch.Tensor`` for torch models and the classical baselines, numpy for the
ONNX runtime (``planet_nn.search.onnx_scorer``); ``planet_nn.search.adapters.torch_api``
presents a numpy scorer with tensors. This module imports neither, so the rover runtime
can use the protocol as a type.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

Array = Any  # torch.Tensor or numpy.ndarray, whichever the scorer works in


@runtime_checkable
class SiameseScorer(Protocol):
    """Structural type of anything that can rank map candidates for a query."""

    def encode_query(self, query: Array) -> Array:
        """(B, C, H, W) query images -> (B, Dq) query features."""
        ...

    def encode_map(self, candidates: Array) -> Array:
        """(N, C, H, W) map-side images -> (N, Dm) map features."""
        ...

    def project_map(self, f_map: Array) -> Array:
        """(N, Dm) map features -> (N, P) vectors stored in the map index."""
        ...

    def score_projected(self, f_query: Array, p_map: Array) -> Array:
        """(1, Dq) or (Dq,) query features, (N, P) projected candidates -> (N,) scores.

        Higher is a better match (the match log-odds for the classifier head).
        """
        ...


@runtime_checkable
class OffsetScorer(SiameseScorer, Protocol):
    """A scorer that also predicts the (dx, dy) offset from candidate to query, in metres."""

    def offset_projected(self, f_query: Array, p_map: Array) -> Array:
        """(1, Dq), (N, P) -> (N, 2) offsets (dx east, dy north) in metres."""
        ...
