"""Turn results into named arrays and compare them with tolerances (no torch needed).

A result (a tensor, an array, a number, or tuples / lists / dicts / dataclasses of them) is
flattened to ``{path: numpy array}``: ``""`` for a bare tensor, ``"[0]"``, ``"[1]"`` for a
tuple, ``".img"`` for a dataclass field. The grader's own process flattens the reference;
the student's kernel sends only such arrays back, so nothing it computes is trusted.

A case passes when every path of the reference is present, shapes are equal, no value is
NaN or infinite where the reference is finite, and ``|got − want| <= atol + rtol·|want|``
everywhere except where the question's ignore mask says so.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

MAX_LEAVES = 64  # a result with more parts than this is not an answer to any question


@dataclass(frozen=True)
class CaseResult:
    """The outcome of one case: passed, the largest error (inf when not comparable), why."""
    passed: bool
    max_error: float
    message: str


def to_array(x) -> np.ndarray:
    """A tensor / array / number as a float64 (or bool) numpy array; TypeError otherwise."""
    if hasattr(x, "detach") and hasattr(x, "cpu"):  # a torch tensor, without importing torch
        x = x.detach().cpu().numpy()
    if isinstance(x, (bool, int, float, np.number, np.bool_)):
        x = np.asarray(x)
    if not isinstance(x, np.ndarray):
        raise TypeError(f"expected a tensor, array or number, got {type(x).__name__}")
    return x.astype(bool) if x.dtype == bool else x.astype(np.float64)


def flatten(result, prefix: str = "") -> dict[str, np.ndarray]:
    """``{path: array}`` for a result; see the module docstring. None becomes no entry."""
    if result is None:
        return {}
    if dataclasses.is_dataclass(result) and not isinstance(result, type):
        parts = [(f".{f.name}", getattr(result, f.name)) for f in dataclasses.fields(result)]
    elif isinstance(result, (tuple, list)):
        parts = [(f"[{i}]", v) for i, v in enumerate(result)]
    elif isinstance(result, dict):
        parts = [(f"[{k}]", v) for k, v in result.items()]
    else:
        return {prefix: to_array(result)}
    out: dict[str, np.ndarray] = {}
    for name, value in parts:
        out.update(flatten(value, prefix + name))
        if len(out) > MAX_LEAVES:
            raise TypeError(f"expected a result with at most {MAX_LEAVES} parts")
    return out


def describe(leaves: dict[str, np.ndarray]) -> str:
    """'(2,3,4,5)' for a single array, '[0] (2,3,4,5), [1] (2,1,4,5)' for several."""
    shape = lambda a: "(" + ",".join(map(str, a.shape)) + ")"
    if list(leaves) == [""]:
        return shape(leaves[""])
    return ", ".join(f"{k} {shape(v)}" for k, v in leaves.items()) or "nothing"


def compare(got: dict[str, np.ndarray], want: dict[str, np.ndarray], rtol: float, atol: float,
            ignore: "np.ndarray | None" = None) -> CaseResult:
    """Compare flattened results (see the module docstring); never raises."""
    if set(got) != set(want):
        return CaseResult(False, float("inf"), f"returned {describe(got)}, expected {describe(want)}")
    worst, messages = 0.0, []
    for key, w in want.items():
        g = got[key]
        label = f"{key} " if key else ""
        if g.shape != w.shape:
            return CaseResult(False, float("inf"), f"{label}shape {describe({'': g})}, expected {describe({'': w})}")
        g, w = g.astype(np.float64), w.astype(np.float64)
        keep = np.ones(w.shape, bool)
        if ignore is not None:
            try:
                keep = ~np.broadcast_to(ignore, w.shape)
            except ValueError:
                pass
        bad_nan = keep & ~np.isfinite(g) & np.isfinite(w)
        if bad_nan.any():
            return CaseResult(False, float("inf"), f"{label}has {int(bad_nan.sum())} NaN/inf values")
        err = np.where(keep & np.isfinite(w), np.abs(g - w), 0.0)
        worst = max(worst, float(err.max(initial=0.0)))
        wrong = err > atol + rtol * np.abs(np.where(np.isfinite(w), w, 0.0))
        if wrong.any():
            messages.append(f"{label}{int(wrong.sum())} of {wrong.size} values off")
    if messages:
        return CaseResult(False, worst, "; ".join(messages))
    return CaseResult(True, worst, "ok")
