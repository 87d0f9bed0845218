"""torch.distributed set-up for ``torchrun``: one process per device, DDP, rank 0 writes.

``torchrun --nproc_per_node N train.py ...`` sets ``RANK``, ``WORLD_SIZE`` and ``LOCAL_RANK``;
:func:`init_distributed` reads them, picks the device (``cuda:LOCAL_RANK`` or the CPU) and
starts the process group with NCCL on GPUs and gloo on CPUs. Without those variables it is a
single process and touches nothing.
"""

from __future__ import annotations

import dataclasses
import os

import torch
import torch.distributed as dist

from planet_nn.errors import ConfigError


@dataclasses.dataclass
class DistInfo:
    """Where this process stands in the job."""

    rank: int  # global rank
    world_size: int  # number of processes
    local_rank: int  # rank on this machine (picks the GPU)
    device: torch.device  # device this process trains on
    started_group: bool = False  # this module started the process group (and must end it)

    @property
    def is_main(self) -> bool:
        """Rank 0: the only process that writes files."""
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1


def resolve_device(preference: str, local_rank: int = 0) -> torch.device:
    """ "cpu", "cuda" or "auto" -> a torch device; asking for CUDA without one is an error."""
    if preference == "cpu":
        return torch.device("cpu")
    if preference == "cuda" or (preference == "auto" and torch.cuda.is_available()):
        if not torch.cuda.is_available():
            raise ConfigError("train.device is 'cuda' but no CUDA device is available; set train.device=cpu")
        return torch.device("cuda", local_rank)
    return torch.device("cpu")


def init_distributed(preference: str) -> DistInfo:
    """Read torchrun's environment, pick the device and start the process group if needed."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    device = resolve_device(preference, local_rank)
    if device.type == "cuda":
        torch.cuda.set_device(device)
    started = False
    if world_size > 1 and not dist.is_initialized():
        backend = "nccl" if device.type == "cuda" else "gloo"
        dist.init_process_group(backend=backend, rank=rank, world_size=world_size)
        started = True
    return DistInfo(rank, world_size, local_rank, device, started)


def shutdown(info: DistInfo) -> None:
    """End the process group if :func:`init_distributed` started it."""
    if info.started_group and dist.is_initialized():
        dist.destroy_process_group()


def mean_over_ranks(values: dict[str, float], info: DistInfo) -> dict[str, float]:
    """The mean of each float over all ranks (identity for one process)."""
    if not info.distributed or not values:
        return values
    keys = sorted(values)
    t = torch.tensor([float(values[k]) for k in keys], dtype=torch.float64, device=info.device)
    dist.all_reduce(t, op=dist.ReduceOp.SUM)
    t /= info.world_size
    return dict(zip(keys, t.tolist(), strict=True))


def barrier(info: DistInfo) -> None:
    if info.distributed:
        dist.barrier()
