# scdepth-course: set-up and everyday commands.
#
#   make demo    set up .venv (first time only) and run the main demo into outputs/
#   make test    set up .venv (first time only) and run the test suite in fast mode
#   make lab     open the course (book/) in JupyterLab
#   make release / student / grade   the instructor's commands (docs/INSTRUCTORS.md)
#   make bench   install the dev tools, run every benchmark, rewrite the README's table
#   make bench-long  the from-scratch training benchmarks (long: corridor run, ablation)
#   make clean   remove generated outputs and caches (make distclean also removes .venv)
#
# Set-up order matters: the exact pins in requirements.txt go in first (torch==2.13.0 is a
# CPU wheel here; anything unpinned would pull a multi-GB CUDA build), then the package
# itself with --no-deps, so pip never re-resolves torch.

SHELL   := /bin/bash
PYTHON  ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
DEV_STAMP := $(VENV)/.dev-installed
THREADS ?= 2

# A fresh venv ships setuptools 65.x and no wheel; an editable install without build
# isolation needs setuptools >= 77 (pyproject's build-system), so it is pinned here.
SETUPTOOLS_PIN := setuptools==84.2.1

KERNEL_NAME    := scdepth-mini
KERNEL_DISPLAY := Python (scdepth-mini)

.PHONY: setup demo test lab release student grade bench bench-long clean distclean

# --- set-up --------------------------------------------------------------------------
# A file target: re-running is a no-op until requirements.txt or pyproject.toml changes.
# The Jupyter kernel is registered inside the venv (--sys-prefix): no user-wide state.
setup: $(STAMP)

$(STAMP): requirements.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install $(SETUPTOOLS_PIN)
	$(PY) -m pip install -r requirements.txt
	$(PY) -m pip install --no-deps --no-build-isolation -e .
	$(PY) -m ipykernel install --sys-prefix --name $(KERNEL_NAME) --display-name "$(KERNEL_DISPLAY)"
	touch $@

# Dev tools for the benchmarks (kornia), on top of the runtime set.
$(DEV_STAMP): requirements-dev.txt $(STAMP)
	$(PY) -m pip install -r requirements-dev.txt
	touch $@

# --- everyday commands -----------------------------------------------------------------
demo: $(STAMP)
	OMP_NUM_THREADS=$(THREADS) $(VENV)/bin/scdepth-mini demo --out outputs

# SCDEPTH_FAST=1 shrinks training steps and sequence lengths (notebooks run in ~1 minute).
# pytest's exit code 5 (no tests collected) is non-zero, so make fails on it too.
test: $(STAMP)
	SCDEPTH_FAST=1 OMP_NUM_THREADS=$(THREADS) $(PY) -m pytest -q

# serve-local: the inline rerun viewers load their assets from the venv, not the network.
lab: $(STAMP)
	RERUN_NOTEBOOK_ASSET=serve-local $(VENV)/bin/jupyter lab book/

# --- the course in a real browser, and as HTML (docs/VIZ.md) -------------------------------
# test-browser: Debian's chromium (apt-get, when missing and root) + Playwright from PyPI
# (requirements-browser.txt; never `playwright install`), JupyterLab on 127.0.0.1 with a token,
# chapters 00/02/11 run in the browser; screenshots in outputs/browser/. Bounded by `timeout`.
# book-html: every book/*.ipynb executed (fast; FULL=1 for the real experiments) into
# outputs/book/*.html with the figures embedded, and outputs/book/index.html.
.PHONY: test-browser book-html
BROWSER_STAMP := $(VENV)/.browser-installed
$(BROWSER_STAMP): requirements-browser.txt $(STAMP)
	$(PY) -m pip install -r requirements-browser.txt
	touch $@

test-browser: $(BROWSER_STAMP)
	bash tests/browser/install_chromium.sh
	SCDEPTH_BROWSER_TEST=1 SCDEPTH_FAST=1 OMP_NUM_THREADS=$(THREADS) timeout -k 30 1500 \
		$(PY) -m pytest -q -s -p no:cacheprovider tests/browser

FULL ?= 0
book-html: $(STAMP)
	OMP_NUM_THREADS=$(THREADS) $(PY) tools/book_html.py --out outputs/book $(if $(filter 1,$(FULL)),--full,)

# --- the course (docs/INSTRUCTORS.md) ----------------------------------------------------
# release: exercises/ from solutions/ (byte-stable); student: the bundle a student receives.
# grade:   make grade SUBMISSIONS=folder/ SECRET=4711  -> grades.csv, grades.json, feedback/
SUBMISSIONS ?= submissions
SECRET ?= 0
release: $(STAMP)
	$(VENV)/bin/scdepth-mini release

student: $(STAMP)
	$(VENV)/bin/scdepth-mini release --student dist/student

grade: $(STAMP)
	OMP_NUM_THREADS=1 $(VENV)/bin/scdepth-mini grade $(SUBMISSIONS) --out grades.csv --json grades.json \
		--feedback feedback --jobs 2 --secret $(SECRET)

# Each benchmarks/bench_*.py prints its figures and writes outputs/bench/<name>.json;
# report.py merges them into benchmarks/results.json and rewrites the README's table.
bench: $(DEV_STAMP)
	shopt -s nullglob; for script in benchmarks/bench_*.py; do \
		echo "== $$script"; \
		OMP_NUM_THREADS=$(THREADS) $(PY) "$$script" || exit 1; \
	done
	$(PY) benchmarks/report.py

# The from-scratch training runs (benchmarks/long_*.py): tens of minutes to over an hour.
bench-long: $(DEV_STAMP)
	shopt -s nullglob; for script in benchmarks/long_*.py; do \
		echo "== $$script"; \
		OMP_NUM_THREADS=$(THREADS) $(PY) "$$script" || exit 1; \
	done
	$(PY) benchmarks/report.py

# --- cleaning --------------------------------------------------------------------------
clean:
	rm -rf outputs .pytest_cache *.egg-info
	find . -path ./$(VENV) -prune -o \( -name __pycache__ -o -name .ipynb_checkpoints \) -type d -print0 \
		| xargs -0 rm -rf

distclean: clean
	rm -rf $(VENV)
