"""Every notebook of book/ (and solutions/, when it exists) runs top to bottom in fast mode.

Each notebook runs in a fresh "scdepth-mini" kernel (nbclient) with ``SCDEPTH_FAST=1``, its
own folder as the working directory and a time limit per cell. A failure names the cell
(index, id), shows its source and the traceback. The wall time of every executed notebook is
written to ``outputs/notebook_times.json`` (merged with earlier runs, so ``-k`` subsets keep
the other entries) and printed as a table at the end of the session.

The committed files are checked too: no outputs, no execution counts, nbformat ≥ 4.5, a
unique id on every cell, and — for chapters written by a ``book/_build/make_*.py``
generator that defines ``TARGET`` and ``render()`` — byte equality with the generator.

    SCDEPTH_FAST=1 OMP_NUM_THREADS=2 .venv/bin/python -m pytest -q tests/test_notebooks.py -k "00 or 01"

``exercises/`` is tested elsewhere (its notebooks must stop on NotImplementedError).
Environment: ``SCDEPTH_NB_CELL_TIMEOUT`` (seconds per cell, default 300).
"""
from __future__ import annotations

import contextlib
import datetime as dt
import importlib.util
import json
import os
import re
import time
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
KERNEL = "scdepth-mini"
CELL_TIMEOUT = int(os.environ.get("SCDEPTH_NB_CELL_TIMEOUT", "300"))
TIMES_PATH = ROOT / "outputs" / "notebook_times.json"
NOTEBOOK_DIRS = ("book", "solutions")
GENERATORS = sorted((ROOT / "book" / "_build").glob("make_*.py"))
ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_times: dict[str, dict] = {}


def notebooks() -> list[Path]:
    """book/*.ipynb then solutions/*.ipynb, sorted by name."""
    return [p for d in NOTEBOOK_DIRS for p in sorted((ROOT / d).glob("*.ipynb"))]


def notebook_id(path: Path) -> str:
    return str(path.relative_to(ROOT).with_suffix(""))


class NotebookFailure(Exception):
    """A cell raised (or timed out); the message names the cell and shows source + traceback."""


def _failing_cell(nb) -> "tuple[int, object] | None":
    """The first code cell with an error output (index, cell), or None."""
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code" and any(o.get("output_type") == "error" for o in cell.get("outputs", [])):
            return i, cell
    return None


def run_notebook(path: Path, fast: bool = True, cell_timeout: int = CELL_TIMEOUT,
                 threads: int = 2) -> float:
    """Execute ``path`` in a fresh kernel (cwd = its folder); return the wall time in seconds.

    ``fast`` sets ``SCDEPTH_FAST=1`` (else ``0``) in the kernel's environment. Nothing is
    written back to the notebook. Raises :class:`NotebookFailure` on an error or a timeout.
    """
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    nb = nbformat.read(path, as_version=4)
    env = dict(os.environ, SCDEPTH_FAST="1" if fast else "0",
               OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", str(threads)),
               RERUN_NOTEBOOK_ASSET=os.environ.get("RERUN_NOTEBOOK_ASSET", "serve-local"))
    env.pop("MPLBACKEND", None)  # the kernel's inline backend must draw the figures
    # "immediate": nothing is needed from the kernel after the last cell, and a thread left
    # running inside it (an asset server, a viewer) must not hold up a graceful shutdown
    client = NotebookClient(nb, kernel_name=KERNEL, timeout=cell_timeout, allow_errors=False,
                            shutdown_kernel="immediate", resources={"metadata": {"path": str(path.parent)}})
    start = time.perf_counter()
    try:
        # NotebookClient.execute() first waits for a kernel_info reply with the CELL timeout
        # and, on a busy machine, now and then sits out the whole timeout there; the cells
        # alone are what we run (the reply only fills metadata.language_info)
        client.reset_execution_trackers()
        with client.setup_kernel(env=env):
            for index, cell in enumerate(nb.cells):
                client.execute_cell(cell, index, execution_count=client.code_cells_executed + 1)
    except Exception as err:  # noqa: BLE001 — a dead kernel surfaces as nbclient's AssertionError in cleanup
        found = _failing_cell(nb)
        where = "a cell"
        source = ""
        if found is not None:
            i, cell = found
            where = f"cell {i} (id {cell.get('id', '?')})"
            source = cell.source
        elif isinstance(err, CellTimeoutError):
            where = f"a cell (timed out after {cell_timeout} s)"
        elif isinstance(err, (DeadKernelError, AssertionError)):
            where = "the kernel (it died: out of memory?)"
        message = ANSI.sub("", str(err))
        raise NotebookFailure(f"{path.relative_to(ROOT)}: {where} failed\n"
                              f"--- source ---\n{source}\n--- error ---\n{message}") from None
    return time.perf_counter() - start


@pytest.fixture(scope="module", autouse=True)
def _report_times(request):
    """After the module: merge this session's wall times into outputs/notebook_times.json, print them."""
    yield
    if not _times:
        return
    old = {}
    if TIMES_PATH.is_file():
        try:
            old = json.loads(TIMES_PATH.read_text(encoding="utf-8")).get("notebooks", {})
        except (ValueError, AttributeError):
            old = {}
    merged = dict(sorted({**old, **_times}.items()))
    TIMES_PATH.parent.mkdir(parents=True, exist_ok=True)
    TIMES_PATH.write_text(json.dumps({"notebooks": merged}, indent=1) + "\n", encoding="utf-8")
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    if reporter is None:
        return
    with capture.global_and_fixture_disabled() if capture is not None else contextlib.nullcontext():
        reporter.write_line("")
        reporter.write_line(f"notebook wall times (fast mode), also in {TIMES_PATH.relative_to(ROOT)}:")
        for name, row in _times.items():
            reporter.write_line(f"  {name:<40} {row['seconds']:7.1f} s  {row['status']}")
        reporter.write_line(f"  {'total':<40} {sum(r['seconds'] for r in _times.values()):7.1f} s")


@pytest.mark.parametrize("path", notebooks(), ids=notebook_id)
def test_notebook_runs(path: Path):
    start = time.perf_counter()
    status = "failed"
    try:
        try:
            run_notebook(path, fast=True)
        except NotebookFailure as failure:
            if "timed out" not in str(failure):
                raise
            # a kernel that sits idle while the client waits (seen with ipykernel 7, rarely
            # since): one more run in a fresh kernel tells a lost message from a slow cell
            print(f"{notebook_id(path)}: a cell timed out; running the notebook once more")
            run_notebook(path, fast=True)
        status = "passed"
    except NotebookFailure as failure:
        pytest.fail(str(failure), pytrace=False)
    finally:
        _times[notebook_id(path)] = {"seconds": round(time.perf_counter() - start, 2), "status": status,
                                     "fast": True, "date": dt.date.today().isoformat()}


@pytest.mark.parametrize("path", notebooks(), ids=notebook_id)
def test_notebook_committed_clean(path: Path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert (nb.nbformat, nb.nbformat_minor) >= (4, 5), f"{path.name}: nbformat {nb.nbformat}.{nb.nbformat_minor} < 4.5"
    ids = [cell.get("id") for cell in nb.cells]
    assert all(ids), f"{path.name}: cells without an id at {[i for i, c in enumerate(ids) if not c]}"
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    assert not dupes, f"{path.name}: duplicate cell ids {dupes}"
    for i, cell in enumerate(nb.cells):
        # a control character in a cell is a lost backslash: "\\theta" written as "\theta" in a
        # generator's string gives a tab and "heta", "\\bar" a backspace (only \n belongs in a cell)
        bad = sorted({hex(ord(ch)) for ch in cell.source if ord(ch) < 32 and ch != "\n"})
        assert not bad, f"{path.name}: cell {i} (id {cell.id}) holds control characters {bad}"
        if cell.cell_type == "code":
            assert not cell.get("outputs"), f"{path.name}: cell {i} (id {cell.id}) has committed outputs"
            assert cell.get("execution_count") is None, \
                f"{path.name}: cell {i} (id {cell.id}) has an execution count"
            # output capture (interactive / interact / Output) sometimes leaves nbclient waiting
            # forever for the cell's reply (jupyter/nbclient#312): use viz.widgets.figure_app
            for banned in ("widgets.interactive(", "@widgets.interact", "interact(", "widgets.Output("):
                assert banned not in cell.source, \
                    f"{path.name}: cell {i} (id {cell.id}) uses {banned!r}; use scdepth_mini.viz.widgets.figure_app"


@pytest.mark.parametrize("folder", NOTEBOOK_DIRS)
def test_cell_ids_unique_across_folder(folder: str):
    """Stable ids like "ch02-03" are unique across a folder's notebooks (a copied cell keeps its id)."""
    seen: dict[str, str] = {}
    for path in sorted((ROOT / folder).glob("*.ipynb")):
        for cell in nbformat.read(path, as_version=4).cells:
            other = seen.setdefault(cell.id, path.name)
            assert other == path.name, f"{folder}/: cell id {cell.id!r} is used in {other} and {path.name}"


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(f"_nbgen_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("generator", GENERATORS, ids=lambda p: p.stem)
def test_generator_matches_committed_notebook(generator: Path):
    import warnings
    with warnings.catch_warnings():  # an invalid escape ("\\l" in a non-raw string) is an error here
        warnings.simplefilter("error")
        compile(generator.read_text(encoding="utf-8"), str(generator), "exec")
    module = _load(generator)
    if not (hasattr(module, "TARGET") and hasattr(module, "render")):
        pytest.skip(f"{generator.name} defines no TARGET/render()")
    path = ROOT / "book" / module.TARGET
    assert path.is_file(), f"{generator.name} writes {module.TARGET}, which is not committed"
    assert path.read_text(encoding="utf-8") == module.render(), \
        f"{path.name} differs from its generator: run `.venv/bin/python book/_build/{generator.name}`"
