"""In-notebook feedback: ``check(question_id, fn)`` and ``answer_or_reference``.

``check`` runs the question's public cases through the student's function and through the
library's reference, compares them (:mod:`scdepth_mini.course.compare`) and prints one line
per case, the largest error and the hint. It never raises: an exception in the student's
code, a wrong return type or a case running past its time limit is a failed case, and a
function that still raises ``NotImplementedError`` is "not attempted".

This is feedback, not grading: the grader never trusts anything computed in the student's
kernel (see :mod:`scdepth_mini.course.grade`).
"""
from __future__ import annotations

import contextlib
import math
import signal
import threading
import traceback
from dataclasses import dataclass
from typing import Any, Callable

from scdepth_mini.course.compare import CaseResult, compare, flatten
from scdepth_mini.course.registry import Question, get_question

STATUSES = ("passed", "failed", "not attempted")


class CaseTimeout(Exception):
    """A case ran past its time limit."""


@dataclass(frozen=True)
class CheckResult:
    """What ``check`` found: status is one of STATUSES; cases holds one CaseResult per case."""
    question: str
    status: str
    passed: int
    total: int
    max_error: float
    cases: tuple[CaseResult, ...]

    @property
    def ok(self) -> bool:
        return self.status == "passed"

    def __repr__(self) -> str:
        return f"CheckResult({self.question}: {self.status}, {self.passed}/{self.total})"


@contextlib.contextmanager
def limit_time(seconds: float):
    """Raise CaseTimeout in the block after ``seconds`` (main thread only; elsewhere no limit)."""
    if seconds <= 0 or threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_alarm(signum, frame):
        raise CaseTimeout(f"ran past the time limit of {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds, 0.5)  # re-fires if the first one is swallowed
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def call_student(fn: Callable[..., Any], kwargs: dict, seconds: float) -> tuple[str, Any]:
    """Run ``fn(**kwargs)`` under a time limit: ("ok", result), ("not attempted", None),
    ("timeout", message) or ("error", message). Never raises (except KeyboardInterrupt)."""
    try:
        with limit_time(seconds):
            return "ok", fn(**clone(kwargs))
    except NotImplementedError:
        return "not attempted", None
    except CaseTimeout as exc:
        return "timeout", str(exc)
    except Exception as exc:  # the student's bug, reported as a failed case
        frame = traceback.extract_tb(exc.__traceback__)[-1]
        return "error", f"{type(exc).__name__}: {exc} (line {frame.lineno} of {frame.name})"


def clone(kwargs: dict) -> dict:
    """A copy of the inputs whose tensors the student may modify in place without harm."""
    return {k: v.clone() if hasattr(v, "clone") else v for k, v in kwargs.items()}


def run_case(q: Question, fn: Callable[..., Any], kwargs: dict, seconds: float) -> tuple[str, CaseResult]:
    """One case: the status from :func:`call_student` and the comparison with the reference."""
    status, got = call_student(fn, kwargs, seconds)
    if status != "ok":
        return status, CaseResult(False, float("inf"), got or status)
    want = flatten(q.reference(**clone(kwargs)))
    ignore = None if q.ignore is None else flatten(q.ignore(**clone(kwargs)))[""]
    try:
        leaves = flatten(got)
    except TypeError as exc:
        return "ok", CaseResult(False, float("inf"), f"returned something that is not an answer: {exc}")
    return "ok", compare(leaves, want, q.rtol, q.atol, ignore)


def evaluate(q: Question, fn: Callable[..., Any], seconds: float) -> CheckResult:
    """Run every public case of ``q``; stop after the first timeout or not-attempted case."""
    cases: list[CaseResult] = []
    statuses: list[str] = []
    for kwargs in q.public_cases():
        status, result = run_case(q, fn, kwargs, seconds)
        cases.append(result)
        statuses.append(status)
        if status in ("timeout", "not attempted"):
            break
    passed = sum(c.passed for c in cases)
    total = len(q.public_cases())
    if statuses and statuses[0] == "not attempted":
        status = "not attempted"
    else:
        status = "passed" if passed == total else "failed"
    return CheckResult(q.id, status, passed, total, max(c.max_error for c in cases), tuple(cases))


def report(result: CheckResult, hint: str) -> str:
    """The text check() prints."""
    if result.status == "not attempted":
        return f"{result.question}: not attempted (the function still raises NotImplementedError)"
    head = f"{result.question}: {result.passed}/{result.total} cases passed"
    lines = [head + (" ✓" if result.ok else "")]
    for i, case in enumerate(result.cases):
        mark = "pass" if case.passed else "FAIL"
        error = f"  largest error {case.max_error:.3g}" if math.isfinite(case.max_error) else ""
        lines.append(f"  case {i}: {mark}{error}" + ("" if case.passed else f"  {case.message}"))
    if not result.ok:
        lines.append(f"  hint: {hint}")
    return "\n".join(lines)


def check(question_id: str, fn: Callable[..., Any], quiet: bool = False,
          time_limit: "float | None" = None) -> CheckResult:
    """Check a student's function against the library on the public cases; prints a report.

    Args: question_id: e.g. "unproject"; fn: the student's function; quiet: print nothing;
        time_limit: seconds per case (default: the question's, 10 s).
    Returns: CheckResult (status "passed", "failed" or "not attempted"). Never raises.
    """
    try:
        q = get_question(question_id)
        result = evaluate(q, fn, q.time_limit if time_limit is None else time_limit)
        text = report(result, q.hint)
    except Exception as exc:  # an unknown id, or a broken question: still never crash the notebook
        result = CheckResult(str(question_id), "failed", 0, 0, float("inf"), ())
        text = f"{question_id}: cannot check: {type(exc).__name__}: {exc}"
    if not quiet:
        print(text)
    return result


def answer_or_reference(question_id: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` when it passes the public cases, else the library's reference (and says so).

    Cells after an exercise use this so that they keep working while the student is stuck.
    """
    result = check(question_id, fn, quiet=True)
    if result.ok:
        print(f"{question_id}: using your function")
        return fn
    print(f"{question_id}: your function is {result.status}; using the library's reference instead")
    return get_question(question_id).reference
