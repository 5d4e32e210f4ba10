"""Run one submission notebook and evaluate its functions: ``python -m scdepth_mini.course.worker JOB.json``.

The grader starts one worker process per notebook. The worker executes the notebook's code
cells in a fresh kernel (:class:`~scdepth_mini.course.kernel.KernelSession`) under the
notebook's time limit, then runs one harness cell per question (inputs from the grader's
pickle, outputs as arrays). A cell that kills the kernel (``os._exit``, a segfault) or that
cannot be interrupted costs only itself: the kernel is restarted, the cells that worked are
replayed, and the worker goes on. It writes ``run.json`` (what happened to each cell and
question) and copies each question's outputs into ``results/`` as soon as they exist.

JOB.json: notebook, workdir, results, kernel, memory_mb, timeout_notebook, timeout_question,
questions (a list of {id, function, cases, count}).
"""
from __future__ import annotations

import json
import os
import shutil
import sys
import time
from pathlib import Path

import nbformat

from scdepth_mini.course.harness import cell_source
from scdepth_mini.course.kernel import KernelSession
from scdepth_mini.course.static import parse_notebook

MAX_RESTARTS = 3
REPLAY_SLACK = 10.0  # seconds on top of twice a cell's first run time when it is replayed


class Runner:
    """The kernel of one notebook, restarted (and replayed) when it dies or hangs."""

    def __init__(self, job: dict):
        self.job, self.replay, self.restarts, self.session = job, [], 0, None
        self.pid_file = Path(job["results"]) / "kernel.pid"

    def start(self) -> None:
        self.session = KernelSession(self.job["kernel"], self.job["workdir"], self.job["memory_mb"]).__enter__()
        self.pid_file.write_text(str(self.session.pid or ""))
        for source, seconds in self.replay:
            self.session.run(source, 2 * seconds + REPLAY_SLACK)

    def stop(self) -> None:
        if self.session is not None:
            self.session.__exit__(None, None, None)
            self.session = None

    def run(self, source: str, seconds: float, keep: bool) -> dict:
        """Run one cell; on a dead or stuck kernel restart it. Returns a log entry."""
        if self.session is None:
            return {"status": "skipped", "message": "the kernel kept dying"}
        start = time.monotonic()
        outcome = self.session.run(source, seconds)
        took = time.monotonic() - start
        if outcome.status == "ok" and keep:
            self.replay.append((source, took))
        if outcome.status == "dead" or (outcome.status == "timeout" and not self.session.responsive()):
            self.stop()
            self.restarts += 1
            if self.restarts <= MAX_RESTARTS:
                try:
                    self.start()
                except Exception:  # a kernel that will not start again: the rest is skipped
                    self.stop()
        return {"status": outcome.status, "message": outcome.describe(), "seconds": round(took, 2)}


def code_cells(nb) -> list[tuple[int, str]]:
    """(index, source) of every code cell that parses (the others are reported, not run)."""
    trees, _ = parse_notebook(nb)
    parsed = {index for index, _ in trees}
    return [(i, c.source) for i, c in enumerate(nb.cells) if c.cell_type == "code" and i in parsed]


def run_job(job: dict) -> dict:
    """Execute the notebook, then every question; returns (and keeps writing) the run log."""
    results = Path(job["results"])
    log: dict = {"cells": [], "questions": {}, "finished": False}
    nb = nbformat.read(job["notebook"], as_version=4)
    runner = Runner(job)
    runner.start()
    try:
        deadline = time.monotonic() + job["timeout_notebook"]
        for index, source in code_cells(nb):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                log["cells"].append({"cell": index, "status": "skipped", "message": "notebook time limit"})
                continue
            log["cells"].append({"cell": index, **runner.run(source, remaining, keep=True)})
        for q in job["questions"]:
            prefix = str(Path(job["workdir"]) / f"out_{q['id']}")
            seconds = q["count"] * job["timeout_question"] + REPLAY_SLACK
            entry = runner.run(cell_source(q["function"], q["cases"], prefix, job["timeout_question"]), seconds, keep=False)
            for suffix in (".json", ".npz"):  # out of the kernel's folder at once
                if os.path.exists(prefix + suffix):
                    shutil.move(prefix + suffix, results / f"{q['id']}{suffix}")
            log["questions"][q["id"]] = entry
            (results / "run.json").write_text(json.dumps(log))
    finally:
        runner.stop()
    log["restarts"], log["finished"] = runner.restarts, True
    (results / "run.json").write_text(json.dumps(log))
    return log


def main(argv: "list[str] | None" = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    job = json.loads(Path(argv[0]).read_text(encoding="utf-8"))
    run_job(job)
    return 0


if __name__ == "__main__":
    sys.exit(main())
