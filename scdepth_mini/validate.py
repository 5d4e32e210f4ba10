"""Argument checks shared by every layer (layer 0, imports torch only).

Each check raises ``TypeError`` (wrong type or dtype) or ``ValueError`` (wrong rank,
shape or value) with a message that names the argument, says what was expected and
what came, e.g. ``depth_tgt: expected shape (B,1,H,W), got (4, 128, 416)``.
"""
from __future__ import annotations

from typing import Sequence

import torch

Dims = Sequence["int | str | None"]


def _fmt(dims: Dims) -> str:
    return "(" + ",".join("?" if d is None else str(d) for d in dims) + ")"


def tensor(name: str, x, dims: Dims, *, floating: bool = True) -> dict[str, int]:
    """Check that ``x`` is a tensor whose shape matches ``dims``.

    ``dims`` holds ints (exact size), strings (named sizes that must agree with each
    other, e.g. ``("B", 1, "H", "W")``) or None (anything). Returns the named sizes.
    """
    if not isinstance(x, torch.Tensor):
        raise TypeError(f"{name}: expected a torch.Tensor of shape {_fmt(dims)}, got {type(x).__name__}")
    if floating and not x.is_floating_point():
        raise TypeError(f"{name}: expected a floating-point tensor, got dtype {x.dtype}")
    if x.dim() != len(dims):
        raise ValueError(f"{name}: expected shape {_fmt(dims)} (rank {len(dims)}), got {tuple(x.shape)}")
    named: dict[str, int] = {}
    for want, got in zip(dims, x.shape):
        if isinstance(want, int) and want != got or isinstance(want, str) and named.setdefault(want, got) != got:
            raise ValueError(f"{name}: expected shape {_fmt(dims)}, got {tuple(x.shape)}")
    return named


def same_kind(ref_name: str, ref: torch.Tensor, **others: "torch.Tensor | None") -> None:
    """Check that every tensor in ``others`` shares ``ref``'s device and dtype."""
    for name, x in others.items():
        if x is None:
            continue
        if x.device != ref.device:
            raise ValueError(f"{name}: expected device {ref.device} (as {ref_name}), got {x.device}")
        if x.dtype != ref.dtype:
            raise TypeError(f"{name}: expected dtype {ref.dtype} (as {ref_name}), got {x.dtype}")


def same_size(name: str, got: int, want: int, what: str, ref_name: str) -> None:
    """Check that a size of ``name`` equals the matching size of ``ref_name``."""
    if got != want:
        raise ValueError(f"{name}: expected {what} {want} (as {ref_name}), got {got}")


def positive_finite(name: str, x: torch.Tensor) -> None:
    """Check that every value of ``x`` is finite and strictly positive (e.g. a depth map)."""
    if not torch.isfinite(x).all():
        raise ValueError(f"{name}: expected finite values, got {int((~torch.isfinite(x)).sum())} non-finite")
    if not (x > 0).all():
        raise ValueError(f"{name}: expected values > 0, got minimum {float(x.min()):.4g}")


def positive_number(name: str, value, also: str = "") -> None:
    """Check that ``value`` is a finite int or float > 0 (not a bool, a string or a tensor);
    ``also`` is added to the message's expectation (e.g. " or None (off)")."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < float("inf"):
        raise ValueError(f"{name}: expected a finite number > 0{also}, got {value!r}")


def choice(name: str, value, allowed: Sequence) -> None:
    """Check that ``value`` is one of ``allowed``."""
    if value not in allowed:
        raise ValueError(f"{name}: expected one of {list(allowed)}, got {value!r}")


def flag(name: str, value) -> None:
    """Check that ``value`` is a bool (not 1, "yes" or None)."""
    if not isinstance(value, bool):
        raise ValueError(f"{name}: expected True or False, got {value!r}")
