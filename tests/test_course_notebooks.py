"""Every solutions/ notebook runs and its checks pass; every exercises/ notebook runs, stopping
only at NotImplementedError, and every check reports "not attempted"."""
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]
KERNEL = "scdepth-mini"


def execute(path: Path, tmp_path: Path):
    nb = nbformat.read(path, 4)
    NotebookClient(nb, kernel_name=KERNEL, timeout=300, allow_errors=True,
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    return nb


def outputs(nb, kind):
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out["output_type"] == kind:
                yield cell, out


def cells_calling(nb, call, leading=False):
    """(number of ``call(`` occurrences, the cell's whole stdout) for each code cell that makes
    the call (``leading``: only cells whose source starts with it); the kernel may split one
    cell's prints into several stream outputs (even a lone trailing newline), so they are joined."""
    token = f"{call}("
    return [(cell.source.count(token),
             "".join(o.get("text", "") for o in cell.get("outputs", []) if o.get("name") == "stdout"))
            for cell in nb.cells if cell.cell_type == "code"
            and (cell.source.startswith(token) if leading else token in cell.source)]


def check_texts(nb):
    return cells_calling(nb, "check", leading=True)


def fallback_cells(nb):
    return cells_calling(nb, "answer_or_reference")


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "solutions").glob("*.ipynb")))
def test_solution_notebook_runs_and_passes(name, tmp_path):
    nb = execute(ROOT / "solutions" / name, tmp_path)
    errors = [f"{o['ename']}: {o['evalue']}" for _, o in outputs(nb, "error")]
    assert not errors, errors
    texts = check_texts(nb)
    assert texts and all(t.count("cases passed ✓") == calls for calls, t in texts), texts
    assert all(text.count("using your function") == calls for calls, text in fallback_cells(nb))


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "exercises").glob("*.ipynb")))
def test_exercise_notebook_stops_only_at_not_implemented(name, tmp_path):
    nb = execute(ROOT / "exercises" / name, tmp_path)
    errors = [o["ename"] for _, o in outputs(nb, "error")]
    assert set(errors) <= {"NotImplementedError"}, errors
    texts = check_texts(nb)
    assert texts and all(t.count("not attempted") == calls for calls, t in texts), texts
    fallback = fallback_cells(nb)
    assert fallback and all(text.count("using the library's reference") == calls for calls, text in fallback)
