"""The training loop: overfitting, exact resume, refusal of a changed config, schedule, AUC."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from planet_nn.config import from_dict
from planet_nn.data.datasets import PairDataset, make_loader, synthetic_zone
from planet_nn.errors import ConfigError, DataError
from planet_nn.models.checkpoint import load_checkpoint, load_checkpoint_model, save_checkpoint
from planet_nn.models.config import PRESETS
from planet_nn.train.config import RunConfig
from planet_nn.train.loop import autocast_context, evaluate, train
from planet_nn.train.metrics_log import MetricsLog, read_jsonl, roc_auc
from planet_nn.train.schedule import lr_at

pytestmark = pytest.mark.usefixtures("one_torch_thread")


TINY_MODEL = PRESETS["v0_tiny"]  # the recommended tiny v0 block


def tiny_cfg(**train) -> RunConfig:
    t = {
        "steps": 10,
        "batch_size": 8,
        "lr": 2e-3,
        "warmup_steps": 3,
        "val_every": 4,
        "ckpt_every": 3,
        "log_every": 1,
        "progress": False,
        "device": "cpu",
        "threads": 1,
        **train,
    }
    return from_dict(RunConfig, {"seed": 1, "model": TINY_MODEL, "train": t, "data": {"max_val_pairs": 16}})


@pytest.fixture(scope="module")
def zones():
    return synthetic_zone("train", n_locations=32, seed=0), synthetic_zone("val", n_locations=16, seed=1)


def train_losses(run_dir) -> list[tuple[int, float]]:
    return [(r["step"], r["loss"]) for r in read_jsonl(run_dir / "metrics.jsonl") if r["split"] == "train"]


def test_tiny_v0_overfits_64_pairs(tmp_path):
    cfg = from_dict(
        RunConfig,
        {
            "seed": 0,
            "model": TINY_MODEL,
            "train": {
                "steps": 60,
                "batch_size": 32,
                "lr": 3e-3,
                "warmup_steps": 10,
                "val_every": 1000,
                "ckpt_every": 1000,
                "progress": False,
                "device": "cpu",
                "best_metric": "loss",
                "threads": 1,
            },
            "data": {
                "max_train_pairs": 64,
                "max_val_pairs": 64,
                "pairs": {"fixed": True, "pairs_per_location": 2},
                "augment": {"enabled": False},
            },
        },
    )
    zone = synthetic_zone("train", n_locations=32, seed=0)
    train(cfg, tmp_path / "run", zones=(zone, zone))
    model, _ = load_checkpoint_model(tmp_path / "run" / "last.pt")
    pairs = PairDataset(zone, "v0", cfg.data.pairs, (64, 64), seed=cfg.seed, max_pairs=64)
    assert len(pairs) == 64 and 0 < pairs.table.label.sum() < 64
    cpu = torch.device("cpu")
    result = evaluate(
        model,
        make_loader(pairs, 64, shuffle=False, seed=0, drop_last=False),
        cpu,
        autocast_context(cpu, "none"),
        False,
    )
    assert result["acc"] == 1.0 and result["auc"] == 1.0


def test_resumed_run_logs_the_same_losses(tmp_path, zones):
    cfg = tiny_cfg(keep_every=4)  # and keeps the same step checkpoints
    train(cfg, tmp_path / "full", zones=zones)
    train(cfg, tmp_path / "split", zones=zones, stop_at_step=5)  # mid-epoch (4 steps per epoch)
    assert load_checkpoint(tmp_path / "split" / "last.pt")["step"] == 5
    train(cfg, tmp_path / "split", resume=True, zones=zones)
    full, split = train_losses(tmp_path / "full"), train_losses(tmp_path / "split")
    assert [s for s, _ in full] == list(range(1, 11))
    assert full == split  # exact equality, every step
    a = load_checkpoint(tmp_path / "full" / "last.pt")["model"]
    b = load_checkpoint(tmp_path / "split" / "last.pt")["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    for run in ("full", "split"):
        assert sorted(p.name for p in (tmp_path / run).glob("step_*.pt")) == [
            "step_000004.pt",
            "step_000008.pt",
        ]
    kept = [load_checkpoint(tmp_path / run / "step_000008.pt") for run in ("full", "split")]
    assert kept[0]["step"] == 8 and all(torch.equal(kept[0]["model"][k], kept[1]["model"][k]) for k in a)
    assert not any(
        torch.equal(kept[0]["model"][k], a[k]) for k in a if a[k].is_floating_point() and a[k].numel() > 1
    )
    with pytest.raises(ConfigError, match="keep_every"):
        tiny_cfg(keep_every=-1)


def test_resume_refuses_a_changed_config(tmp_path, zones):
    train(tiny_cfg(steps=2), tmp_path / "run", zones=zones)
    with pytest.raises(ConfigError, match=r"train\.lr.*train\.steps|train\.steps"):
        train(tiny_cfg(steps=3, lr=1e-3), tmp_path / "run", resume=True, zones=zones)
    with pytest.raises(ConfigError, match="already holds a run"):
        train(tiny_cfg(steps=2), tmp_path / "run", zones=zones)
    with pytest.raises(DataError, match="does not exist"):
        train(tiny_cfg(steps=2), tmp_path / "nothing", resume=True, zones=zones)


def test_resume_refuses_a_checkpoint_of_another_architecture(tmp_path, zones):
    cfg = tiny_cfg(steps=2)
    train(cfg, tmp_path / "run", zones=zones)
    ckpt = load_checkpoint(tmp_path / "run" / "last.pt")
    ckpt["model"] = {k.replace("fc1", "fc9"): v for k, v in ckpt["model"].items()}
    del ckpt["format"]
    save_checkpoint(tmp_path / "run" / "last.pt", ckpt)
    with pytest.raises(DataError, match="fc9"):
        train(cfg, tmp_path / "run", resume=True, zones=zones)


def test_v1_trains_with_offsets(tmp_path):
    model = {
        "name": "matchoffsetnet",
        "depth": 18,
        "width": 0.25,
        "in_channels": 4,
        "input_hw": [36, 64],
        "head_dim": 32,
        "stem_channels": 8,
    }
    train_cfg = {
        "steps": 2,
        "batch_size": 8,
        "val_every": 2,
        "progress": False,
        "device": "cpu",
        "threads": 1,
    }
    cfg = from_dict(RunConfig, {"model": model, "train": train_cfg, "data": {"max_val_pairs": 16}})
    assert cfg.mode == "v1"
    z = synthetic_zone("train", n_locations=24, view_hw=(36, 64), seed=0)
    train(cfg, tmp_path / "v1", zones=(z, z))
    val = [r for r in read_jsonl(tmp_path / "v1" / "metrics.jsonl") if r["split"] == "val"]
    assert len(val) == 1 and math.isfinite(val[0]["offset_err_m"]) and val[0]["pairs"] == 16


def test_channels_must_fit_the_model():
    with pytest.raises(ConfigError, match="in_channels must be 4"):
        from_dict(RunConfig, {"model": {"name": "matchoffsetnet", "in_channels": 1}})


def test_fp16_on_cpu_is_a_config_error():
    with pytest.raises(ConfigError, match="fp16"):
        autocast_context(torch.device("cpu"), "fp16")


class TestSchedule:
    def test_warmup_then_cosine(self):
        lrs = [lr_at(s, 1.0, 10, 110, 0.1) for s in range(120)]
        assert lrs[0] == pytest.approx(0.1) and lrs[9] == pytest.approx(1.0)
        assert all(a < b for a, b in zip(lrs[:9], lrs[1:10], strict=True))
        assert all(a >= b for a, b in zip(lrs[10:110], lrs[11:111], strict=True))
        assert lrs[60] == pytest.approx(0.1 + 0.45 * (1 + math.cos(math.pi * 0.5)))
        assert lrs[110] == pytest.approx(0.1) and lrs[119] == pytest.approx(0.1)


class TestAuc:
    def test_matches_pairwise_definition(self):
        rng = np.random.default_rng(0)
        s = rng.integers(0, 5, 60).astype(float)  # many ties
        y = rng.integers(0, 2, 60)
        pos, neg = s[y == 1], s[y == 0]
        want = ((pos[:, None] > neg[None]).sum() + 0.5 * (pos[:, None] == neg[None]).sum()) / (
            len(pos) * len(neg)
        )
        assert roc_auc(s, y) == pytest.approx(want)

    def test_perfect_reversed_and_undefined(self):
        assert roc_auc(np.array([0.1, 0.2, 0.8, 0.9]), np.array([0, 0, 1, 1])) == 1.0
        assert roc_auc(np.array([0.9, 0.8, 0.2, 0.1]), np.array([0, 0, 1, 1])) == 0.0
        assert math.isnan(roc_auc(np.array([0.1, 0.2]), np.array([1, 1])))


def test_metrics_log_cuts_back_to_the_checkpoint_step(tmp_path):
    log = MetricsLog(tmp_path / "m.jsonl")
    for s in range(1, 6):
        log.write({"step": s, "split": "train", "loss": float(s)})
    MetricsLog(tmp_path / "m.jsonl", keep_until_step=3)
    assert [r["step"] for r in read_jsonl(tmp_path / "m.jsonl")] == [1, 2, 3]
