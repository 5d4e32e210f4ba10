"""release: exercises/ from solutions/ (byte-stable, committed copy up to date), the student bundle."""
import re
from pathlib import Path

import nbformat
import pytest

from scdepth_mini.cli import main
from scdepth_mini.course import release

ROOT = Path(__file__).resolve().parents[1]
SOLUTIONS, EXERCISES = ROOT / "solutions", ROOT / "exercises"
BLOCK = re.compile(r"# BEGIN SOLUTION\n(.*?)\n\s*# END SOLUTION", re.S)


def solution_lines() -> set[str]:
    """Every non-trivial line inside a solution block of solutions/."""
    lines = set()
    for path in SOLUTIONS.glob("*.ipynb"):
        for cell in nbformat.read(path, 4).cells:
            for block in BLOCK.findall(cell.source):
                lines |= {l.strip() for l in block.split("\n") if len(l.strip()) >= 16}
    return lines


def test_committed_exercises_match_a_fresh_release(tmp_path):
    written = release.release(SOLUTIONS, tmp_path)
    assert sorted(p.name for p in written) == sorted(p.name for p in EXERCISES.glob("*.ipynb"))
    for path in written:
        assert path.read_bytes() == (EXERCISES / path.name).read_bytes(), \
            f"exercises/{path.name} is stale: run `scdepth-mini release`"


def test_release_is_byte_stable(tmp_path):
    first = [p.read_bytes() for p in release.release(SOLUTIONS, tmp_path / "a")]
    second = [p.read_bytes() for p in release.release(SOLUTIONS, tmp_path / "b")]
    assert first == second
    again = release.release_notebook(first[0].decode(), "ch01_x.ipynb").encode()
    assert again == first[0]  # releasing an exercise changes nothing


def test_solutions_are_committed_clean():
    for path in SOLUTIONS.glob("*.ipynb"):
        nb = nbformat.read(path, 4)
        chapter = release.chapter_of(path, nb)
        assert [c["id"] for c in nb.cells] == [f"ch{chapter}-{i:02d}" for i in range(len(nb.cells))]
        assert all(not c.get("outputs") and c.get("execution_count") is None
                   for c in nb.cells if c.cell_type == "code"), f"{path.name} has outputs"


def test_exercises_keep_signatures_and_docstrings():
    for path in SOLUTIONS.glob("*.ipynb"):
        sol, ex = nbformat.read(path, 4), nbformat.read(EXERCISES / path.name, 4)
        assert len(sol.cells) == len(ex.cells)
        for s, e in zip(sol.cells, ex.cells):
            if BLOCK.search(s.source):
                assert "NotImplementedError" in e.source and "BEGIN SOLUTION" not in e.source
                head = s.source[: s.source.index("# BEGIN SOLUTION")].rstrip()
                assert e.source.startswith(head)
            else:
                assert s.source == e.source


@pytest.mark.parametrize("source, message", [
    ("def f():\n    # BEGIN SOLUTION\n    return 1\n", "without"),
    ("def f():\n    return 1\n    # END SOLUTION\n", "without"),
    ("# BEGIN SOLUTION\n# BEGIN SOLUTION\n# END SOLUTION\n", "inside another"),
])
def test_unbalanced_markers_are_errors(source, message):
    with pytest.raises(ValueError, match=message):
        release.strip_solutions(source, "ch09_x.ipynb, cell 3")


def test_strip_keeps_indentation_and_names_the_function():
    out = release.strip_solutions('def area(r):\n    """Doc."""\n    # BEGIN SOLUTION\n    return r * r\n    # END SOLUTION\n', "x")
    assert out == 'def area(r):\n    """Doc."""\n    raise NotImplementedError("area: write your code here")\n'


def test_student_bundle_has_no_solution_text(tmp_path):
    dist = tmp_path / "dist"
    assert main(["release", "--student", str(dist), "--solutions", str(SOLUTIONS), "--root", str(ROOT)]) == 0
    assert (dist / "exercises" / "ch01_pinhole.ipynb").is_file()
    assert (dist / "scdepth_mini" / "course" / "checks.py").is_file()
    assert not (dist / "solutions").exists() and not (dist / "tests").exists()
    lines = solution_lines()
    assert len(lines) > 20
    for path in dist.rglob("*"):
        if path.is_file() and path.suffix in (".py", ".ipynb", ".md", ".txt", ".toml"):
            text = path.read_text(encoding="utf-8", errors="replace")
            if path.suffix == ".ipynb":
                text = "\n".join(c.source for c in nbformat.reads(text, 4).cells)
            leaked = [l for l in lines if l in text]
            assert not leaked, f"{path.relative_to(dist)} contains solution lines: {leaked[:3]}"
            assert not release.has_markers(path)


def test_cli_errors_name_the_argument(tmp_path, capsys):
    assert main(["release", "--solutions", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    assert "--solutions: folder not found" in capsys.readouterr().err
    assert main(["release", "--solutions", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "--solutions: no chNN_*.ipynb" in capsys.readouterr().err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    assert main(["release", "--student", str(tmp_path / "full"), "--solutions", str(SOLUTIONS)]) == 2
    assert "--student:" in capsys.readouterr().err
