"""Kernel side of grading: evaluate one student function on the grader's inputs.

The grader sends a cell that calls :func:`run_question` inside the student's kernel. It
reads the inputs (a pickle the grader wrote), calls the student's function on each under a
time limit, and writes plain data back: ``<out>.npz`` (float64/bool arrays only, named
``"<case>|<path>"``) and ``<out>.json`` (a status per case). Nothing here decides a grade:
the grader compares these arrays with references computed in its own process, so code in
the kernel that patches this module, ``check`` or numpy gains nothing.
"""
from __future__ import annotations

import json
import pickle

import numpy as np

from scdepth_mini.course.checks import call_student
from scdepth_mini.course.compare import flatten

MAX_MESSAGE = 400


def evaluate_cases(fn, cases: list[dict], seconds: float) -> tuple[list[dict], dict[str, np.ndarray]]:
    """Statuses (one dict per case) and the flattened results of ``fn`` on ``cases``.

    After a timeout or a NotImplementedError the remaining cases are skipped.
    """
    statuses: list[dict] = []
    arrays: dict[str, np.ndarray] = {}
    stop = None
    for index, kwargs in enumerate(cases):
        if stop:
            statuses.append({"status": stop, "message": f"skipped: {stop} on an earlier case"})
            continue
        status, out = call_student(fn, kwargs, seconds)
        stop = status if status in ("timeout", "not attempted") else None
        if status != "ok":
            statuses.append({"status": status, "message": str(out or status)[:MAX_MESSAGE]})
            continue
        try:
            leaves = flatten(out)
        except TypeError as exc:
            statuses.append({"status": "error", "message": f"returned something that is not an answer: {exc}"})
            continue
        arrays.update({f"{index}|{key}": value for key, value in leaves.items()})
        statuses.append({"status": "ok", "keys": list(leaves)})
    return statuses, arrays


def run_question(namespace: dict, function: str, cases_path: str, out_prefix: str, seconds: float) -> None:
    """Evaluate ``namespace[function]`` on the pickled cases; write out_prefix.npz and .json."""
    with open(cases_path, "rb") as f:
        cases = pickle.load(f)
    fn = namespace.get(function)
    if not callable(fn):
        statuses, arrays = [{"status": "not defined", "message": f"no function {function}"}] * len(cases), {}
    else:
        statuses, arrays = evaluate_cases(fn, cases, seconds)
    np.savez(out_prefix + ".npz", **arrays)
    with open(out_prefix + ".json", "w", encoding="utf-8") as f:
        json.dump({"function": function, "cases": statuses}, f)


def cell_source(function: str, cases_path: str, out_prefix: str, seconds: float) -> str:
    """The code cell the grader runs in the student's kernel for one question."""
    return ("from scdepth_mini.course.harness import run_question as _scdepth_run\n"
            f"_scdepth_run(get_ipython().user_ns, {function!r}, {cases_path!r}, {out_prefix!r}, {seconds!r})\n"
            "del _scdepth_run")
