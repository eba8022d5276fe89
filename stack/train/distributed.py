"""Where training runs: one process on CPU or a GPU, or many under torchrun (DDP).

torchrun sets RANK, LOCAL_RANK and WORLD_SIZE; with a world size above 1 we join the
process group (NCCL on GPUs, gloo on CPU) and each process trains on its slice of
every batch. Rank 0 alone writes metrics and checkpoints.
"""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass

import torch
import torch.distributed as dist

from stack.errors import UserError


@dataclass
class Place:
    device: torch.device
    rank: int = 0
    world: int = 1

    @property
    def main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world > 1

    def describe(self) -> str:
        if self.device.type == "cuda":
            what = torch.cuda.get_device_name(self.device)
        else:
            what = (
                f"CPU ({platform.machine()}, {os.cpu_count()} cores, "
                f"{torch.get_num_threads()} threads)"
            )
        return f"{self.world} x {what}" if self.world > 1 else what

    def barrier(self) -> None:
        if self.distributed:
            dist.barrier()

    def mean(self, values: torch.Tensor) -> torch.Tensor:
        """Average a tensor over processes (for logging)."""
        if self.distributed:
            values = values.clone()
            dist.all_reduce(values)
            values /= self.world
        return values

    def close(self) -> None:
        if self.distributed and dist.is_initialized():
            dist.destroy_process_group()


def _device(name: str, local_rank: int) -> torch.device:
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name.startswith("cuda"):
        if not torch.cuda.is_available():
            raise UserError(f"device '{name}' asked for but no CUDA GPU is usable: use device cpu")
        if name == "cuda":
            name = f"cuda:{local_rank}"
        idx = torch.device(name).index or 0
        if idx >= torch.cuda.device_count():
            raise UserError(f"device '{name}': only {torch.cuda.device_count()} GPU(s) here")
    return torch.device(name)


def setup(device: str) -> Place:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    dev = _device(device, local)
    if dev.type == "cuda":
        torch.cuda.set_device(dev)
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if dev.type == "cuda" else "gloo")
    return Place(dev, rank, world)
