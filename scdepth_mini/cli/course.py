"""The course's instructor tools: release, grade (docs/INSTRUCTORS.md).

    release  write exercises/ from solutions/ (solution blocks replaced by NotImplementedError),
             or with --student DIST/ the bundle a student receives (no solution text in it).
    grade    run every submission notebook in its own kernel, re-run each question on hidden
             cases and write grades.csv (one row per student) and, if asked, JSON and feedback.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def add(sub) -> None:
    """Register release and grade on the subparsers ``sub``."""
    rel = sub.add_parser("release", help="exercises/ from solutions/, or the student bundle",
                         description="Write --out (exercises/) from --solutions; with --student DIST, "
                                     "build the bundle for students (library, book/, exercises/, set-up files).")
    rel.add_argument("--solutions", default="solutions", help="folder of chNN_*.ipynb (default: solutions)")
    rel.add_argument("--out", default="exercises", help="folder to write (default: exercises)")
    rel.add_argument("--student", metavar="DIST", default=None, help="build the student bundle in DIST (new or empty)")
    rel.add_argument("--root", default=".", help="repository root for --student (default: .)")
    rel.set_defaults(func=_release)

    gr = sub.add_parser("grade", help="grade a folder of submission notebooks",
                        description="One row per student (a top-level NAME.ipynb or a folder NAME/ of notebooks).")
    gr.add_argument("submissions", metavar="SUBMISSIONS", help="folder of submissions")
    gr.add_argument("--out", default="grades.csv", help="CSV grade sheet (default: grades.csv)")
    gr.add_argument("--json", default=None, help="also write per-case feedback as JSON here")
    gr.add_argument("--feedback", default=None, metavar="DIR", help="also write DIR/<student>.md")
    gr.add_argument("--jobs", type=int, default=1, help="notebooks graded in parallel (default: 1)")
    gr.add_argument("--timeout-notebook", type=_positive, default=300.0, metavar="S",
                    help="seconds for running one notebook's cells (default: 300)")
    gr.add_argument("--timeout-question", type=_positive, default=20.0, metavar="S",
                    help="seconds per hidden case of a question (default: 20)")
    gr.add_argument("--memory-mb", type=int, default=4096, help="address-space cap of each kernel (default: 4096)")
    gr.add_argument("--kernel", default="scdepth-mini", help="Jupyter kernel name (default: scdepth-mini)")
    gr.add_argument("--secret", type=int, default=0, help="draws the hidden cases; keep it to yourself (default: 0)")
    gr.add_argument("--no-progress", action="store_true", help="no progress bar")
    gr.set_defaults(func=_grade)


def _fail(command: str, message: str) -> int:
    print(f"scdepth-mini {command}: error: {message}", file=sys.stderr)
    return 2


def _release(args) -> int:
    from scdepth_mini.course import release
    try:
        if args.student:
            files = release.student_bundle(Path(args.root), Path(args.solutions), Path(args.student))
            print(f"student bundle: {len(files)} files in {args.student}")
        else:
            written = release.release(Path(args.solutions), Path(args.out))
            print(f"released {len(written)} notebooks into {args.out}")
    except ValueError as exc:
        return _fail("release", str(exc))
    return 0


def _grade(args) -> int:
    from scdepth_mini.course import grade, report
    from scdepth_mini.course.registry import load_questions
    if args.jobs < 1:
        return _fail("grade", f"--jobs: expected an integer >= 1, got {args.jobs}")
    options = grade.Options(args.timeout_notebook, args.timeout_question, args.memory_mb, args.kernel,
                            args.secret, args.jobs)
    try:
        grades = grade.grade(Path(args.submissions), options, progress=not args.no_progress)
    except ValueError as exc:
        return _fail("grade", str(exc))
    report.write_csv(grades, Path(args.out))
    if args.json:
        report.write_json(grades, Path(args.json))
    if args.feedback:
        report.write_feedback(grades, Path(args.feedback), {q.id: q.hint for q in load_questions().values()})
    for s in grades["students"]:
        print(f"{s['student']}: {s['total']:g} / {s['max_total']:g}" + (f"  [{'; '.join(s['flags'])}]" if s["flags"] else ""))
    print(f"wrote {args.out}")
    return 0
