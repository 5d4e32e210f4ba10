"""Wall time of every book chapter, executed top to bottom in a fresh kernel.

Fast mode (``SCDEPTH_FAST=1``, what ``make test`` runs) always; with ``--full`` also the real
experiment (``SCDEPTH_FAST=0``), which takes much longer. One run per notebook and mode (a
notebook is minutes, not milliseconds: its spread is small next to its length), in the
kernel "scdepth-mini", with the notebook's folder as the working directory, as
tests/test_notebooks.py runs them (this script reuses its runner).

Prints one line per notebook and writes outputs/bench/notebooks.json (with --only, the chapters
it ran replace theirs in the existing file and the totals are recomputed):
``<notebook>_fast_s``, ``<notebook>_full_s`` (with --full), ``total_fast_s``, ``total_full_s``.

Usage: python benchmarks/bench_notebooks.py [--full] [--only 00,03] [--cell-timeout 3600]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from figures import write_figures  # benchmarks/figures.py (the script's own folder)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def main(argv: "list[str] | None" = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--full", action="store_true", help="also time each chapter without fast mode")
    parser.add_argument("--only", default="", help="comma-separated name prefixes, e.g. 00,03")
    parser.add_argument("--cell-timeout", type=int, default=3600,
                        help="seconds per cell (a guard against hangs; ch09 full trains five models in one cell)")
    args = parser.parse_args(argv)

    from test_notebooks import NotebookFailure, run_notebook  # tests/test_notebooks.py

    paths = sorted((ROOT / "book").glob("*.ipynb"))
    prefixes = [p for p in args.only.split(",") if p]
    if prefixes:
        paths = [p for p in paths if any(p.stem.startswith(x) for x in prefixes)]
    if not paths:
        print("no notebooks to time", file=sys.stderr)
        return 1
    modes = [("fast", True)] + ([("full", False)] if args.full else [])
    figures: dict = {}
    failed = []
    for path in paths:
        for mode, fast in modes:
            key = f"{path.stem}_{mode}_s"
            try:
                seconds = run_notebook(path, fast=fast, cell_timeout=args.cell_timeout)
            except NotebookFailure as failure:
                print(f"{path.name} ({mode}): FAILED\n{failure}", file=sys.stderr)
                failed.append(key)
                continue
            figures[key] = round(seconds, 1)
            print(f"{key:<44} {seconds:8.1f} s", flush=True)
    if prefixes:  # a partial run updates the chapters it timed in the last full record
        figures = merged_with_previous(figures)
    targets = {}
    units = {k: "s" for k in figures}
    for mode in ("fast", "full"):
        keys = [k for k in figures if k.endswith(f"_{mode}_s") and not k.startswith("total_")]
        if keys:
            figures[f"total_{mode}_s"] = round(sum(figures[k] for k in keys), 1)
            units[f"total_{mode}_s"] = "s"
            print(f"{'total_' + mode + '_s':<44} {figures['total_' + mode + '_s']:8.1f} s ({len(keys)} notebooks)")
    targets["total_fast_s"] = "< 1200 (whole suite)"
    figures["_meta"] = {"title": "notebooks (one run each, fresh kernel)", "units": units, "targets": targets}
    write_figures("notebooks", figures)
    return 1 if failed else 0


def merged_with_previous(figures: dict) -> dict:
    """The previous outputs/bench/notebooks.json's per-notebook figures updated with ``figures``
    (totals are recomputed by the caller)."""
    from figures import previous_figures
    keep = {k: v for k, v in previous_figures("notebooks").items() if not k.startswith("total_")}
    return dict(sorted({**keep, **figures}.items()))


if __name__ == "__main__":
    sys.exit(main())
