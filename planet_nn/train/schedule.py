"""The learning-rate schedule: linear warm-up then cosine decay, as a pure function of the step.

Being pure, it needs no state of its own in a checkpoint beyond the step and its parameters,
and a resumed run gets exactly the rates an unstopped run would have had.
"""

from __future__ import annotations

import math


def lr_at(step: int, base_lr: float, warmup_steps: int, total_steps: int, min_lr: float = 0.0) -> float:
    """Learning rate for optimiser step ``step`` (0-based).

    Steps ``0 .. warmup_steps - 1`` ramp linearly from ``base_lr / warmup_steps`` to
    ``base_lr``; then a half cosine falls from ``base_lr`` to ``min_lr`` at ``total_steps``;
    later steps stay at ``min_lr``.
    """
    if step < warmup_steps:
        return base_lr * (step + 1) / warmup_steps
    if step >= total_steps:
        return min_lr
    span = max(total_steps - warmup_steps, 1)
    progress = (step - warmup_steps) / span
    return min_lr + 0.5 * (base_lr - min_lr) * (1.0 + math.cos(math.pi * progress))
