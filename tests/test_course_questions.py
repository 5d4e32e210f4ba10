"""Every registered question, whatever its chapter: the reference passes its own public and
secret cases, edge cases exist and differ from the public ones, the hint does not quote the
solution, and each chapter's solution notebook defines and checks exactly its questions."""
import ast
import re
from pathlib import Path

import nbformat
import pytest

from scdepth_mini.course import check, load_questions
from scdepth_mini.course.checks import run_case
from scdepth_mini.course.release import chapter_of

from test_course_checks import same_input

ROOT = Path(__file__).resolve().parents[1]
SOLUTIONS = ROOT / "solutions"
BLOCK = re.compile(r"# BEGIN SOLUTION\n(.*?)\n\s*# END SOLUTION", re.S)
CHECK = re.compile(r'^check\("(\w+)", (\w+)\)', re.M)
QUESTIONS = load_questions()


def notebook_of(chapter: str) -> "Path | None":
    found = [p for p in sorted(SOLUTIONS.glob("*.ipynb")) if chapter_of(p) == chapter]
    return found[0] if found else None


def solution_lines(chapter: str) -> set[str]:
    path = notebook_of(chapter)
    cells = nbformat.read(path, 4).cells if path else []
    return {l.strip() for c in cells for b in BLOCK.findall(c.source) for l in b.split("\n") if len(l.strip()) >= 12}


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(same_input(a[k], b[k]) for k in a)


@pytest.mark.parametrize("qid", list(QUESTIONS))
def test_reference_passes_its_own_cases(qid):
    q = QUESTIONS[qid]
    assert check(qid, q.reference, quiet=True).ok
    for kwargs in q.secret_cases(4711):
        status, result = run_case(q, q.reference, kwargs, seconds=0)
        assert status == "ok" and result.passed, result.message


@pytest.mark.parametrize("qid", list(QUESTIONS))
def test_edge_cases_are_hidden(qid):
    q = QUESTIONS[qid]
    edge, public = q.edge(), q.public_cases()
    assert edge, f"{qid}: no edge cases"
    assert not any(same(e, p) for e in edge for p in public)
    assert not any(same(s, p) for s in q.secret_cases(4711)[:-len(edge)] for p in public)


@pytest.mark.parametrize("qid", list(QUESTIONS))
def test_hint_does_not_quote_the_solution(qid):
    q = QUESTIONS[qid]
    quoted = [line for line in solution_lines(q.chapter) if line in q.hint]
    assert not quoted, f"{qid}: the hint quotes the solution: {quoted}"


@pytest.mark.parametrize("chapter", sorted({q.chapter for q in QUESTIONS.values()}))
def test_solution_notebook_checks_exactly_its_questions(chapter):
    path = notebook_of(chapter)
    assert path is not None, f"no solutions/ch{chapter}_*.ipynb"
    cells = [c.source for c in nbformat.read(path, 4).cells if c.cell_type == "code"]
    defined = {n.name for src in cells for n in ast.parse(src).body if isinstance(n, ast.FunctionDef)}
    checked = [m for src in cells for m in CHECK.findall(src)]
    mine = [q for q in QUESTIONS.values() if q.chapter == chapter]
    assert sorted(qid for qid, _ in checked) == sorted(q.id for q in mine)
    assert all(fn == QUESTIONS[qid].function and fn in defined for qid, fn in checked)
    assert any("answer_or_reference(" in src for src in cells[-1:]), f"{path.name}: last cell falls back"
