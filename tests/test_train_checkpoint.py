"""Checkpoints: never half-written (SIGKILL during save), strict loading, stale temporaries."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest
import torch

from planet_nn.errors import DataError
from planet_nn.models.checkpoint import (
    check_same_config,
    clean_stale_tmp,
    load_checkpoint,
    save_checkpoint,
)
from planet_nn.models.weights import load_state_dict_checked

KILLER = textwrap.dedent(
    """
    import os, signal, sys, torch
    from planet_nn.models.checkpoint import save_checkpoint
    path = sys.argv[1]
    save_checkpoint(path, {"config": {"v": 1}, "model": {"w": torch.ones(3)}, "step": 1})
    # the next save dies between writing its bytes and renaming them into place
    os.fsync = lambda fd: os.kill(os.getpid(), signal.SIGKILL)
    big = {"w": torch.zeros(16_000_000)}  # 64 MB
    save_checkpoint(path, {"config": {"v": 2}, "model": big, "step": 2})
    print("not reached")
    """
)


def test_kill_during_save_leaves_the_old_checkpoint(tmp_path):
    path = tmp_path / "last.pt"
    proc = subprocess.run(
        [sys.executable, "-c", KILLER, str(path)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert "not reached" not in proc.stdout
    ckpt = load_checkpoint(path)  # the old one, whole
    assert ckpt["step"] == 1 and torch.equal(ckpt["model"]["w"], torch.ones(3))
    leftovers = [p for p in tmp_path.iterdir() if p.name != "last.pt"]
    assert leftovers and all(p.name.startswith(".last.pt.") and p.name.endswith(".tmp") for p in leftovers)
    assert max(p.stat().st_size for p in leftovers) > 32_000_000  # it really died mid-save
    assert sorted(clean_stale_tmp(tmp_path)) == sorted(leftovers)
    assert [p.name for p in tmp_path.iterdir()] == ["last.pt"]


def test_truncated_or_foreign_files_are_data_errors(tmp_path):
    path = tmp_path / "c.pt"
    save_checkpoint(path, {"config": {}, "model": {"w": torch.ones(100)}, "step": 0})
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match="corrupt"):
        load_checkpoint(path)
    torch.save({"w": torch.ones(2)}, tmp_path / "other.pt")
    with pytest.raises(DataError, match="not a planet_nn"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(DataError, match="does not exist"):
        load_checkpoint(tmp_path / "none.pt")


def test_load_model_state_names_the_first_offending_key():
    model = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.Linear(4, 2))
    good = model.state_dict()
    load_state_dict_checked(model, good, "ckpt")
    with pytest.raises(DataError, match=r"'1\.weight' has shape \(2, 5\)"):
        load_state_dict_checked(model, {**good, "1.weight": torch.zeros(2, 5)}, "ckpt")
    with pytest.raises(DataError, match="lacks the key '0.bias'"):
        load_state_dict_checked(model, {k: v for k, v in good.items() if k != "0.bias"}, "ckpt")
    with pytest.raises(DataError, match="'2.weight' is not in this model"):
        load_state_dict_checked(model, {**good, "2.weight": torch.zeros(1)}, "ckpt")


def test_check_same_config_names_keys():
    check_same_config({"a": {"b": 1}}, {"a": {"b": 1}}, "run")
    with pytest.raises(Exception, match=r"a\.b \(1 -> 2\)"):
        check_same_config({"a": {"b": 1, "c": 0}}, {"a": {"b": 2, "c": 0}}, "run")


def test_no_tmp_left_after_a_clean_save(tmp_path):
    save_checkpoint(tmp_path / "x.pt", {"config": {}, "model": {}, "step": 0})
    assert os.listdir(tmp_path) == ["x.pt"]
