"""Several processes or GPUs through PyTorch DDP (layer 2, torch only).

Launch with ``torchrun --nproc_per_node N -m scdepth_mini train ...``: torchrun sets
``RANK``, ``WORLD_SIZE`` and ``LOCAL_RANK``; :func:`setup` then joins the process group
(gloo on the CPU, nccl on GPUs). Every rank takes its slice of each global batch; DDP
averages the gradients, so all ranks hold the same weights after every step. A plain
``python`` run is a world of one and touches nothing.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class World:
    """rank (0..size-1), size (number of processes), local_rank (GPU index on this host)."""
    rank: int = 0
    size: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def resolve_device(name: str) -> torch.device:
    """"auto" picks CUDA when available; "cuda" without a GPU is a clear error."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device: 'cuda' was requested but no CUDA device is available; use 'cpu' or 'auto'")
    return torch.device(name)


def setup(device: torch.device) -> tuple[World, torch.device]:
    """Join the process group when launched by torchrun; returns the world and this rank's device."""
    size = int(os.environ.get("WORLD_SIZE", "1"))
    if size == 1:
        return World(), device
    world = World(int(os.environ["RANK"]), size, int(os.environ.get("LOCAL_RANK", "0")))
    if device.type == "cuda":
        device = torch.device("cuda", world.local_rank)
        torch.cuda.set_device(device)
    if not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return world, device


def shard(indices: list[int], world: World) -> list[int]:
    """This rank's part of a global batch: every ``size``-th item from ``rank``."""
    if len(indices) % world.size:
        raise ValueError(f"batch_size: expected a multiple of the {world.size} processes, got {len(indices)}")
    return indices[world.rank::world.size]


def wrap(module: torch.nn.Module, world: World, device: torch.device) -> torch.nn.Module:
    """DistributedDataParallel around ``module`` in a world of several, else the module itself."""
    if world.size == 1:
        return module
    ids = [device.index] if device.type == "cuda" else None
    return torch.nn.parallel.DistributedDataParallel(module, device_ids=ids)


def mean_over_ranks(values: dict[str, float], world: World, device: torch.device) -> dict[str, float]:
    """Average a dict of floats over the ranks (for logging the same numbers everywhere)."""
    if world.size == 1:
        return values
    t = torch.tensor(list(values.values()), device=device, dtype=torch.float64)
    dist.all_reduce(t)
    return dict(zip(values, (t / world.size).tolist()))


def barrier(world: World) -> None:
    if world.size > 1:
        dist.barrier()


def teardown(world: World) -> None:
    """Leave the process group (at the end of a torchrun run)."""
    if world.size > 1 and dist.is_initialized():
        dist.destroy_process_group()
