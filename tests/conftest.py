"""Fixtures shared by the test files.

- ``texture``: ``texture(n, seed, scales=(4, 16, 64))`` -> (n, n) uint8 multi-octave noise, a
  map with structure at many scales;
- ``one_line_error``: ``one_line_error(proc, *words)`` asserts that a finished subprocess
  failed the way the CLI promises (exit 2, one line ``error: ...`` naming ``words``, no
  traceback) and returns that line;
- ``heavy_imports(module)``: which of torch and kornia importing a module pulls in, in a
  fresh process (a plain function: ``from conftest import heavy_imports``);
- ``write_checkpoint``: ``write_checkpoint(path, model, step=3)`` saves a training checkpoint
  of ``model`` as the training loop does (config, state dict, step, best, val).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from planet_nn.config import to_dict
from planet_nn.models.checkpoint import save_checkpoint

if os.environ.get("PYTEST_XDIST_WORKER"):
    # One worker a core (README: pytest -n 2): each worker and every process it starts keeps to
    # one thread, since two threads each on two shared cores wait on each other.
    os.environ["OMP_NUM_THREADS"] = "1"
    torch.set_num_threads(1)


def make_texture(n: int, seed: int, scales: tuple[int, ...] = (4, 16, 64)) -> np.ndarray:
    """(n, n) uint8: bicubic-upsampled uniform noise at each of ``scales`` cells, weighted s^-0.3."""
    g = torch.Generator().manual_seed(seed)
    tex = torch.zeros(1, 1, n, n)
    for s in scales:
        tex += F.interpolate(torch.rand(1, 1, s, s, generator=g), size=(n, n), mode="bicubic") / s**0.3
    tex = (tex - tex.min()) / (tex.max() - tex.min())
    return (tex[0, 0].numpy() * 255).round().astype(np.uint8)


def check_one_line_error(proc: subprocess.CompletedProcess, *words: str) -> str:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def heavy_imports(module: str) -> str:
    """Which of torch and kornia importing ``module`` pulls in, in a fresh process: the printed
    list, ``[]`` when neither (a failed import fails the calling test)."""
    code = f"import sys, {module}; print([m for m in ('torch', 'kornia') if m in sys.modules])"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def save_tiny_checkpoint(path, model: torch.nn.Module, step: int = 3) -> None:
    config = {"seed": 0, "model": to_dict(model.cfg), "train": {}, "data": {"root": "data/luna_tiny"}}
    best = {"metric": "auc", "value": 0.75, "step": step}
    state = {"config": config, "model": model.state_dict(), "step": step, "best": best, "val": {"auc": 0.75}}
    save_checkpoint(path, state)


@pytest.fixture(scope="session")
def texture():
    return make_texture


@pytest.fixture(scope="session")
def one_line_error():
    return check_one_line_error


@pytest.fixture(scope="session")
def write_checkpoint():
    return save_tiny_checkpoint


@pytest.fixture
def one_torch_thread():
    """torch on one thread for the test: 2 threads on 2 shared, busy cores run up to ~100x
    slower than 1 (the threads wait on each other)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
