"""Losses of the Siamese matchers: cross-entropy, InfoNCE and the v1 offset loss."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def classifier_loss(logits: torch.Tensor, label: torch.Tensor) -> tuple[torch.Tensor, dict[str, float]]:
    """Cross-entropy on (B, 2) match logits against (B,) long labels (1 = match)."""
    ce = F.cross_entropy(logits.float(), label)
    acc = (logits.argmax(dim=1) == label).float().mean()
    return ce, {"ce": float(ce.detach()), "acc": float(acc)}


def info_nce_loss(
    embed_query: torch.Tensor,
    embed_map: torch.Tensor,
    label: torch.Tensor,
    temperature: float,
    embed_extra: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict[str, float]]:
    """InfoNCE of each matching pair against every other map in the batch.

    embed_query, embed_map: (B, E) L2-normalised embeddings of the batch's pairs; label (B,).
    For every row i with label 1, map i is the positive and all other maps of the batch are
    negatives: the in-batch negatives plus the explicit (hard) negatives, i.e. the maps of the
    label-0 pairs. ``embed_extra`` (M, E): more negative maps for every row, the mined
    negatives that ride with the batch's positives. A batch without any match gives a zero
    loss that still carries a graph.
    """
    maps = embed_map if embed_extra is None else torch.cat([embed_map, embed_extra], dim=0)
    logits = embed_query.float() @ maps.float().T / temperature  # (B, B + M)
    pos = torch.nonzero(label == 1).flatten()
    if pos.numel() == 0:
        zero = logits.sum() * 0.0
        return zero, {"nce": 0.0, "acc": 0.0}
    rows = logits[pos]  # (P, B)
    nce = F.cross_entropy(rows, pos)
    acc = (rows.argmax(dim=1) == pos).float().mean()
    return nce, {"nce": float(nce.detach()), "acc": float(acc)}


def offset_loss(
    offset_m: torch.Tensor, target_m: torch.Tensor, label: torch.Tensor, scale_m: float
) -> tuple[torch.Tensor, dict[str, float]]:
    """Smooth-L1 between (B, 2) predicted and true offsets (metres) over matching pairs only.

    Offsets are divided by ``scale_m`` (the match radius) so the loss is unit-free and its
    quadratic zone covers about one radius. Also reports the mean error in metres and that of
    the zero predictor (``offset_zero_err_m``, the mean true offset: what "no offset head" scores).
    """
    mask = label == 1
    if not bool(mask.any()):
        return offset_m.sum() * 0.0, {"offset_loss": 0.0, "offset_err_m": 0.0, "offset_zero_err_m": 0.0}
    pred, true = offset_m[mask].float(), target_m[mask].float()
    loss = F.smooth_l1_loss(pred / scale_m, true / scale_m)
    err = (pred - true).norm(dim=1).mean()
    return loss, {
        "offset_loss": float(loss.detach()),
        "offset_err_m": float(err.detach()),
        "offset_zero_err_m": float(true.norm(dim=1).mean()),
    }
