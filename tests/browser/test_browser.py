"""The course in a real browser: JupyterLab served on 127.0.0.1, Debian's chromium driven by
Playwright (the Python package; never ``playwright install``). Run by ``make test-browser``.

For each chapter: open it on a fresh workspace URL (``/lab/workspaces/<id>/tree/<nb>?reset``),
Run All Cells from the Run menu (the command palette if the menu fails), wait until every
code cell has an execution count and the kernel is idle, then assert

* no error output (a traceback, or a widget that failed to display) and no unexecuted cell;
* a matplotlib figure rendered: an ``<img>`` with PNG data and a non-zero natural size;
* an ipywidgets slider is there, and dragging it (the keyboard if the drag did not move it)
  changes the displayed image: its ``src`` and a hash of its decoded pixels both change;
* the rerun viewer's canvas appeared (only in chapters whose code opens a viewer).

Screenshots go to outputs/browser/ (``<chapter>_*.png``), the server's log to
outputs/browser/jupyter.log. The kernels inherit ``SCDEPTH_FAST=1`` and
``RERUN_NOTEBOOK_ASSET=serve-local`` (the viewer loads its code from the kernel's local
asset server: no network). The server refuses every save, so the notebooks on disk stay as
committed.

    SCDEPTH_BROWSER_TEST=1 .venv/bin/python -m pytest -q tests/browser -k 02

Environment: ``SCDEPTH_BROWSER_RUN_TIMEOUT`` (seconds per notebook's Run All, default 600),
``SCDEPTH_CHROMIUM`` (default /usr/bin/chromium), ``SCDEPTH_BROWSER_CPU_THROTTLE`` (slow the
page's CPU down by this factor, e.g. 6, to try the waits as on a slower machine; default 1).
"""
from __future__ import annotations

import hashlib
import os
import re
import time
import uuid
from pathlib import Path

import pytest

from browser_lab import CHROMIUM_ARGS, ROOT, check_chromium, start_lab

OUT = ROOT / "outputs" / "browser"
RUN_TIMEOUT = float(os.environ.get("SCDEPTH_BROWSER_RUN_TIMEOUT", "600"))
KERNEL, KERNEL_DISPLAY = "scdepth-mini", "Python (scdepth-mini)"
VIEWPORT = {"width": 1400, "height": 1000}
CPU_THROTTLE = float(os.environ.get("SCDEPTH_BROWSER_CPU_THROTTLE", "1"))

# chapter -> the slider to move (its description label; the first cell with such a slider and
# an image is used, else the first cell with any slider and an image). A chapter whose
# notebook does not exist yet is skipped, saying so.
CHAPTERS = {
    "00_welcome": {"slider": "frame", "require_slider": True},
    "02_inverse_warping": {"slider": "tz", "require_slider": True},
    "11_pseudo_rgbd_slam": {"slider": "frame", "require_slider": False},
}
PNG_IMG = '.jp-OutputArea-output img[src^="data:image/png;base64,"]'
RERUN_CALLS = ("notebook_viewer(", "notebook_show(", "rerun.notebook", "rerun_notebook")
WIDGET_CALLS = ("Slider(", "_explorer(", "slam_scrubber(")

STATE_JS = """() => {
  const cells = [...document.querySelectorAll('.jp-NotebookPanel:not(.lm-mod-hidden) .jp-Notebook .jp-CodeCell')];
  const prompts = cells.map(c => (c.querySelector('.jp-InputArea-prompt')?.textContent || '').trim());
  const ind = document.querySelector('.jp-NotebookPanel:not(.lm-mod-hidden) .jp-Notebook-ExecutionIndicator');
  const errors = [];
  cells.forEach((c, i) => {
    c.querySelectorAll('.jp-OutputArea-output').forEach(o => {
      const t = o.textContent || '';
      if (t.includes('Traceback (most recent call last)') || t.includes('Error displaying widget')
          || t.includes('Failed to load model class'))
        errors.push({cell: i, text: t.slice(0, 3000)});
    });
  });
  return {prompts, status: ind ? ind.getAttribute('data-status') : null, errors};
}"""

PIXELS_JS = """(img) => {
  if (!img.complete || !img.naturalWidth) return null;
  const c = document.createElement('canvas');
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext('2d'); g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let h = 2166136261;
  for (let i = 0; i < d.length; i++) { h ^= d[i]; h = Math.imul(h, 16777619) >>> 0; }
  return [c.width, c.height, h];
}"""


IMAGE_TIMEOUT = 90.0  # seconds for an <img> output to decode
IMAGE_JS = """(img) => ({complete: img.complete, naturalWidth: img.naturalWidth, connected: img.isConnected,
  src_chars: (img.getAttribute('src') || '').length})"""


def notebook_source(name: str) -> str:
    import nbformat
    nb = nbformat.read(ROOT / "book" / f"{name}.ipynb", as_version=4)
    return "\n".join(c.source for c in nb.cells if c.cell_type == "code")


@pytest.fixture(scope="module")
def lab():
    OUT.mkdir(parents=True, exist_ok=True)
    for old in OUT.glob("*.png"):  # this session's screenshots only
        old.unlink()
    server = start_lab(OUT / "jupyter.log", {
        "SCDEPTH_FAST": os.environ.get("SCDEPTH_FAST", "1"),
        "RERUN_NOTEBOOK_ASSET": "serve-local",
        "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "2"),
    })
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="module")
def browser():
    exe = check_chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as e:
        raise RuntimeError("the Python package playwright is missing: `make test-browser` installs it "
                           "(.venv/bin/pip install -r requirements-browser.txt); never `playwright install`") from e
    pw = sync_playwright().start()
    b = None
    try:
        b = pw.chromium.launch(executable_path=exe, headless=True, args=CHROMIUM_ARGS, timeout=60_000)
        yield b
    finally:
        try:
            if b is not None:
                b.close()
        finally:
            pw.stop()


def wait_run_all(page, name: str, timeout: float):
    """Poll until every code cell has a number and the kernel is idle; fail fast on an error."""
    t0, last, idle_since = time.monotonic(), None, None
    while True:
        st = page.evaluate(STATE_JS)
        last = st
        busy = st["status"] not in (None, "idle")
        if st["errors"] and not busy:
            e = st["errors"][0]
            pytest.fail(f"{name}: error output in code cell {e['cell']}:\n{e['text']}")
        done = st["prompts"] and all(re.fullmatch(r"\[\d+\]:", p) for p in st["prompts"])
        if done and not busy:
            return time.monotonic() - t0, st
        # Run All stops at an error: idle, nothing queued, some cells never ran
        if not busy and not any(p == "[*]:" for p in st["prompts"]) and time.monotonic() - t0 > 10:
            idle_since = idle_since or time.monotonic()
            if time.monotonic() - idle_since > 20:
                pytest.fail(f"{name}: the kernel is idle but cells did not run: prompts {st['prompts']}")
        else:
            idle_since = None
        if time.monotonic() - t0 > timeout:
            pytest.fail(f"{name}: Run All did not finish within {timeout:.0f} s (kernel {st['status']}, "
                        f"prompts {st['prompts']})")
        time.sleep(1.0)


def wait_kernel(page, lab, name: str, timeout: float = 180.0) -> str:
    """Wait until the notebook's kernel runs and is idle; answer a "Select Kernel" dialog (which
    JupyterLab shows when the kernel list is slow to arrive) with our kernel. Returns its name."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        dialog = page.locator(".jp-Dialog")
        if dialog.count() and dialog.first.is_visible() and "Select Kernel" in dialog.first.inner_text():
            print(f"({name}: answering JupyterLab's Select Kernel dialog with {KERNEL_DISPLAY})")
            dialog.locator("select").first.select_option(label=KERNEL_DISPLAY)
            dialog.locator("button.jp-mod-accept").first.click()
        try:
            sessions = [x for x in lab.api("/api/sessions") if x["path"].endswith(f"book/{name}.ipynb")]
        except Exception:
            sessions = []
        kernel = (sessions[0].get("kernel") or {}) if sessions else {}
        if kernel.get("execution_state") == "idle" and page.locator(
                ".jp-StatusBar-Widget", has_text=re.compile(r"\|\s*Idle")).count():
            return kernel.get("name", "")
        time.sleep(1.0)
    pytest.fail(f"{name}: the kernel did not start within {timeout:.0f} s; jupyter log:\n{lab.log_tail(20)}")


def run_all(page):
    """Run ▸ Run All Cells (JupyterLab 4's menu item runs ``runmenu:run-all``); the palette else."""
    try:
        page.locator(".lm-MenuBar-item", has_text=re.compile(r"^\s*Run\s*$")).first.click(timeout=10_000)
        page.locator(".lm-Menu-item", has=page.locator(".lm-Menu-itemLabel", has_text=re.compile(
            r"^\s*Run All Cells\s*$"))).first.click(timeout=10_000)
        return "Run menu"
    except Exception as e:  # the command palette, as a person would
        print(f"(the Run menu did not work: {str(e).splitlines()[0]}; using the command palette)")
        page.keyboard.press("Escape")
        page.locator(".jp-NotebookPanel .jp-Notebook").first.click(position={"x": 5, "y": 5})
        page.keyboard.press("Control+Shift+C")
        page.locator(".lm-CommandPalette-input").fill("Run All Cells", timeout=10_000)
        page.keyboard.press("Enter")
        return "command palette"


def image_state(img):
    return img.get_attribute("src") or "", img.evaluate(PIXELS_JS)


def wait_decoded(images, what: str, timeout: float = IMAGE_TIMEOUT):
    """Scroll the first of ``images`` (a Locator) into view and poll until it has decoded (complete,
    non-zero natural width). The locator is resolved afresh on each poll, so an output that
    replaces its ``<img>`` is followed; polling from Python rather than the page's animation frames
    keeps working while the page's main thread is busy (a 15-second in-page wait timed out once in
    CI on ch11, whose rerun viewer loads at the same time; the cause was not reproduced)."""
    t0, state = time.monotonic(), None
    while time.monotonic() - t0 < timeout:
        try:
            scroll_to(images)
            state = images.first.evaluate(IMAGE_JS, timeout=10_000)
        except Exception as e:  # detached or replaced between the two calls: look again
            state = {"error": str(e).splitlines()[0]}
        if state.get("complete") and state.get("naturalWidth", 0) > 0:
            return time.monotonic() - t0
        time.sleep(0.5)
    pytest.fail(f"{what} did not decode within {timeout:.0f} s; its last state: {state}")


def scroll_to(target):
    """Scroll ``target`` (a Locator) to the middle of the viewport. Playwright's own
    scroll_into_view_if_needed waits for the element to be "stable" (same box for two animation
    frames), which a cell next to a live rerun viewer or a redrawing widget may never be."""
    target.first.evaluate("el => el.scrollIntoView({block: 'center', inline: 'nearest'})")


def move_slider(page, cell, label: str | None):
    """Drag the slider named ``label`` (else the first) of ``cell``; returns (before, after) readouts."""
    sliders = cell.locator(".widget-slider")
    slider = sliders.first
    if label is not None:
        named = sliders.filter(has=page.locator(".widget-label", has_text=re.compile(rf"^\s*{re.escape(label)}\s*$")))
        if named.count():
            slider = named.first
    readout = slider.locator(".widget-readout")
    before = readout.inner_text().strip()
    handle, track = slider.locator(".noUi-handle").first, slider.locator(".noUi-target").first
    scroll_to(handle)
    hb, tb = handle.bounding_box(), track.bounding_box()
    x0, y0 = hb["x"] + hb["width"] / 2, hb["y"] + hb["height"] / 2
    frac = 0.25 if (x0 - tb["x"]) / tb["width"] > 0.5 else 0.75
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move(tb["x"] + frac * tb["width"], y0, steps=12)
    page.mouse.up()
    deadline = time.monotonic() + 5
    while readout.inner_text().strip() == before and time.monotonic() < deadline:
        time.sleep(0.2)
    if readout.inner_text().strip() == before:  # the keyboard, then
        handle.focus()
        key = "ArrowLeft" if frac < 0.5 else "ArrowRight"
        for _ in range(20):
            page.keyboard.press(key)
    return before, readout.inner_text().strip()


@pytest.mark.parametrize("name", list(CHAPTERS))
def test_chapter_in_browser(name, lab, browser):
    path = ROOT / "book" / f"{name}.ipynb"
    if not path.exists():
        pytest.skip(f"book/{name}.ipynb does not exist yet (the chapter is being written)")
    cfg, source = CHAPTERS[name], notebook_source(name)
    want_rerun = any(s in source for s in RERUN_CALLS)
    want_slider = cfg["require_slider"] or any(s in source for s in WIDGET_CALLS)
    shots = {}

    def shot(tag, target=None):
        """A viewport screenshot, clipped to ``target`` (scrolled into view) when given. (Element
        screenshots wait for the element to be "stable", which never happens next to a live viewer.)"""
        p, clip = OUT / f"{name}_{tag}.png", None
        if target is not None:
            scroll_to(target)
            box = target.bounding_box()
            x0, y0 = max(box["x"], 0), max(box["y"], 0)
            x1, y1 = min(box["x"] + box["width"], VIEWPORT["width"]), min(box["y"] + box["height"], VIEWPORT["height"])
            if x1 - x0 > 10 and y1 - y0 > 10:
                clip = {"x": x0, "y": y0, "width": x1 - x0, "height": y1 - y0}
        page.screenshot(path=str(p), clip=clip, timeout=60_000)
        shots[tag] = p

    context = browser.new_context(viewport=VIEWPORT)
    context.set_default_timeout(30_000)
    page = context.new_page()
    if CPU_THROTTLE > 1:  # a slower machine, to check that the waits hold up (Chrome DevTools Protocol)
        context.new_cdp_session(page).send("Emulation.setCPUThrottlingRate", {"rate": CPU_THROTTLE})
    console = []
    page.on("console", lambda m: console.append(f"{m.type}: {m.text}") if m.type == "error" else None)
    try:
        page.goto(lab.url(f"/lab/workspaces/{uuid.uuid4().hex[:12]}/tree/book/{name}.ipynb?reset"),
                  wait_until="domcontentloaded", timeout=60_000)
        page.locator(".jp-NotebookPanel .jp-Notebook .jp-Cell").first.wait_for(timeout=120_000)
        kernel = wait_kernel(page, lab, name)
        assert kernel == KERNEL, f"{name}: runs in kernel {kernel!r}, expected {KERNEL!r} (the notebook's kernelspec)"
        how = run_all(page)
        seconds, st = wait_run_all(page, name, RUN_TIMEOUT)
        print(f"\n{name}: Run All ({how}) finished in {seconds:.1f} s, {len(st['prompts'])} code cells")
        outputs = page.locator(".jp-NotebookPanel:not(.lm-mod-hidden) .jp-Notebook")

        # a matplotlib figure: a PNG <img> output that decoded
        pngs = outputs.locator(PNG_IMG)
        assert pngs.count() > 0, f"{name}: no PNG image output (matplotlib figure) after Run All"
        wait_decoded(pngs, f"{name}: the first PNG output")
        shot("figure", outputs.locator(".jp-CodeCell", has=page.locator(PNG_IMG)).first)

        if want_slider:
            cells = outputs.locator(".jp-CodeCell").filter(has=page.locator(".widget-slider")).filter(
                has=page.locator(".jp-OutputArea-output img"))
            assert cells.count() > 0, f"{name}: no ipywidgets slider with an image output after Run All"
            named = cells.filter(has=page.locator(".widget-slider .widget-label", has_text=re.compile(
                rf"^\s*{re.escape(cfg['slider'])}\s*$"))) if cfg["slider"] else cells
            cell = named.first if named.count() else cells.first
            scroll_to(cell)
            wait_decoded(cell.locator(".jp-OutputArea-output img"), f"{name}: the slider cell's image")
            img = cell.locator(".jp-OutputArea-output img").first
            src0, px0 = image_state(img)
            shot("slider_before", cell)
            r0, r1 = move_slider(page, cell, cfg["slider"])
            assert r1 != r0, f"{name}: the slider did not move (readout stays {r0!r})"
            deadline, src1, px1 = time.monotonic() + 60, src0, px0
            while time.monotonic() < deadline:
                img = cell.locator(".jp-OutputArea-output img").first  # an Output widget replaces its <img>
                try:
                    src1, px1 = image_state(img)
                except Exception:
                    src1, px1 = src0, None
                if src1 != src0 and px1 is not None:
                    break
                time.sleep(0.5)
            assert src1 != src0, f"{name}: the slider moved ({r0} -> {r1}) but the image src did not change"
            assert px1 != px0, f"{name}: the image was redrawn ({r0} -> {r1}) but its pixels are the same"
            page.wait_for_timeout(500)
            shot("slider_after", cell)
            print(f"{name}: slider {r0} -> {r1}, image {px0[:2]} hash {px0[2]:08x} -> {px1[2]:08x}")

        if want_rerun:
            canvas = outputs.locator(".jp-OutputArea-output canvas")
            canvas.first.wait_for(state="attached", timeout=120_000)
            scroll_to(canvas.first)
            page.wait_for_function("(c) => c.getBoundingClientRect().width > 100 && "
                                   "c.getBoundingClientRect().height > 100", arg=canvas.first.element_handle(),
                                   timeout=90_000, polling=500)  # an interval: rAF may stall
            page.wait_for_timeout(8_000)  # let the viewer load the recording and draw
            shot("rerun", outputs.locator(".jp-CodeCell", has=page.locator(".jp-OutputArea-output canvas")).first)
            box = canvas.first.bounding_box()
            print(f"{name}: rerun viewer canvas {box['width']:.0f}x{box['height']:.0f}")

        st = page.evaluate(STATE_JS)  # the interactions must not have raised either
        assert not st["errors"], f"{name}: error output after the interactions:\n{st['errors'][0]['text']}"
        shot("page")
    except BaseException:
        try:
            shot("failure")
            print(f"{name}: browser console errors:\n" + "\n".join(console[-20:]))
            print(f"jupyter log tail:\n{lab.log_tail(30)}")
        except Exception:
            pass
        raise
    finally:
        context.close()
        lab.shutdown_kernels()
    for tag, p in shots.items():
        assert p.stat().st_size > 1000, f"{name}: screenshot {tag} is empty"
        print(f"  screenshot {p.relative_to(ROOT)} ({hashlib.sha1(p.read_bytes()).hexdigest()[:8]})")
