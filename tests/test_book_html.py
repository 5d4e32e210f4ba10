"""tools/book_html.py (`make book-html`): a tiny notebook becomes an HTML page with its figure."""
import importlib.util
import re
import sys
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _book_html():
    spec = importlib.util.spec_from_file_location("book_html", ROOT / "tools" / "book_html.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.notebook
def test_tiny_notebook_to_html(tmp_path):
    nb = nbformat.v4.new_notebook(metadata={"kernelspec": {"name": "scdepth-mini", "display_name": "Python (scdepth-mini)",
                                                            "language": "python"}})
    nb.cells = [nbformat.v4.new_markdown_cell("# A tiny chapter\nText."),
                nbformat.v4.new_code_cell("%matplotlib inline\nimport matplotlib.pyplot as plt\n"
                                          "import os\nprint('fast', os.environ['SCDEPTH_FAST'])\n"
                                          "plt.plot([0, 1], [1, 0]); plt.show()")]
    src = tmp_path / "nb" / "99_tiny.ipynb"
    src.parent.mkdir()
    nbformat.write(nb, src)
    before = src.read_bytes()
    out = tmp_path / "html"
    assert _book_html().main([str(src), "--out", str(out), "--cell-timeout", "120"]) == 0
    page = (out / "99_tiny.html").read_text(encoding="utf-8")
    assert re.search(r'<img[^>]+src="data:image/png;base64,', page), "no embedded PNG figure"
    assert "fast 1" in page and "A tiny chapter" in page
    index = (out / "index.html").read_text(encoding="utf-8")
    assert 'href="99_tiny.html"' in index and "A tiny chapter" in index
    assert src.read_bytes() == before  # the source notebook is not written to


@pytest.mark.notebook
def test_failing_notebook_is_written_and_reported(tmp_path):
    mod = _book_html()
    nb = nbformat.v4.new_notebook(metadata={"kernelspec": {"name": "scdepth-mini", "display_name": "x", "language": "python"}})
    nb.cells = [nbformat.v4.new_code_cell("raise ValueError('boom')")]
    src = tmp_path / "bad.ipynb"
    nbformat.write(nb, src)
    assert mod.main([str(src), "--out", str(tmp_path / "html"), "--cell-timeout", "60"]) == 1
    page = (tmp_path / "html" / "bad.html").read_text(encoding="utf-8")
    assert "This notebook failed" in page and "boom" in page
    assert "failed" in (tmp_path / "html" / "index.html").read_text(encoding="utf-8")
