"""Collect benchmark figures and rewrite the README's results table.

Usage (from the repository root; `make bench` runs it after the bench scripts):

    python benchmarks/report.py            # merge outputs/bench/*.json, rewrite README.md
    python benchmarks/report.py --no-collect   # only rebuild the table from results.json

Each `benchmarks/bench_<name>.py` writes `outputs/bench/<name>.json`, a flat dict of
figure name -> number or string, plus an optional

    "_meta": {"title": "...", "units": {figure: "ms"}, "targets": {figure: "≥ 30"},
              "details": {...}}  # optional: kept as is, not shown in the README table

`outputs/` is git-ignored, so the figures are merged into the committed
`benchmarks/results.json` (one entry per benchmark, stamped with machine and date) and the
table between `<!-- results:start -->` and `<!-- results:end -->` is rebuilt from that file
alone. No value in the table is ever typed by hand.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- results:start -->", "<!-- results:end -->"
NOT_MEASURED = "_Not measured yet — run `make bench`._"


def machine_description() -> str:
    """E.g. 'x86_64 / 2 cores' (platform.processor, falling back to platform.machine)."""
    cpu = platform.processor() or platform.machine() or "unknown cpu"
    return f"{cpu} / {os.cpu_count() or '?'} cores"


def read_bench_json(path: Path) -> dict:
    """Read one outputs/bench/<name>.json and return its results.json entry."""
    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object, got {type(data).__name__}")
    meta = data.pop("_meta", {}) or {}
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: '_meta' must be an object, got {type(meta).__name__}")
    for key, value in data.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise ValueError(
                f"{path}: figure {key!r} must be a number or a string, got {value!r}"
            )
    return {
        "title": meta.get("title", path.stem),
        "figures": data,
        "units": dict(meta.get("units", {})),
        "targets": dict(meta.get("targets", {})),
        **({"details": meta["details"]} if "details" in meta else {}),  # e.g. every run of an ablation
        "machine": machine_description(),
        # The day the script wrote the file, so re-collecting a stale file keeps its date.
        "date": dt.date.fromtimestamp(path.stat().st_mtime).isoformat(),
    }


def merge(results_path: Path, bench_dir: Path) -> dict:
    """Merge every bench_dir/*.json into results_path (newer runs replace older ones)."""
    results = load_results(results_path)
    new = sorted(bench_dir.glob("*.json")) if bench_dir.is_dir() else []
    for path in new:
        results["benchmarks"][path.stem] = read_bench_json(path)
        print(f"collected {path}")
    if new:
        results["benchmarks"] = dict(sorted(results["benchmarks"].items()))
        results_path.write_text(
            json.dumps(results, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
        )
        print(f"wrote {results_path}")
    return results


def load_results(results_path: Path) -> dict:
    if not results_path.exists():
        return {"benchmarks": {}}
    results = json.loads(results_path.read_text(encoding="utf-8"))
    results.setdefault("benchmarks", {})
    return results


def format_value(value, unit: str | None) -> str:
    if isinstance(value, float):
        text = f"{value:.4g}"
    else:
        text = str(value)
    return f"{text} {unit}" if unit else text


def cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_table(results: dict) -> str:
    """The markdown table for the README (or the 'not measured yet' line)."""
    benchmarks = results.get("benchmarks", {})
    if not benchmarks:
        return NOT_MEASURED
    lines = [
        "| benchmark | figure | value | target | machine / date |",
        "|---|---|---|---|---|",
    ]
    for name, entry in benchmarks.items():
        units, targets = entry.get("units", {}), entry.get("targets", {})
        stamp = f"{entry.get('machine', '?')}, {entry.get('date', '?')}"
        title = entry.get("title", name)
        for figure, value in entry.get("figures", {}).items():
            lines.append(
                "| "
                + " | ".join(
                    cell(c)
                    for c in (
                        title,
                        figure,
                        format_value(value, units.get(figure)),
                        targets.get(figure, "—"),
                        stamp,
                    )
                )
                + " |"
            )
    return "\n".join(lines)


def rewrite_readme(readme: Path, table: str) -> None:
    text = readme.read_text(encoding="utf-8")
    if text.count(START) != 1 or text.count(END) != 1 or text.index(START) > text.index(END):
        raise ValueError(f"{readme}: expected one '{START}' line followed by one '{END}' line")
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    readme.write_text(f"{head}{START}\n{table}\n{END}{tail}", encoding="utf-8")
    print(f"rewrote the results table in {readme}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bench-dir", type=Path, default=ROOT / "outputs" / "bench")
    parser.add_argument("--results", type=Path, default=ROOT / "benchmarks" / "results.json")
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    parser.add_argument(
        "--no-collect", action="store_true", help="skip outputs/bench; rebuild from results.json"
    )
    args = parser.parse_args(argv)

    if args.no_collect:
        results = load_results(args.results)
    else:
        results = merge(args.results, args.bench_dir)
    rewrite_readme(args.readme, render_table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
