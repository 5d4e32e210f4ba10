"""Random inputs shared by the question files (each from a ``torch.Generator``)."""
from __future__ import annotations

import torch


def generator(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(int(seed))


def uniform(g: torch.Generator, shape, low: float = 0.0, high: float = 1.0,
            dtype=torch.float32) -> torch.Tensor:
    """Uniform samples in [low, high) of the given shape."""
    return (low + (high - low) * torch.rand(shape, generator=g, dtype=torch.float64)).to(dtype)


def size(g: torch.Generator, low: int, high: int) -> int:
    """An integer in [low, high]."""
    return int(torch.randint(low, high + 1, (1,), generator=g))


def intrinsics(g: torch.Generator, batch: int, height: int, width: int, dtype=torch.float32) -> torch.Tensor:
    """Plausible pinhole intrinsics (B,3,3): focal ≈ image width, principal point near the centre."""
    f = uniform(g, (batch, 2), 0.8, 1.2, torch.float64) * width
    c = torch.stack([uniform(g, (batch,), 0.4, 0.6, torch.float64) * (width - 1),
                     uniform(g, (batch,), 0.4, 0.6, torch.float64) * (height - 1)], 1)
    K = torch.zeros(batch, 3, 3, dtype=torch.float64)
    K[:, 0, 0], K[:, 1, 1], K[:, 0, 2], K[:, 1, 2], K[:, 2, 2] = f[:, 0], f[:, 1], c[:, 0], c[:, 1], 1.0
    return K.to(dtype)


def small_pose(g: torch.Generator, batch: int, rot: float = 0.05, trans: float = 0.1,
               dtype=torch.float32) -> torch.Tensor:
    """Euler pose vectors (B,6) of a small camera motion: |t| ≲ trans metres, |r| ≲ rot radians."""
    return torch.cat([uniform(g, (batch, 3), -trans, trans, dtype), uniform(g, (batch, 3), -rot, rot, dtype)], 1)
