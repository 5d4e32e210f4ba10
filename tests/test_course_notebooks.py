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


def check_texts(nb):
    return [out.get("text", "") for cell, out in outputs(nb, "stream") if cell.source.startswith("check(")]


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "solutions").glob("*.ipynb")))
def test_solution_notebook_runs_and_passes(name, tmp_path):
    nb = execute(ROOT / "solutions" / name, tmp_path)
    errors = [f"{o['ename']}: {o['evalue']}" for _, o in outputs(nb, "error")]
    assert not errors, errors
    texts = check_texts(nb)
    assert texts and all("cases passed ✓" in t for t in texts), texts
    assert all("using your function" in o.get("text", "") for c, o in outputs(nb, "stream")
               if "answer_or_reference" in c.source)


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "exercises").glob("*.ipynb")))
def test_exercise_notebook_stops_only_at_not_implemented(name, tmp_path):
    nb = execute(ROOT / "exercises" / name, tmp_path)
    errors = [o["ename"] for _, o in outputs(nb, "error")]
    assert set(errors) <= {"NotImplementedError"}, errors
    texts = check_texts(nb)
    assert texts and all("not attempted" in t for t in texts), texts
    fallback = [o.get("text", "") for c, o in outputs(nb, "stream") if "answer_or_reference" in c.source]
    assert fallback and "using the library's reference" in fallback[0]
