"""``EnsembleScorer``: several exported v0 models searched as one, numpy in and out.

An ensemble folder (written by ``planet-nn ensemble``, ``planet_nn/export/ensemble.py``)
holds a ``model_card.json`` with ``"kind": "ensemble"`` and a copy of each member's export
folder under ``members/``. The scorer runs every member on the same images and ranks by the
weighted mean of their scores; so that the map index and the search need not know, the
features are the members' features side by side:

- ``encode_query``: (B, C, H, W) -> (B, sum Dq_i), member i's query features in its slice;
- ``encode_map``: (N, C, H, W) -> (N, sum P_i), member i's map-index vectors in its slice;
- ``score_projected``: ``sum_i w_i * score_i(f_query[slice_i], p_map[slice_i])``.

Members are plain ``OnnxScorer`` folders, each with its own sha256 check; the card records
each member's fingerprint, so a member replaced after the ensemble was made is refused.
Imports numpy and onnxruntime only (never torch): it runs on the rover.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.errors import DataError, InputError
from planet_nn.search.onnx_scorer import OnnxScorer, read_model_card

KIND = "ensemble"


def is_ensemble_card(card: dict[str, Any]) -> bool:
    """True for the card of a folder written by ``planet-nn ensemble``."""
    return card.get("kind") == KIND


class EnsembleScorer:
    """Siamese scorer over an ensemble folder: the weighted mean of its members' scores."""

    def __init__(self, model_dir: str | os.PathLike, threads: int = 0, verify: bool = True) -> None:
        self.model_dir = Path(model_dir)
        self.card: dict[str, Any] = read_model_card(self.model_dir)
        entries = self.card.get("members")
        if not is_ensemble_card(self.card) or not isinstance(entries, list) or not entries:
            raise DataError(f"{self.model_dir} is not an ensemble folder (its card lists no members)")
        try:
            paths = [self.model_dir / str(m["path"]) for m in entries]
            weights = np.asarray([float(m["weight"]) for m in entries], np.float64)
        except (KeyError, TypeError, ValueError) as exc:
            raise DataError(f"{self.model_dir}/model_card.json: unreadable members ({exc})") from None
        self.members = [OnnxScorer(p, threads=threads, verify=verify) for p in paths]
        if verify:
            for entry, member in zip(entries, self.members, strict=True):
                if entry.get("fingerprint") != member.fingerprint():
                    raise DataError(
                        f"{member.model_dir} is not the member this ensemble was made with "
                        "(its graphs' fingerprint differs from model_card.json); make the ensemble again"
                    )
        self.weights = normalised(weights)
        self.in_channels = self.members[0].in_channels
        self.input_hw = self.members[0].input_hw
        self.window_m = float(self.card.get("window_m", self.members[0].window_m))
        self.has_offset = False
        self._query_slices = _slices([m.query_dim for m in self.members])
        self._map_slices = _slices([m.projected_dim for m in self.members])
        self.query_dim = self._query_slices[-1].stop
        self.projected_dim = self._map_slices[-1].stop
        declared = (int(self.card["query_dim"]), int(self.card["projected_dim"]))
        if (self.query_dim, self.projected_dim) != declared:
            raise DataError(f"{self.model_dir}/model_card.json: its dimensions are not its members' sum")

    @property
    def name(self) -> str:
        return str(self.card.get("name", KIND))

    def fingerprint(self) -> str:
        """sha256 over the members' fingerprints and weights (what the scores depend on)."""
        h = hashlib.sha256(KIND.encode())
        for weight, member in zip(self.weights, self.members, strict=True):
            h.update(f"{member.fingerprint()}:{weight:.9g}".encode())
        return h.hexdigest()

    def encode_query(self, query: Any) -> np.ndarray:
        """(B, C, H, W) in [0, 1] -> (B, sum Dq_i) query features."""
        return np.concatenate([m.encode_query(query) for m in self.members], axis=1)

    def encode_map(self, candidates: Any) -> np.ndarray:
        """(N, C, H, W) in [0, 1] -> (N, sum P_i) map-index vectors."""
        return np.concatenate([m.encode_map(candidates) for m in self.members], axis=1)

    def project_map(self, f_map: np.ndarray) -> np.ndarray:
        """Identity, as for every exported model: ``encode_map`` returns the index vectors."""
        return f_map

    def score_projected(self, f_query: Any, p_map: Any) -> np.ndarray:
        """(1, sum Dq_i) or (sum Dq_i,), (N, sum P_i) -> (N,) weighted mean of the members' scores."""
        f_q = np.asarray(f_query, np.float32).reshape(1, -1)
        p = np.asarray(p_map, np.float32)
        if f_q.shape[1] != self.query_dim or p.ndim != 2 or p.shape[1] != self.projected_dim:
            raise InputError(
                f"head inputs {f_q.shape}, {p.shape} do not fit the ensemble (expects (1, "
                f"{self.query_dim}) and (N, {self.projected_dim})); rebuild the index with this model"
            )
        parts = zip(self.members, self._query_slices, self._map_slices, strict=True)
        scores = [member.score_projected(f_q[:, sq], p[:, sp]) for member, sq, sp in parts]
        return weighted_mean(scores, self.weights)


def normalised(weights: Any) -> np.ndarray:
    """Member weights as the ensemble uses them: float64, summing to 1."""
    w = np.asarray(weights, np.float64)
    return w / w.sum()


def weighted_mean(scores: list[np.ndarray], weights: np.ndarray) -> np.ndarray:
    """Each member's scores (any one shape, e.g. (N,) or (Q, N)) and :func:`normalised` weights
    -> their weighted mean, float32: accumulated in float64 in member order, the ensemble's own
    arithmetic, so stored member scores give an ensemble's scores bit for bit."""
    total = np.zeros(np.shape(scores[0]), np.float64)
    for weight, s in zip(weights, scores, strict=True):
        total += weight * np.asarray(s)
    return total.astype(np.float32)


def _slices(dims: list[int]) -> list[slice]:
    """Consecutive slices of the given widths: [3, 2] -> [0:3, 3:5]."""
    ends = np.cumsum(dims).tolist()
    return [slice(end - d, end) for d, end in zip(dims, ends, strict=True)]


def open_exported(model_dir: str | os.PathLike, threads: int = 0, verify: bool = True) -> Any:
    """The scorer of an exported model folder: an :class:`EnsembleScorer` for an ensemble,
    else an :class:`OnnxScorer` (a DataError when the folder is neither)."""
    card = read_model_card(Path(model_dir))
    cls = EnsembleScorer if is_ensemble_card(card) else OnnxScorer
    return cls(model_dir, threads=threads, verify=verify)


ExportedScorer = OnnxScorer | EnsembleScorer  # what an exported model folder opens as


def is_numpy_scorer(scorer: Any) -> bool:
    """True for the scorers of exported folders (numpy in, numpy out: wrap with ``torch_api``)."""
    return isinstance(scorer, ExportedScorer)
