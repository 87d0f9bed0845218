"""Training checkpoints: written atomically, loaded with ``torch.load(weights_only=True)``.

A run folder holds ``last.pt`` (the latest state, for ``--resume``) and ``best.pt`` (the
state with the best validation metric, for export). Both are dicts of tensors and plain
Python types only, with these keys:

- ``"format"``: ``"planet_nn.checkpoint/1"``;
- ``"version"``: the planet_nn version that wrote it;
- ``"config"``: the resolved run config as a plain dict with sections ``"seed"``,
  ``"model"`` (a :class:`~planet_nn.models.config.ModelConfig` as a dict: rebuild the
  network with ``build_model(model_config_from_dict(ckpt["config"]["model"]))``),
  ``"train"`` and ``"data"``;
- ``"model"``: the model's ``state_dict()`` (DDP prefix removed), CPU tensors;
- ``"optimizer"``: the AdamW ``state_dict()``;
- ``"schedule"``: ``{"step", "base_lr", "min_lr", "warmup_steps", "total_steps"}`` (the
  schedule is a pure function of these, see :mod:`planet_nn.train.schedule`);
- ``"scaler"``: the fp16 ``GradScaler`` state dict, ``{}`` without one;
- ``"step"``: optimiser steps done;
- ``"best"``: ``{"metric": name, "value": float or None, "step": int}``;
- ``"val"``: the latest validation metrics (floats), ``{}`` before the first validation;
- ``"rng"``: ``{"torch": ByteTensor, "cuda": [ByteTensor, ...]}`` random states.

:func:`load_checkpoint_model` is the one place a checkpoint becomes a model (``planet-nn
export`` calls it; everything else goes through ``planet_nn.search.adapters.load_model``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from pathlib import Path
from typing import Any

import torch

from planet_nn.errors import ConfigError, DataError
from planet_nn.fileio import save_torch_atomic
from planet_nn.models.weights import load_state_dict_checked

FORMAT = "planet_nn.checkpoint/1"


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> Path:
    """Write ``state`` (see the module docstring) to ``path`` atomically."""
    return save_torch_atomic(path, {"format": FORMAT, **state})


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read a checkpoint onto the CPU; a missing, corrupt or foreign file is a DataError."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"checkpoint {path} does not exist; check the path or train a model first")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a truncated or foreign file
        # torch's own text advises weights_only=False, i.e. unpickling a user's file: never quote it
        raise DataError(
            f"checkpoint {path} cannot be read ({type(exc).__name__}); it is corrupt, truncated or not "
            "a planet_nn checkpoint (only tensors and plain types are ever loaded)"
        ) from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise DataError(f"{path} is not a planet_nn training checkpoint (no format {FORMAT!r})")
    for key in ("config", "model", "step"):
        if key not in ckpt:
            raise DataError(f"checkpoint {path} lacks the key {key!r}; it is incomplete")
    return ckpt


def cpu_state_dict(model: torch.nn.Module) -> dict[str, torch.Tensor]:
    """The model's state dict on the CPU, without a DDP ``module.`` wrapper."""
    model = getattr(model, "module", model)
    return {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}


def flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    """{"a": {"b": 1}} -> {"a.b": 1}; lists stay values."""
    if not isinstance(d, dict):
        return {prefix.rstrip("."): d}
    out: dict[str, Any] = {}
    for key, value in d.items():
        out.update(flatten(value, f"{prefix}{key}."))
    return out


def config_differences(saved: dict[str, Any], current: dict[str, Any]) -> list[str]:
    """Dotted keys whose values differ between two plain config dicts (sorted)."""
    a, b = flatten(saved), flatten(current)
    return sorted(k for k in set(a) | set(b) if a.get(k, "<absent>") != b.get(k, "<absent>"))


def check_same_config(saved: dict[str, Any], current: dict[str, Any], source: str) -> None:
    """ConfigError naming the differing keys unless the two configs are equal."""
    diff = config_differences(saved, current)
    if diff:
        a, b = flatten(saved), flatten(current)
        shown = ", ".join(f"{k} ({a.get(k, '<absent>')!r} -> {b.get(k, '<absent>')!r})" for k in diff[:5])
        more = f" and {len(diff) - 5} more" if len(diff) > 5 else ""
        raise ConfigError(
            f"cannot resume {source}: the config changed in {shown}{more}; "
            "resume with the run's own config.yaml or start a new run in another --out folder"
        )


def load_checkpoint_model(path: str | os.PathLike) -> tuple[torch.nn.Module, dict[str, Any]]:
    """(model in eval mode on the CPU, the raw checkpoint dict) from a training checkpoint.

    ``model.pretrained`` is dropped: the checkpoint holds the weights, and the pretrained
    file may not exist here. A state dict of another architecture is a DataError naming the
    first offending key.
    """
    from planet_nn.models.config import model_config_from_dict
    from planet_nn.models.registry import build_model

    ckpt = load_checkpoint(path)  # format and keys checked; a DataError otherwise
    if not isinstance(ckpt.get("model"), dict) or not isinstance(ckpt.get("config"), dict):
        raise DataError(f"{path} is not a planet_nn training checkpoint (needs 'model' and 'config' dicts)")
    model_section = ckpt["config"].get("model")
    if not isinstance(model_section, dict):
        raise DataError(f"checkpoint {path} has no model section in its config")
    cfg = model_config_from_dict(dict(model_section), source=f"{path} config")
    model = build_model(dataclasses.replace(cfg, pretrained=None))
    load_state_dict_checked(model, ckpt["model"], f"checkpoint {path}")
    return model.eval(), ckpt


def clean_stale_tmp(folder: str | os.PathLike) -> list[Path]:
    """Remove temporary files a killed writer left in ``folder`` (``.<name>.*.tmp``)."""
    removed = []
    folder = Path(folder)
    if not folder.is_dir():
        return removed
    for p in folder.glob(".*.tmp"):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
            removed.append(p)
    return removed
