"""Exercises from solutions, and the bundle a student receives.

``solutions/chNN_<name>.ipynb`` is the single source: each exercise's body sits between
``# BEGIN SOLUTION`` and ``# END SOLUTION`` lines. :func:`release_notebook` replaces every
such block with one ``raise NotImplementedError(...)`` line at the block's indentation (so
signature and docstring stay identical), removes outputs and execution counts, numbers the
cells ``chNN-00``, ``chNN-01``, … and records the chapter in the notebook's metadata
(``metadata.scdepth_course.chapter``, which the grader reads). Same input → same bytes.
"""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import nbformat

BEGIN, END = "# BEGIN SOLUTION", "# END SOLUTION"
CHAPTER_RE = re.compile(r"ch(\d\d)")
DEF_RE = re.compile(r"^(\s*)def\s+([A-Za-z_]\w*)")
BUNDLE_FILES = ("README.md", "pyproject.toml", "requirements.txt", "environment.yml", "Makefile", "LICENSE")
BUNDLE_DIRS = ("scdepth_mini", "book")
IGNORED = shutil.ignore_patterns("__pycache__", "*.pyc", ".ipynb_checkpoints", "_build", "*.egg-info")


def chapter_of(path: Path, nb=None) -> "str | None":
    """The two-digit chapter of a notebook: its metadata, else 'chNN' in the file name."""
    meta = (nb or {}).get("metadata", {}).get("scdepth_course", {}) if nb is not None else {}
    if isinstance(meta, dict) and isinstance(meta.get("chapter"), str):
        return meta["chapter"]
    match = CHAPTER_RE.search(Path(path).stem)
    return match[1] if match else None


def strip_solutions(source: str, where: str) -> str:
    """Replace every BEGIN/END SOLUTION block of one cell's source; ValueError if unbalanced."""
    out: list[str] = []
    function, inside = None, False
    for number, line in enumerate(source.split("\n"), 1):
        stripped = line.strip()
        if stripped == BEGIN:
            if inside:
                raise ValueError(f"{where}, line {number}: {BEGIN} inside another solution block")
            inside, indent = True, line[: len(line) - len(line.lstrip())]
            name = f"{function}: " if function else ""
            out.append(f'{indent}raise NotImplementedError("{name}write your code here")')
        elif stripped == END:
            if not inside:
                raise ValueError(f"{where}, line {number}: {END} without {BEGIN}")
            inside = False
        elif not inside:
            match = DEF_RE.match(line)
            function = match[2] if match else function
            out.append(line)
    if inside:
        raise ValueError(f"{where}: {BEGIN} without {END}")
    return "\n".join(out)


def normalize(nb, chapter: str) -> None:
    """In place: no outputs or execution counts, cell ids chNN-00…, the chapter in metadata."""
    nb.nbformat, nb.nbformat_minor = 4, 5
    nb.metadata["scdepth_course"] = {"chapter": chapter}
    for index, cell in enumerate(nb.cells):
        cell["id"] = f"ch{chapter}-{index:02d}"
        cell.metadata.pop("execution", None)
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None


def release_notebook(text: str, name: str) -> str:
    """The exercise notebook (JSON text) for one solution notebook's JSON text."""
    nb = nbformat.reads(text, as_version=4)
    chapter = chapter_of(Path(name), nb)
    if chapter is None:
        raise ValueError(f"{name}: expected a chapter, 'chNN' in the file name or metadata.scdepth_course.chapter")
    for index, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            cell.source = strip_solutions(cell.source, f"{name}, cell {index}")
    normalize(nb, chapter)
    return nbformat.writes(nb) + "\n"


def solution_notebooks(solutions: Path) -> list[Path]:
    """Every chNN_*.ipynb in ``solutions``; a ValueError names the folder if there is none."""
    solutions = Path(solutions)
    if not solutions.is_dir():
        raise ValueError(f"--solutions: folder not found: {solutions}")
    found = sorted(p for p in solutions.glob("*.ipynb") if chapter_of(p) is not None)
    if not found:
        raise ValueError(f"--solutions: no chNN_*.ipynb notebooks in {solutions}")
    return found


def release(solutions: Path, out: Path) -> list[Path]:
    """Write ``out/<name>.ipynb`` for every solution notebook; returns the written paths.

    Exercise notebooks in ``out`` that no longer have a solution are removed (``out`` is
    generated: nothing in it is edited by hand).
    """
    sources = solution_notebooks(solutions)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for path in sources:
        target = out / path.name
        target.write_bytes(release_notebook(path.read_text(encoding="utf-8"), path.name).encode("utf-8"))
        written.append(target)
    for stale in sorted(set(out.glob("*.ipynb")) - set(written)):
        if chapter_of(stale) is not None:
            stale.unlink()
    return written


def has_markers(path: Path) -> bool:
    """True if a text file (or any cell of a notebook) has a line that is a solution marker."""
    if path.suffix not in (".py", ".ipynb", ".md", ".txt"):
        return False
    text = path.read_text(encoding="utf-8", errors="replace")
    if path.suffix == ".ipynb":
        text = "\n".join(c.source for c in nbformat.reads(text, as_version=4).cells)
    return any(line.strip() in (BEGIN, END) for line in text.split("\n"))


def student_bundle(root: Path, solutions: Path, dist: Path) -> list[Path]:
    """Build what a student receives in ``dist``: the library, book/, exercises/, set-up files.

    ``dist`` must be new or empty. Exercises are released afresh from ``solutions``; the
    bundle is then searched for solution markers (a RuntimeError if any is left).
    """
    root, dist = Path(root), Path(dist)
    if dist.exists() and (not dist.is_dir() or any(dist.iterdir())):
        raise ValueError(f"--student: {dist} exists and is not an empty folder; remove it or pick another")
    dist.mkdir(parents=True, exist_ok=True)
    release(solutions, dist / "exercises")
    for name in BUNDLE_DIRS:
        if (root / name).is_dir():
            shutil.copytree(root / name, dist / name, ignore=IGNORED)
    for name in BUNDLE_FILES:
        if (root / name).is_file():
            shutil.copy2(root / name, dist / name)
    leaks = [p for p in dist.rglob("*") if p.is_file() and has_markers(p)]
    if leaks:
        raise RuntimeError(f"solution markers left in the bundle: {', '.join(map(str, leaks))}")
    return sorted(p for p in dist.rglob("*") if p.is_file())
