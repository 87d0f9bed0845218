"""A 2-process torchrun (gloo, CPU) run does the arithmetic of a 1-process run.

Rank r trains on the strided slice r::2 of each global batch; the 1-process reference with
``grad_accum_steps=2`` splits its global batch the same way, so per-micro-batch batch-norm
statistics, dropout masks (seeded per micro-batch) and the averaged gradient all agree.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from planet_nn.models.config import preset
from planet_nn.models.registry import build_model

REPO = Path(__file__).resolve().parents[1]
ARGS = [
    "--config",
    "configs/model/v0_tiny.yaml",
    "data.synthetic=true",
    "data.synthetic_locations=32",
    "data.max_val_pairs=16",
    "train.steps=3",
    "train.batch_size=8",
    "train.val_every=3",
    "train.log_every=1",
    "train.progress=false",
    "train.threads=1",
    "train.device=cpu",
]


def parameters(path: Path) -> dict[str, torch.Tensor]:
    state = torch.load(path, weights_only=True)["model"]
    # batch-norm running statistics are buffers: DDP keeps rank 0's, so they are not compared
    return {k: v for k, v in state.items() if "running_" not in k and "num_batches" not in k}


@pytest.mark.slow
def test_torchrun_two_ranks_match_one_process_with_the_same_global_batch(tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    two = subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--standalone",
            "--nproc_per_node",
            "2",
            "train.py",
            *ARGS,
            "--out",
            str(tmp_path / "ddp"),
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert two.returncode == 0, two.stderr[-3000:]
    one = subprocess.run(
        [sys.executable, "train.py", *ARGS, "train.grad_accum_steps=2", "--out", str(tmp_path / "one")],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert one.returncode == 0, one.stderr[-3000:]
    a, b = parameters(tmp_path / "ddp" / "last.pt"), parameters(tmp_path / "one" / "last.pt")
    torch.manual_seed(0)  # the run's seed: the loop seeds torch this way before building the model
    start = build_model(preset("v0_tiny")).state_dict()
    assert a.keys() == b.keys() and len(a) > 10
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=1e-5, atol=1e-6, msg=k)
    # only rank 0 wrote: one metrics line per step, not two
    lines = (tmp_path / "ddp" / "metrics.jsonl").read_text().splitlines()
    assert sum('"split": "train"' in ln for ln in lines) == 3
    assert any(not torch.equal(start[k], a[k]) for k in a)  # it trained
