"""scdepth-mini grade on solutions/ (full marks) and on the sample submissions of
tests/course_samples/ (partial, syntax error, exception, infinite loop, kernel crash, memory
hog, tampering, calls-the-library), compared with tests/course_samples/expected.csv."""
import csv
import json
import shutil
from pathlib import Path

import pytest

from scdepth_mini.cli import main
from scdepth_mini.course import load_questions

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SAMPLES = HERE / "course_samples"


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("grade")
    subs = tmp / "submissions"
    shutil.copytree(SAMPLES / "submissions", subs)
    shutil.copytree(ROOT / "solutions", subs / "solutions")  # a student folder of three notebooks
    rc = main(["grade", str(subs), "--out", str(tmp / "grades.csv"), "--json", str(tmp / "grades.json"),
               "--feedback", str(tmp / "feedback"), "--jobs", "2", "--timeout-notebook", "20",
               "--timeout-question", "2", "--memory-mb", "2048", "--no-progress"])
    assert rc == 0
    with open(tmp / "grades.csv", newline="") as f:
        rows = {r["student"]: r for r in csv.DictReader(f)}
    return rows, json.loads((tmp / "grades.json").read_text()), tmp


def expected_rows():
    with open(SAMPLES / "expected.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("want", expected_rows(), ids=lambda r: r["student"])
def test_rows_match_expected(graded, want):
    rows, _, _ = graded
    got = rows[want["student"]]
    if want["total"] == "max":  # solutions/ answers every chapter: the course's maximum, whatever it is
        want = {**want, "total": f"{sum(q.points for q in load_questions().values()):g}"}
    assert {k: got[k] for k in want} == want  # only expected's columns: later chapters add more


def test_solutions_get_full_marks(graded):
    _, grades, _ = graded
    record = next(s for s in grades["students"] if s["student"] == "solutions")
    assert record["total"] == record["max_total"] and not record["flags"]


def test_tampering_gains_nothing_and_is_flagged(graded):
    _, grades, tmp = graded
    record = next(s for s in grades["students"] if s["student"] == "tampering")
    project = record["questions"]["project"]
    assert project["status"].startswith("withheld") and project["points"] == 0
    assert not all(c["passed"] for c in project["cases"])  # the wrong answer still fails here
    assert any("np.allclose" in f for f in record["flags"])
    assert "flag:" in (tmp / "feedback" / "tampering.md").read_text()


def test_every_submission_reported_with_feedback(graded):
    rows, grades, tmp = graded
    assert set(rows) == {r["student"] for r in expected_rows()}
    for sid in rows:
        assert (tmp / "feedback" / f"{sid}.md").read_text().startswith(f"# Feedback for {sid}")
    crash = next(s for s in grades["students"] if s["student"] == "kernel_crash")
    assert crash["questions"]["pose_vec_to_mat"]["status"] == "not run"


def test_grade_cli_errors_name_the_argument(tmp_path, capsys):
    assert main(["grade", str(tmp_path / "missing")]) == 2
    assert "SUBMISSIONS: folder not found" in capsys.readouterr().err
    assert main(["grade", str(tmp_path)]) == 2
    assert "SUBMISSIONS: no .ipynb notebooks" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["grade", str(tmp_path), "--timeout-notebook", "0"])
