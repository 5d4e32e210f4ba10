"""Execute the book's notebooks and write them as HTML, for reading without Jupyter.

    .venv/bin/python tools/book_html.py                    # fast mode (SCDEPTH_FAST=1), what `make book-html` runs
    .venv/bin/python tools/book_html.py --full             # the real experiments (SCDEPTH_FAST=0; long)
    .venv/bin/python tools/book_html.py book/02_inverse_warping.ipynb --out /tmp/book

Each notebook runs top to bottom in a fresh kernel (its kernelspec, "scdepth-mini" by default)
with its own folder as the working directory, then nbconvert's "lab" template writes
``<out>/<name>.html`` with the figures embedded as PNG data (no side files). A notebook that
fails is still written, up to and including the failing cell (its traceback shows), is marked
in the index, and makes the script exit with code 1 after the others have run.
``<out>/index.html`` links the chapters with their titles, status and run times.

Widgets (sliders, the rerun viewer) are live objects: a static page shows their last drawn
image where the chapter displays one, not the controls. Nothing is written back to book/.
"""
from __future__ import annotations

import argparse
import datetime as dt
import html
import json
import os
import re
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_KERNEL = "scdepth-mini"


@dataclass
class Page:
    name: str
    title: str
    html_path: Path
    seconds: float
    error: str | None = None


def notebook_title(nb, fallback: str) -> str:
    """The first markdown heading of the notebook, else ``fallback``."""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            m = re.search(r"^\s*#{1,2}\s+(.+?)\s*$", cell.source, re.M)
            if m:
                return m.group(1)
    return fallback


def execute(nb, path: Path, fast: bool, cell_timeout: int, kernel: str | None) -> str | None:
    """Run ``nb`` in place (outputs kept); returns the error message of a failing cell, or None."""
    from nbclient import NotebookClient

    name = kernel or nb.metadata.get("kernelspec", {}).get("name") or DEFAULT_KERNEL
    env = dict(os.environ, SCDEPTH_FAST="1" if fast else "0",
               OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "2"),
               RERUN_NOTEBOOK_ASSET=os.environ.get("RERUN_NOTEBOOK_ASSET", "serve-local"))
    env.pop("MPLBACKEND", None)  # the kernel's inline backend must draw the figures
    client = NotebookClient(nb, kernel_name=name, timeout=cell_timeout, allow_errors=False,
                            shutdown_kernel="immediate", resources={"metadata": {"path": str(path.parent)}})
    # In a worker thread, so that nbclient does not take SIGTERM/SIGINT over (in the main thread it
    # would only stop the kernel and carry on); the main thread exits on them, the kernel follows.
    failure: list[BaseException] = []

    def work():
        try:
            client.execute(env=env)
        except BaseException as err:  # noqa: BLE001 - a cell error, a timeout or a dead kernel
            failure.append(err)

    worker = threading.Thread(target=work, name=f"execute {path.name}", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.5)
    if failure:
        err = failure[0]
        return re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", str(err)).strip() or type(err).__name__
    return None


def to_html(nb, title: str) -> str:
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="lab", embed_images=True)
    body, _ = exporter.from_notebook_node(nb, resources={"metadata": {"name": title}})
    return body


def convert(path: Path, out_dir: Path, fast: bool = True, cell_timeout: int = 300,
            kernel: str | None = None, retry_timeouts: bool = True) -> Page:
    """Execute one notebook and write ``out_dir/<stem>.html``."""
    import nbformat

    nb = nbformat.read(path, as_version=4)
    title = notebook_title(nb, path.stem)
    start = time.perf_counter()
    error = execute(nb, path, fast, cell_timeout, kernel)
    if error is not None and retry_timeouts and re.search(r"timed out|timeout", error, re.I):
        # a cell that timed out (a hung kernel/client exchange, seen under heavy load): once more
        print(f"   {path.name}: {error.splitlines()[0][:120]} -- running it once more", flush=True)
        nb = nbformat.read(path, as_version=4)
        error = execute(nb, path, fast, cell_timeout, kernel)
    seconds = time.perf_counter() - start
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{path.stem}.html"
    body = to_html(nb, title)
    if error is not None:  # a banner at the top of the page, the traceback is in the failing cell
        banner = (f'<div style="background:#fdd;border:1px solid #c00;padding:8px;margin:8px">'
                  f"<b>This notebook failed while it was executed for this page.</b> The page shows the "
                  f"cells up to the failing one.<pre>{html.escape(error[-2000:])}</pre></div>")
        body = re.sub(r"(<body[^>]*>)", lambda m: m.group(1) + banner, body, count=1)
    target.write_text(body, encoding="utf-8")
    return Page(path.stem, title, target, seconds, error)


def write_index(pages: list[Page], out_dir: Path, fast: bool) -> Path:
    rows = []
    for p in pages:
        status = "ok" if p.error is None else '<b style="color:#c00">failed</b>'
        rows.append(f'<tr><td><a href="{html.escape(p.html_path.name)}">{html.escape(p.name)}</a></td>'
                    f"<td>{html.escape(p.title)}</td><td>{status}</td><td>{p.seconds:.1f} s</td></tr>")
    mode = "fast mode (SCDEPTH_FAST=1: short runs, small images)" if fast else "full mode (SCDEPTH_FAST=0)"
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>scdepth-course: the book</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}}
table{{border-collapse:collapse}}td,th{{padding:4px 12px;border-bottom:1px solid #ddd;text-align:left}}</style>
</head><body>
<h1>scdepth-course: the book</h1>
<p>Every chapter of <code>book/</code>, executed in {mode} on {dt.date.today().isoformat()}
(<code>make book-html</code>; <code>make book-html FULL=1</code> for the real experiments).
The figures are embedded; the interactive widgets need JupyterLab (<code>make lab</code>).</p>
<table><tr><th>notebook</th><th>chapter</th><th>status</th><th>run time</th></tr>
{chr(10).join(rows)}
</table></body></html>
"""
    index = out_dir / "index.html"
    index.write_text(page, encoding="utf-8")
    return index


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("notebooks", nargs="*", type=Path, help="default: book/*.ipynb")
    ap.add_argument("--out", type=Path, default=ROOT / "outputs" / "book")
    ap.add_argument("--full", action="store_true", help="SCDEPTH_FAST=0: the real experiments (long)")
    ap.add_argument("--cell-timeout", type=int, default=None,
                    help="seconds per cell (default 300 in fast mode, 7200 with --full); "
                         "a notebook that times out is run once more")
    ap.add_argument("--kernel", default=None, help="kernel name (default: each notebook's kernelspec)")
    args = ap.parse_args(argv)
    # SIGTERM (make, timeout, CI) ends the run; the kernel exits with its parent
    signal.signal(signal.SIGTERM, lambda signum, _frame: sys.exit(128 + signum))
    paths = args.notebooks or sorted((ROOT / "book").glob("*.ipynb"))
    if not paths:
        print("error: no notebooks (book/*.ipynb) to convert", file=sys.stderr)
        return 2
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        print(f"error: not found: {', '.join(missing)}", file=sys.stderr)
        return 2
    fast = not args.full
    timeout = args.cell_timeout or (300 if fast else 7200)
    pages, t0 = [], time.perf_counter()
    for path in paths:
        print(f"== {path.name} ...", flush=True)
        page = convert(path.resolve(), args.out, fast=fast, cell_timeout=timeout, kernel=args.kernel)
        pages.append(page)
        size = page.html_path.stat().st_size / 1e6
        state = "ok" if page.error is None else "FAILED: " + page.error.splitlines()[-1][:200]
        print(f"   {page.seconds:6.1f} s  {size:5.1f} MB  {page.html_path.relative_to(ROOT) if page.html_path.is_relative_to(ROOT) else page.html_path}  {state}", flush=True)
    index = write_index(pages, args.out, fast)
    failed = [p.name for p in pages if p.error is not None]
    print(f"{len(pages)} notebooks in {time.perf_counter() - t0:.0f} s -> {index}"
          + (f"; failed: {', '.join(failed)}" if failed else ""))
    (args.out / "book_html.json").write_text(json.dumps(
        {"fast": fast, "pages": [{"name": p.name, "title": p.title, "seconds": round(p.seconds, 2),
                                  "ok": p.error is None} for p in pages]}, indent=1) + "\n")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
