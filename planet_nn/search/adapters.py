"""Loading a model as a scorer, and presenting a numpy scorer to the torch searches.

- :func:`load_model`: a training checkpoint (``.pt``) or an exported ONNX folder becomes a
  :class:`~planet_nn.search.scorer.SiameseScorer` (a torch model in eval mode on the CPU,
  or an :class:`~planet_nn.search.onnx_scorer.OnnxScorer`);
- :func:`torch_api`: an ONNX (numpy in, numpy out) scorer behind the torch Siamese API, so
  the sliding-window search and the evaluation drive it like a torch model.

Importing this module imports no torch; a checkpoint or a tensor call does.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.errors import InputError
from planet_nn.search.scorer import SiameseScorer


def load_model(path: str | os.PathLike, threads: int = 0) -> SiameseScorer:
    """The scorer stored at ``path``: an exported model folder (``model_card.json`` and the
    three graphs, run with onnxruntime on ``threads`` threads, 0 = all) or a training
    checkpoint file (the model in eval mode on the CPU, see ``planet_nn.models.checkpoint``).
    An ensemble folder (``planet-nn ensemble``) gives an
    :class:`~planet_nn.search.ensemble.EnsembleScorer`."""
    path = Path(path)
    if path.is_dir():
        from planet_nn.search.ensemble import open_exported

        return open_exported(path, threads=threads)
    from planet_nn.data.roots import checkpoint_training_sun
    from planet_nn.models.checkpoint import load_checkpoint_model

    model, ckpt = load_checkpoint_model(path)
    model.training_sun = checkpoint_training_sun(ckpt)  # for sun alignment, as an exported card records it
    return model


class _NumpyScorerAdapter:
    """Presents a numpy-in/numpy-out scorer (the ONNX runtime) with the torch Siamese API.

    The class name is part of the map-index fingerprints (``scorer_hash``), so it stays.
    """

    def __init__(self, inner: Any, fingerprint: str) -> None:
        self.inner, self._fingerprint = inner, fingerprint
        self.input_hw = tuple(getattr(inner, "input_hw", ()) or ())
        self.in_channels = int(getattr(inner, "in_channels", 1))

    def fingerprint(self) -> str:
        return self._fingerprint

    def _call(self, name: str, *arrays):
        import torch

        out = getattr(self.inner, name)(
            *(a.detach().cpu().numpy() if hasattr(a, "detach") else a for a in arrays)
        )
        return torch.as_tensor(np.asarray(out))

    def encode_query(self, q):
        return self._call("encode_query", q)

    def encode_map(self, m):
        return self._call("encode_map", m)

    def project_map(self, f):
        return self._call("project_map", f)

    def score_projected(self, fq, p):
        return self._call("score_projected", fq, p)

    def offset_projected(self, fq, p):
        return self._call("offset_projected", fq, p)


def torch_api(scorer: Any) -> SiameseScorer:
    """``scorer`` (an :class:`OnnxScorer` or any numpy scorer with ``fingerprint()``) taking
    and returning torch tensors; the fingerprint is the inner scorer's."""
    return _NumpyScorerAdapter(scorer, scorer.fingerprint())


def model_version(scorer: Any) -> str:
    """``"v1"`` for a model of 4 stacked views that predicts offsets (MatchOffsetNet, torch or
    ONNX, wrapped or not), else ``"v0"`` (one grey top-down image against orbital windows)."""
    cfg = getattr(scorer, "cfg", None)
    channels = getattr(cfg, "in_channels", getattr(scorer, "in_channels", 1))
    return "v1" if bool(getattr(scorer, "has_offset", False)) or int(channels) == 4 else "v0"


def model_input_hw(scorer: Any) -> tuple[int, int]:
    """(H, W) of the model's input images (torch config or model card)."""
    cfg = getattr(scorer, "cfg", None)
    hw = tuple(getattr(cfg, "input_hw", ()) or getattr(scorer, "input_hw", ()) or ())
    if len(hw) != 2:
        raise InputError(f"cannot tell the input size of the model {type(scorer).__name__}")
    return int(hw[0]), int(hw[1])


def load_model_as(path: str | os.PathLike, version: str, flag: str, hint: str | None = None) -> SiameseScorer:
    """The model at ``path`` behind the torch API; an InputError naming ``flag`` when it is not
    a ``version`` (``"v0"`` or ``"v1"``) model (ending in ``hint``, else where the other kind
    belongs) or does not exist."""
    from planet_nn.search.ensemble import is_numpy_scorer

    if not Path(path).exists():
        raise InputError(f"{flag} {path} does not exist; give a checkpoint (.pt) or an exported model folder")
    scorer = load_model(path)
    scorer = torch_api(scorer) if is_numpy_scorer(scorer) else scorer
    got = model_version(scorer)
    if got != version:
        use = (
            "a v1 model (4 views, match + offset) is evaluated with a v1 config, e.g. "
            "configs/search/eval_v1_tiny.yaml, and pre-rendered with 'planet-nn candidates'"
            if got == "v1"
            else "a v0 model (top-down against orbital windows) belongs in the v0 row: --v0-model, "
            "or configs/search/eval_tiny.yaml"
        )
        raise InputError(f"{flag} {path} is a {got} model, but this needs a {version} model; {hint or use}")
    return scorer
