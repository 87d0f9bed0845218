"""``python train.py`` / ``planet-nn train`` end to end and its one-line errors (real subprocesses)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]
SMALL = [
    "data.synthetic=true",
    "data.synthetic_locations=24",
    "data.max_val_pairs=16",
    "train.batch_size=8",
    "train.val_every=2",
    "train.ckpt_every=2",
    "train.log_every=1",
    "train.progress=false",
    "train.threads=1",
]


def run_train(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, str(REPO / "train.py"), *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=env,
        timeout=300,
    )


def test_train_writes_run_folder_then_resume_and_errors(tmp_path, one_line_error):
    out = tmp_path / "run"
    cfg = "configs/model/v0_tiny.yaml"
    proc = run_train("--config", cfg, "--out", str(out), "train.steps=2", *SMALL)
    assert proc.returncode == 0, proc.stderr
    for name in ("config.yaml", "metrics.jsonl", "last.pt", "best.pt"):
        assert (out / name).is_file(), name
    assert Path(proc.stdout.strip().splitlines()[-1]) == out / "best.pt"
    ckpt = torch.load(out / "last.pt", weights_only=True)
    assert ckpt["step"] == 2 and ckpt["config"]["model"]["name"] == "matchnet"

    # --resume with a changed config names the differing key
    err = one_line_error(
        run_train("--config", cfg, "--out", str(out), "--resume", "train.steps=4", *SMALL, "train.lr=0.01")
    )
    assert "train.lr" in err and "train.steps" in err

    # --resume onto a checkpoint of another architecture names the offending key
    ckpt["model"] = {
        ("classifier." + k if i == 0 else k): v for i, (k, v) in enumerate(ckpt["model"].items())
    }
    torch.save(ckpt, out / "last.pt")
    err = one_line_error(run_train("--config", cfg, "--out", str(out), "--resume", "train.steps=2", *SMALL))
    assert "classifier" in err and "architecture" in err


def test_unknown_model_name_and_missing_dataset(tmp_path, one_line_error):
    err = one_line_error(
        run_train(
            "--config",
            "configs/model/v0_tiny.yaml",
            "--out",
            str(tmp_path / "a"),
            "model.name=matchnot",
            "data.synthetic=true",  # no dataset needed: the data is checked before the model is built
        )
    )
    assert "matchnot" in err and "matchnet" in err
    err = one_line_error(
        run_train(
            "--config",
            "configs/model/v0_tiny.yaml",
            "--out",
            str(tmp_path / "b"),
            f"data.root={tmp_path / 'no_such_data'}",
        )
    )
    assert "no_such_data" in err and "does not exist" in err
    assert not (tmp_path / "b" / "last.pt").exists()
