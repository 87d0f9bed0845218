"""Distillation: a v0 student learns the in-batch score rows of an exported teacher.

The teacher is any exported v0 folder, an ensemble included (``train.distill.teacher``),
opened with the rover-side runtime (:func:`planet_nn.search.ensemble.open_exported`), so a
teacher is exactly what the evaluation measured. For each training batch it scores every
query against every map of the batch (the maps of the InfoNCE rows, mined negatives
included): a (B, B + M) matrix of its match scores, the weighted mean of the members'
cosines for an ensemble of contrastive models. The student's loss is

    (1 - weight) * InfoNCE  +  weight * KL(softmax(S_teacher / T) || softmax(S_student / T))

over every row, not only the positives' rows: how a query ranks the batch's wrong maps is
what an ensemble knows better than one network (Hinton et al. 2015, "dark knowledge"). T is
``train.distill.temperature``, by default the student's own InfoNCE temperature, so both
terms compare logits on one scale.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from planet_nn.data.datasets import resize_stack
from planet_nn.errors import ConfigError
from planet_nn.train.config import DistillConfig


class Teacher:
    """An exported model scoring batches: ``scores(query, maps)`` -> (B, N) CPU float32 tensor."""

    def __init__(self, cfg: DistillConfig, in_channels: int) -> None:
        from planet_nn.search.ensemble import open_exported

        self.scorer: Any = open_exported(cfg.teacher, threads=cfg.threads)
        channels = int(self.scorer.in_channels)
        if channels != in_channels:
            raise ConfigError(
                f"train.distill.teacher {cfg.teacher} takes {channels}-channel inputs, the student "
                f"{in_channels}; distil between models of one input kind"
            )
        if self.scorer.has_offset:
            raise ConfigError(f"train.distill.teacher {cfg.teacher} is a v1 model; distil v0 into v0")
        # (H, W) the teacher's inputs; a student of another size hands it the batch resized,
        # so a larger student can learn from a teacher trained and measured at its own size
        self.input_hw = tuple(int(v) for v in self.scorer.input_hw)

    def _teacher_inputs(self, images: torch.Tensor) -> np.ndarray:
        """(B, C, h, w) in [0, 1] -> (B, C, H, W) float32 at the teacher's input size, resized as the
        datasets resize their squares (data.datasets.resize_stack)."""
        arr = images.detach().float().cpu().numpy()
        if tuple(arr.shape[-2:]) == self.input_hw:
            return arr
        return np.stack([resize_stack(im, self.input_hw) for im in arr])

    def scores(self, query: torch.Tensor, maps: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) queries, (N, C, H, W) maps in [0, 1] -> (B, N) teacher scores (CPU float32);
        any H, W: the teacher sees them at its own input size."""
        f_q = self.scorer.encode_query(self._teacher_inputs(query))
        p_map = self.scorer.encode_map(self._teacher_inputs(maps))
        rows = [self.scorer.score_projected(f_q[i], p_map) for i in range(len(f_q))]
        return torch.from_numpy(np.stack(rows).astype(np.float32))


def distillation_loss(
    embed_query: torch.Tensor, embed_maps: torch.Tensor, teacher_scores: torch.Tensor, temperature: float
) -> torch.Tensor:
    """KL(teacher row || student row), mean over the B rows.

    embed_query (B, E), embed_maps (N, E): the student's L2-normalised embeddings; teacher_scores
    (B, N) on the same maps in the same order.
    """
    student = embed_query.float() @ embed_maps.float().T / temperature
    target = F.softmax(teacher_scores.to(student.device).float() / temperature, dim=1)
    return F.kl_div(F.log_softmax(student, dim=1), target, reduction="batchmean")


def blend(
    hard_loss: torch.Tensor,
    metrics: dict[str, float],
    outputs: dict[str, torch.Tensor],
    teacher_scores: torch.Tensor,
    cfg: DistillConfig,
    model_temperature: float,
) -> tuple[torch.Tensor, dict[str, float]]:
    """The student's loss from its InfoNCE loss and the teacher's (B, B + M) scores, with ``kd``
    (the KL term) added to the metrics and ``loss`` set to the blend."""
    maps = outputs["embed_map"]
    if "embed_hard" in outputs:
        maps = torch.cat([maps, outputs["embed_hard"]], dim=0)
    temperature = cfg.temperature or model_temperature
    kd = distillation_loss(outputs["embed_query"], maps, teacher_scores, temperature)
    loss = (1.0 - cfg.weight) * hard_loss + cfg.weight * kd
    return loss, {**metrics, "kd": float(kd.detach()), "loss": float(loss.detach())}
