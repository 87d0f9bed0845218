"""Distillation (``train.distill``): the loss, the loop with a real exported teacher, refusals.

The teacher is the shipped ``models/v0_tiny`` on real onnxruntime; students train on
synthetic zones for a few steps on one thread."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import torch.nn.functional as F

from planet_nn.config import from_dict
from planet_nn.data.datasets import make_loader, pair_dataset, synthetic_zone
from planet_nn.errors import ConfigError, DataError
from planet_nn.models.config import PRESETS
from planet_nn.train.config import RunConfig
from planet_nn.train.distill import Teacher, distillation_loss
from planet_nn.train.loop import train
from planet_nn.train.metrics_log import read_jsonl

TEACHER = Path(__file__).resolve().parents[1] / "models" / "v0_tiny"


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def zones():
    return synthetic_zone("train", n_locations=32, seed=0), synthetic_zone("val", n_locations=16, seed=1)


def run_cfg(distill: dict | None, steps: int = 12, **model) -> RunConfig:
    t = {
        "steps": steps,
        "batch_size": 16,
        "lr": 2e-3,
        "warmup_steps": 2,
        "val_every": 100,
        "ckpt_every": 4,
        "log_every": 1,
        "progress": False,
        "device": "cpu",
        "threads": 1,
        "distill": distill,
    }
    m = {**PRESETS["v0_tiny"], "objective": "contrastive", **model}
    return from_dict(RunConfig, {"seed": 3, "model": m, "train": t, "data": {"max_val_pairs": 16}})


def test_the_loss_is_zero_only_where_the_student_ranks_as_the_teacher():
    g = torch.Generator().manual_seed(0)
    q = F.normalize(torch.randn(6, 8, generator=g), dim=1)
    m = F.normalize(torch.randn(9, 8, generator=g), dim=1)
    same = distillation_loss(q, m, q @ m.T, 0.07)
    assert abs(float(same)) < 1e-5
    # a constant shift of a row changes no probability; a changed order does
    assert abs(float(distillation_loss(q, m, q @ m.T + 0.3, 0.07))) < 1e-5
    other = distillation_loss(q, m, (q @ m.T).flip(1), 0.07)
    assert float(other) > 1.0
    # its gradient moves the student toward the teacher's row
    q_var = q.clone().requires_grad_(True)
    loss = distillation_loss(q_var, m, (q @ m.T).flip(1), 0.07)
    loss.backward()
    stepped = F.normalize(q - 0.01 * q_var.grad, dim=1)
    assert float(distillation_loss(stepped, m, (q @ m.T).flip(1), 0.07)) < float(loss.detach())


def test_the_teacher_scores_a_batch_as_the_runtime_scores_it(zones):
    teacher = Teacher(run_cfg({"teacher": str(TEACHER)}).train.distill, 1)
    ds = pair_dataset([zones[0]], "v0", run_cfg(None).data.pairs, (64, 64), seed=0)
    batch = next(iter(make_loader(ds, 8, shuffle=False, seed=0)))
    scores = teacher.scores(batch["query"], batch["map"])
    assert scores.shape == (8, 8) and scores.dtype == torch.float32
    f_q = teacher.scorer.encode_query(batch["query"][2:3].numpy())
    row = teacher.scorer.score_projected(f_q, teacher.scorer.encode_map(batch["map"].numpy()))
    np.testing.assert_allclose(scores[2].numpy(), row, atol=1e-6)
    assert float(scores.abs().max()) <= 1.0 + 1e-5  # cosines


def test_a_distilled_student_moves_toward_its_teacher(tmp_path, zones):
    """Weight 1 against weight 0 (the teacher scores every batch, the loss ignores it), on 16
    fixed pairs: the KL both runs log ends well lower when the student learns it."""
    kd_last = {}
    for weight in (1.0, 0.0):
        cfg = run_cfg({"teacher": str(TEACHER), "weight": weight}, steps=30)
        cfg.data.max_train_pairs = 16
        run = tmp_path / f"w{weight:g}"
        train(cfg, run, zones=zones)
        records = [r for r in read_jsonl(run / "metrics.jsonl") if r["split"] == "train"]
        blend = [weight * r["kd"] + (1 - weight) * r["nce"] for r in records]
        assert [r["loss"] for r in records] == pytest.approx(blend, rel=1e-5)
        kd_last[weight] = float(np.mean([r["kd"] for r in records[-5:]]))
    assert kd_last[1.0] < 0.75 * kd_last[0.0], kd_last  # 0.59x measured


def test_the_blend_and_a_resumed_run(tmp_path, zones):
    cfg = run_cfg({"teacher": str(TEACHER), "weight": 0.25}, steps=6)
    train(cfg, tmp_path / "full", zones=zones)
    train(cfg, tmp_path / "split", zones=zones, stop_at_step=3)
    train(cfg, tmp_path / "split", resume=True, zones=zones)
    full, split = (
        [r for r in read_jsonl(tmp_path / run / "metrics.jsonl") if r["split"] == "train"]
        for run in ("full", "split")
    )
    assert [r["loss"] for r in full] == [r["loss"] for r in split]
    for r in full:
        assert r["loss"] == pytest.approx(0.75 * r["nce"] + 0.25 * r["kd"], rel=1e-5)


def test_refusals(tmp_path):
    with pytest.raises(ConfigError, match="contrastive"):
        run_cfg({"teacher": str(TEACHER)}, objective="classifier")
    with pytest.raises(ConfigError, match="weight"):
        run_cfg({"teacher": str(TEACHER), "weight": 1.5})
    with pytest.raises(ConfigError, match="teacher"):
        run_cfg({"teacher": ""})
    with pytest.raises(DataError, match="no_such_model"):
        Teacher(run_cfg({"teacher": str(tmp_path / "no_such_model")}).train.distill, 1)
    with pytest.raises(ConfigError, match="1-channel inputs, the student 3"):
        Teacher(run_cfg({"teacher": str(TEACHER)}).train.distill, 3)


def test_a_larger_student_hands_the_teacher_its_batch_at_the_teachers_size(tmp_path):
    """A 96 px batch is scored as the runtime scores the same images shrunk to the teacher's
    64 px (OpenCV area filter, as the datasets shrink), and a 96 px student trains with it."""
    big = (
        synthetic_zone("train", n_locations=16, square_px=96, seed=0),
        synthetic_zone("val", n_locations=8, square_px=96, seed=1),
    )
    teacher = Teacher(run_cfg({"teacher": str(TEACHER)}).train.distill, 1)
    ds = pair_dataset([big[0]], "v0", run_cfg(None).data.pairs, (96, 96), seed=0)
    batch = next(iter(make_loader(ds, 4, shuffle=False, seed=0)))
    assert tuple(batch["query"].shape[-2:]) == (96, 96)
    scores = teacher.scores(batch["query"], batch["map"])

    def shrunk(images):
        return np.stack(
            [cv2.resize(im[0].numpy(), (64, 64), interpolation=cv2.INTER_AREA)[None] for im in images]
        )

    enc = teacher.scorer
    row = enc.score_projected(
        enc.encode_query(shrunk(batch["query"][1:2])), enc.encode_map(shrunk(batch["map"]))
    )
    np.testing.assert_allclose(scores[1].numpy(), row, atol=1e-6)
    # not the row of the images' central 64 px: the teacher sees the whole square, shrunk
    crop = enc.score_projected(
        enc.encode_query(batch["query"][1:2, :, 16:80, 16:80].numpy()),
        enc.encode_map(batch["map"][..., 16:80, 16:80].numpy()),
    )
    assert np.abs(crop - row).max() > 1e-3
    run = tmp_path / "r"
    train(run_cfg({"teacher": str(TEACHER)}, steps=3, input_hw=[96, 96]), run, zones=big)
    kd = [r["kd"] for r in read_jsonl(run / "metrics.jsonl") if r["split"] == "train"]
    assert len(kd) == 3 and all(np.isfinite(kd))
