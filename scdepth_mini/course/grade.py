"""Grade a folder of submissions: ``scdepth-mini grade SUBMISSIONS/ --out grades.csv``.

A student is a top-level ``<id>.ipynb`` or a top-level folder ``<id>/`` of notebooks. For
each notebook (in parallel, ``jobs`` at a time) the grader

1. reads its source with ``ast`` (:mod:`scdepth_mini.course.static`): which of its chapter's
   functions it defines, answers that call the library's own implementation, tampering;
2. runs it in a worker process with its own kernel (:mod:`scdepth_mini.course.worker`):
   the notebook under a time limit and a memory cap, then each question's function on the
   secret inputs, whose outputs come back as plain arrays;
3. compares those arrays in this process with references it computed itself.

A broken, looping, crashing or tampering notebook costs only its own points: every
submission gets a row. Points per question = points × (cases passed / cases); answers that
call the library score 0; a notebook that tampers with the machinery has its points
withheld (and flagged) for the instructor to review.
"""
from __future__ import annotations

import concurrent.futures
import contextlib
import json
import os
import pickle
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import nbformat
import numpy as np

from scdepth_mini.course import static
from scdepth_mini.course.checks import clone
from scdepth_mini.course.compare import compare, flatten
from scdepth_mini.course.registry import Question, chapter_questions, load_questions
from scdepth_mini.course.release import chapter_of

MAX_OUTPUT_BYTES = 256 * 2 ** 20


@dataclass(frozen=True)
class Options:
    """Limits of one grading run (seconds, MiB) and the secret that draws the hidden cases."""
    timeout_notebook: float = 300.0
    timeout_question: float = 20.0
    memory_mb: int = 4096
    kernel: str = "scdepth-mini"
    secret: int = 0
    jobs: int = 1


@dataclass
class Prepared:
    """A question's secret cases (pickled for the kernel) and the grader's own references."""
    question: Question
    cases_path: str
    wants: list
    ignores: list


@dataclass
class QuestionResult:
    id: str
    points: float
    max_points: float
    status: str
    notebook: str = ""
    cases: list = field(default_factory=list)
    flags: list = field(default_factory=list)


@dataclass
class NotebookResult:
    path: str
    chapter: "str | None"
    questions: dict
    notes: list
    flags: list


def find_submissions(folder: Path) -> dict[str, list[Path]]:
    """{student id: notebooks}: top-level notebooks and top-level folders of notebooks."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"SUBMISSIONS: folder not found: {folder}")
    out: dict[str, list[Path]] = {}
    for entry in sorted(folder.iterdir()):
        if entry.is_file() and entry.suffix == ".ipynb":
            out[entry.stem] = [entry]
        elif entry.is_dir() and not entry.name.startswith("."):
            notebooks = sorted(p for p in entry.rglob("*.ipynb") if ".ipynb_checkpoints" not in p.parts)
            if notebooks:
                out[entry.name] = notebooks
    if not out:
        raise ValueError(f"SUBMISSIONS: no .ipynb notebooks in {folder} (nor in its sub-folders)")
    return out


def prepare(questions: list[Question], secret: int, tmp: Path) -> dict[str, Prepared]:
    """Draw every question's secret cases, pickle them and compute the references here."""
    out = {}
    for q in questions:
        cases = q.secret_cases(secret)
        path = tmp / f"cases_{q.id}.pkl"
        path.write_bytes(pickle.dumps(cases))
        wants = [flatten(q.reference(**clone(c))) for c in cases]
        ignores = [None if q.ignore is None else flatten(q.ignore(**clone(c)))[""] for c in cases]
        out[q.id] = Prepared(q, str(path), wants, ignores)
    return out


def score(p: Prepared, results: Path, run_entry: "dict | None") -> QuestionResult:
    """Compare one question's kernel outputs (if any) with the references."""
    q = p.question
    report = results / f"{q.id}.json"
    arrays = results / f"{q.id}.npz"
    try:
        if arrays.stat().st_size > MAX_OUTPUT_BYTES:
            raise ValueError("outputs too large")
        statuses = json.loads(report.read_text(encoding="utf-8"))["cases"]
        with np.load(arrays, allow_pickle=False) as data:
            leaves = {k: data[k] for k in data.files}
    except Exception:
        why = (run_entry or {}).get("message", "not run (notebook time limit or crash)")
        return QuestionResult(q.id, 0.0, q.points, "not run", cases=[{"passed": False, "message": why}])
    cases = []
    for i, want in enumerate(p.wants):
        s = statuses[i] if i < len(statuses) and isinstance(statuses[i], dict) else {"status": "missing"}
        if s.get("status") != "ok":
            cases.append({"passed": False, "status": str(s.get("status")), "message": str(s.get("message", ""))[:400]})
            continue
        got = {k.split("|", 1)[1]: v for k, v in leaves.items() if k.split("|", 1)[0] == str(i)}
        r = compare(got, want, q.rtol, q.atol, p.ignores[i])
        cases.append({"passed": r.passed, "status": "ok", "max_error": r.max_error, "message": r.message})
    passed = sum(c["passed"] for c in cases)
    states = {c["status"] for c in cases}
    status = ("not attempted" if "not attempted" in states and passed == 0 else
              "passed" if passed == len(cases) else "partial" if passed else "failed")
    return QuestionResult(q.id, round(q.points * passed / len(cases), 2), q.points, status, cases=cases)


def run_worker(job: dict, budget: float) -> None:
    """Run the worker process for one notebook; kill it (and its kernel) past ``budget`` s."""
    results = Path(job["results"])
    (results / "job.json").write_text(json.dumps(job))
    env = {**os.environ, "SCDEPTH_FAST": os.environ.get("SCDEPTH_FAST", "1"),
           "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    with open(results / "worker.log", "wb") as log:
        proc = subprocess.Popen([sys.executable, "-m", "scdepth_mini.course.worker", str(results / "job.json")],
                                stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        try:
            proc.wait(timeout=budget)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    kill_kernel(results / "kernel.pid")


def kill_kernel(pid_file: Path) -> None:
    """Kill the worker's kernel if it outlived the worker (checked to be an ipykernel first)."""
    with contextlib.suppress(OSError, ValueError):
        pid = int(pid_file.read_text().strip())
        if b"ipykernel" in Path(f"/proc/{pid}/cmdline").read_bytes():
            os.kill(pid, signal.SIGKILL)


def grade_notebook(path: Path, prepared: dict[str, Prepared], options: Options, tmp: Path) -> NotebookResult:
    """Static checks, the worker run and the scores of one notebook (never raises)."""
    try:
        return _grade_notebook(path, prepared, options, tmp)
    except Exception as exc:  # a grader bug must not lose the other submissions
        return NotebookResult(str(path), None, {}, [f"grader error: {type(exc).__name__}: {exc}"], [])


def plan(nb, chapter: "str | None") -> tuple[dict[str, QuestionResult], list[Question]]:
    """Static part: results for questions not defined or calling the library, and the rest to run."""
    trees, _ = static.parse_notebook(nb)
    defs = static.definitions(trees)
    out: dict[str, QuestionResult] = {}
    to_run = []
    for q in chapter_questions(chapter):
        binding = defs.get(q.function)
        if binding is None or (binding.kind == "import" and not binding.source_module.startswith(static.PACKAGE)):
            out[q.id] = QuestionResult(q.id, 0.0, q.points, "not defined")
            continue
        reasons = static.library_use(binding, q.forbidden(), trees)
        if reasons:
            out[q.id] = QuestionResult(q.id, 0.0, q.points, "calls the library", flags=reasons)
        else:
            to_run.append(q)
    return out, to_run


def execute(path: Path, to_run: list[Question], prepared: dict[str, Prepared], options: Options,
            tmp: Path) -> tuple[Path, dict]:
    """Run the worker for one notebook; returns its results folder and run log."""
    results = Path(tempfile.mkdtemp(prefix="nb_", dir=tmp))
    workdir = results / "work"
    workdir.mkdir()
    jobs = [{"id": q.id, "function": q.function, "cases": prepared[q.id].cases_path,
             "count": len(prepared[q.id].wants)} for q in to_run]
    job = {"notebook": str(Path(path).resolve()), "workdir": str(workdir), "results": str(results),
           "kernel": options.kernel, "memory_mb": options.memory_mb, "questions": jobs,
           "timeout_notebook": options.timeout_notebook, "timeout_question": options.timeout_question}
    budget = 2 * options.timeout_notebook + sum(j["count"] * options.timeout_question + 15 for j in jobs) + 120
    run_worker(job, budget)
    log: dict = {}
    with contextlib.suppress(Exception):
        log = json.loads((results / "run.json").read_text())
    return results, log


def _grade_notebook(path: Path, prepared: dict[str, Prepared], options: Options, tmp: Path) -> NotebookResult:
    try:
        nb = nbformat.read(str(path), as_version=4)
    except Exception as exc:
        return NotebookResult(str(path), None, {}, [f"not a readable notebook: {type(exc).__name__}: {exc}"], [])
    chapter = chapter_of(path, nb)
    trees, notes = static.parse_notebook(nb)
    tamper = static.tampering(trees)
    out, to_run = plan(nb, chapter)
    if to_run:
        results, log = execute(path, to_run, prepared, options, tmp)
        notes += [f"cell {c['cell']}: {c['message']}" for c in log.get("cells", []) if c.get("status") != "ok"]
        if not log.get("finished"):
            notes.append("the grader stopped this notebook (time limit or crash)")
        for q in to_run:
            out[q.id] = score(prepared[q.id], results, log.get("questions", {}).get(q.id))
    for r in out.values():
        r.notebook = str(path)
        if tamper:
            r.points, r.status, r.flags = 0.0, "withheld: tampering", r.flags + tamper
    return NotebookResult(str(path), chapter, out, notes, tamper)


def grade(submissions: Path, options: Options, progress: bool = True) -> dict:
    """Grade every notebook under ``submissions``; returns {"questions": …, "students": […]}."""
    from tqdm.auto import tqdm

    students = find_submissions(submissions)
    questions = load_questions()
    with tempfile.TemporaryDirectory(prefix="scdepth-grade-") as tmp:
        prepared = prepare(list(questions.values()), options.secret, Path(tmp))
        work = [(sid, nb) for sid, nbs in students.items() for nb in nbs]
        done: dict[tuple, NotebookResult] = {}
        with concurrent.futures.ThreadPoolExecutor(max(1, options.jobs)) as pool, \
                tqdm(total=len(work), desc="grading", unit="notebook", disable=not progress) as bar:
            futures = {pool.submit(grade_notebook, nb, prepared, options, Path(tmp)): (sid, nb) for sid, nb in work}
            for future in concurrent.futures.as_completed(futures):
                done[futures[future]] = future.result()
                bar.update(1)
    from scdepth_mini.course.report import combine
    return combine(questions, students, done)
