"""Inputs of the metrics: numpy arrays or tensors, as float64 CPU tensors."""
from __future__ import annotations

import numpy as np
import torch


def as_float64(name: str, x, what: str = "values") -> torch.Tensor:
    """A real numpy array or tensor (any shape) as a detached float64 CPU tensor."""
    if isinstance(x, np.ndarray):
        x = torch.from_numpy(np.ascontiguousarray(x))  # negative strides (flips) too
    if not isinstance(x, torch.Tensor):
        raise TypeError(f"{name}: expected a torch.Tensor or numpy array, got {type(x).__name__}")
    if x.dtype == torch.bool or x.is_complex():
        raise TypeError(f"{name}: expected real {what}, got dtype {x.dtype}")
    return x.detach().to("cpu", torch.float64)
