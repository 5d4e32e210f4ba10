"""The one place benchmark scripts write their figures: outputs/bench/<name>.json."""
from __future__ import annotations

import json
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parents[1] / "outputs" / "bench"


def write_figures(name: str, figures: dict, out: "Path | None" = None) -> Path:
    """Write ``figures`` (flat name -> number/string, optional "_meta") as JSON and say where."""
    out = Path(out) if out is not None else BENCH_DIR / f"{name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=1) + "\n")
    print(f"wrote {out}")
    return out


def _last_record(name: str) -> "dict | None":
    """The last outputs/bench/<name>.json as written (None if there is none)."""
    path = BENCH_DIR / f"{name}.json"
    return json.loads(path.read_text()) if path.is_file() else None


def previous_figures(name: str) -> dict:
    """The figures of the last outputs/bench/<name>.json (without "_meta"; {} if none): what a
    partial re-run (one scene, some chapters) merges its new figures into."""
    old = _last_record(name) or {}
    old.pop("_meta", None)
    return old


def previous_meta(name: str) -> dict:
    """The "_meta" of the last outputs/bench/<name>.json ({} if none): lets a partial re-run
    check it keeps rows measured with the same settings."""
    return (_last_record(name) or {}).get("_meta", {})


def previous_details(name: str) -> dict:
    """The "details" of the last record of ``name``: outputs/bench/<name>.json's, else the
    committed benchmarks/results.json's ({} if neither has any)."""
    record = _last_record(name)
    if record is not None:
        return record.get("_meta", {}).get("details", {})
    results = Path(__file__).resolve().parent / "results.json"
    if results.is_file():
        return json.loads(results.read_text()).get("benchmarks", {}).get(name, {}).get("details", {})
    return {}
