"""The torch layer of the map index: model inputs as tensors, weight hashes, the index build.

The loop, the file format and the fingerprints are the numpy core in
``planet_nn.search.index``; this module adds what only a torch scorer needs (eval mode,
``inference_mode``, tensors in and out).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from planet_nn.models.modes import eval_mode
from planet_nn.search.grid import CandidateGrid, model_inputs, orbital_windows
from planet_nn.search.index import MapIndex, project_index
from planet_nn.search.scorer import SiameseScorer


def to_model_input(windows: np.ndarray, size_px: int) -> torch.Tensor:
    """(k, h, w) uint8 grey windows -> (k, 1, size_px, size_px) float32 tensor in [0, 1]."""
    return torch.from_numpy(model_inputs(windows, (size_px, size_px)))


def orbital_candidates(
    image: np.ndarray, grid: CandidateGrid, size_px: int
) -> Callable[[np.ndarray], torch.Tensor]:
    """A candidate source: indices (k,) -> (k, 1, size_px, size_px) windows of the map image."""
    return tensor_source(orbital_windows(image, grid, (size_px, size_px)))


def tensor_source(windows: Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], torch.Tensor]:
    """A numpy candidate source (indices -> float32 windows) as one of torch tensors."""
    return lambda indices: torch.from_numpy(windows(indices))


def scorer_hash(scorer: SiameseScorer) -> str:
    """sha256 of what determines a scorer's outputs.

    A ``torch.nn.Module``: its class and every state_dict tensor (name, dtype, shape, bytes).
    Anything else: its own ``fingerprint()`` method, else its class name.
    """
    h = hashlib.sha256(type(scorer).__qualname__.encode())
    if isinstance(scorer, torch.nn.Module):
        for name, t in sorted(scorer.state_dict().items()):
            t = t.detach().cpu().contiguous()
            h.update(f"{name}|{t.dtype}|{tuple(t.shape)}".encode())
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    elif callable(getattr(scorer, "fingerprint", None)):
        h.update(str(scorer.fingerprint()).encode())
    return h.hexdigest()


def build_index(
    scorer: SiameseScorer,
    candidates: Callable[[np.ndarray], torch.Tensor],
    xy_m: np.ndarray,
    fingerprint: str,
    meta: dict[str, Any] | None = None,
    **options: Any,
) -> MapIndex:
    """:func:`planet_nn.search.index.project_index` for a torch scorer (tensors in and out).

    ``options`` are project_index's (``batch_size``, ``part``, ``progress``). A
    ``torch.nn.Module`` scorer is put in eval mode for the build (and restored).
    """
    with eval_mode(scorer), torch.inference_mode():
        return project_index(
            scorer, candidates, xy_m, fingerprint, meta, to_numpy=lambda t: t.float().cpu().numpy(), **options
        )
