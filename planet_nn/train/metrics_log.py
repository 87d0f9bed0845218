"""Training metrics: an append-only JSONL log and the validation figures (accuracy, ROC AUC).

``metrics.jsonl`` holds one JSON object per line: ``{"step": int, "split": "train" | "val",
...floats}``. On resume the log is cut back (atomically) to the checkpoint's step, so a
resumed run's log reads exactly like an unstopped run's.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.fileio import atomic_open


def read_jsonl(path: str | os.PathLike) -> list[dict[str, Any]]:
    """Every record of a JSONL file (a torn last line, from a killed writer, is skipped)."""
    records = []
    path = Path(path)
    if not path.is_file():
        return records
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


class MetricsLog:
    """Appends records to ``path``; a no-op when ``enabled`` is False (ranks other than 0)."""

    def __init__(
        self, path: str | os.PathLike, enabled: bool = True, keep_until_step: int | None = None
    ) -> None:
        self.path, self.enabled = Path(path), enabled
        if not enabled:
            return
        kept = (
            []
            if keep_until_step is None
            else [r for r in read_jsonl(self.path) if r["step"] <= keep_until_step]
        )
        with atomic_open(self.path, "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in kept)

    def write(self, record: dict[str, Any]) -> None:
        if not self.enabled:
            return
        clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in record.items()}
        with open(self.path, "a") as f:
            f.write(json.dumps(clean) + "\n")


def roc_auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the ROC curve of (N,) scores (higher = match) for (N,) 0/1 labels.

    The Mann-Whitney form: the probability that a random match outscores a random
    non-match, ties counting one half. NaN when one class is absent.
    """
    scores = np.asarray(scores, dtype=np.float64)
    labels = np.asarray(labels).astype(bool)
    n_pos, n_neg = int(labels.sum()), int((~labels).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    order = np.argsort(scores, kind="mergesort")
    sorted_scores = scores[order]
    _, first, counts = np.unique(sorted_scores, return_index=True, return_counts=True)
    mean_rank = first + (counts + 1) / 2.0  # 1-based average rank of each tie group
    ranks = np.empty(len(scores))
    ranks[order] = np.repeat(mean_rank, counts)
    return float((ranks[labels].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def accuracy(scores: np.ndarray, labels: np.ndarray, threshold: float = 0.0) -> float:
    """Fraction of pairs whose ``score > threshold`` agrees with the label."""
    scores, labels = np.asarray(scores), np.asarray(labels).astype(bool)
    return float(((scores > threshold) == labels).mean()) if len(labels) else float("nan")
