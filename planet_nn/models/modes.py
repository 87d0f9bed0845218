"""Switching a module's train / eval mode for a block of code."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import torch


@contextlib.contextmanager
def eval_mode(module: Any) -> Iterator[Any]:
    """Eval mode inside the block, the module's own mode again after it.

    The mode is set back even when it was eval already: code inside the block may flip it
    (``torch.onnx.export`` restores the mode of the wrapper it traces, a fresh module in
    train mode, onto the model inside). Anything that is not a ``torch.nn.Module`` (a
    classical or ONNX scorer) passes through untouched.
    """
    if not isinstance(module, torch.nn.Module):
        yield module
        return
    was_training = module.training
    module.eval()
    try:
        yield module
    finally:
        module.train(was_training)
