"""Write book notebooks from Python: deterministic cell ids, no outputs, nbformat 4.5.

A chapter generator (``book/_build/make_chNN.py``) collects its cells in a :class:`Chapter`
and exposes ``TARGET`` and ``render`` for the test:

    CH = nbgen.Chapter("02", "02_inverse_warping.ipynb")
    md, code = CH.md, CH.code
    md("# 02 ..."); code("import torch"); ...
    TARGET, render = CH.target, CH.render
    if __name__ == "__main__": sys.exit(CH.main())

(A chapter may also pass a ready list of :func:`md`/:func:`code` cells as ``Chapter(..., cells)``.)

Cell ids are ``<prefix>-<index>`` ("ch02-03"), so regenerating an unchanged chapter gives
the same bytes; ``tests/test_notebooks.py`` checks that the committed notebook equals
``render()`` for every generator that defines ``TARGET`` and ``render``.
Run ``python book/_build/make_chNN.py`` to rewrite a chapter, ``--check`` to only compare.
"""
from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import nbformat

BOOK = Path(__file__).resolve().parents[1]
KERNELSPEC = {"name": "scdepth-mini", "display_name": "Python (scdepth-mini)", "language": "python"}


def md(text: str) -> tuple[str, str]:
    """A markdown cell (the text is dedented and stripped of leading/trailing blank lines)."""
    return ("markdown", text)


def code(text: str) -> tuple[str, str]:
    """A code cell (dedented like :func:`md`)."""
    return ("code", text)


def build(prefix: str, cells) -> nbformat.NotebookNode:
    """A notebook with cells ``(kind, text)`` and ids ``f"{prefix}-{i:02d}"``."""
    nb = nbformat.v4.new_notebook()
    nb.nbformat, nb.nbformat_minor = 4, 5
    nb.metadata = {"kernelspec": dict(KERNELSPEC), "language_info": {"name": "python"}}
    for i, (kind, text) in enumerate(cells):
        source = textwrap.dedent(text).strip("\n")
        cell = nbformat.v4.new_markdown_cell(source) if kind == "markdown" else nbformat.v4.new_code_cell(source)
        cell.id = f"{prefix}-{i:02d}"
        nb.cells.append(cell)
    nbformat.validate(nb)
    return nb


def render(prefix: str, cells) -> str:
    """The exact text of the notebook file (1-space JSON indent as Jupyter writes it)."""
    return nbformat.writes(build(prefix, cells)) + "\n"


class Chapter:
    """The cells of one chapter: ``number`` "NN" gives the ids ``chNN-<index>``; ``target`` is the
    notebook's file name in book/; ``cells`` optional initial ``(kind, text)`` pairs."""

    def __init__(self, number: str, target: str, cells=None):
        self.prefix, self.target, self.cells = f"ch{number}", target, list(cells or [])

    def md(self, text: str) -> None:
        """Append a markdown cell."""
        self.cells.append(md(text))

    def code(self, text: str) -> None:
        """Append a code cell."""
        self.cells.append(code(text))

    def render(self) -> str:
        """The notebook's exact text (see :func:`render`)."""
        return render(self.prefix, self.cells)

    def main(self) -> int:
        """Write (or with ``--check`` compare) book/<target>; see :func:`main`."""
        return main(self.target, self.render)


def main(target: str, render_fn) -> int:
    """Write ``book/<target>`` from ``render_fn()``; with ``--check`` only compare (exit 1 on a difference)."""
    path = BOOK / target
    text = render_fn()
    if "--check" in sys.argv[1:]:
        same = path.is_file() and path.read_text(encoding="utf-8") == text
        print(f"{path}: {'up to date' if same else 'DIFFERS from its generator'}")
        return 0 if same else 1
    path.write_text(text, encoding="utf-8")
    print(f"wrote {path}")
    return 0
