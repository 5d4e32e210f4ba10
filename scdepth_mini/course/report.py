"""Grade sheets: one row per student (CSV), per-case feedback (JSON), per-student markdown."""
from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path


def combine(questions: dict, students: dict, done: dict) -> dict:
    """Merge notebook results into one record per student (best notebook per question)."""
    records = []
    for sid, notebooks in students.items():
        results = [done[(sid, nb)] for nb in notebooks]
        best: dict = {}
        for nb in results:
            for qid, r in nb.questions.items():
                if qid not in best or r.points > best[qid]["points"]:
                    best[qid] = dataclasses.asdict(r)
        for qid, q in questions.items():
            best.setdefault(qid, {"id": qid, "points": 0.0, "max_points": q.points, "status": "not submitted",
                                  "notebook": "", "cases": [], "flags": []})
        flags = sorted({f for nb in results for f in nb.flags}
                       | {f"{qid}: calls the library" for qid, r in best.items() if r["status"] == "calls the library"})
        records.append({
            "student": sid,
            "total": round(sum(r["points"] for r in best.values()), 2),
            "max_total": round(sum(q.points for q in questions.values()), 2),
            "questions": {qid: best[qid] for qid in questions},
            "notebooks": [{"path": nb.path, "chapter": nb.chapter, "notes": nb.notes, "flags": nb.flags}
                          for nb in results],
            "flags": flags,
        })
    return {"questions": {qid: {"chapter": q.chapter, "points": q.points, "function": q.function}
                          for qid, q in questions.items()},
            "students": records}


def _finite(x):
    """JSON has no inf/NaN: write them as null."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    return x


def write_csv(grades: dict, path: Path) -> None:
    """student, one column of points per question (chapter order), total, flags."""
    qids = list(grades["questions"])
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["student", *qids, "total", "flags"])
        for s in grades["students"]:
            writer.writerow([s["student"], *(f"{s['questions'][q]['points']:g}" for q in qids),
                             f"{s['total']:g}", "; ".join(s["flags"])])


def write_json(grades: dict, path: Path) -> None:
    Path(path).write_text(json.dumps(_finite(grades), indent=1, sort_keys=True) + "\n", encoding="utf-8")


def feedback_markdown(student: dict, hints: dict) -> str:
    """The feedback page of one student: points, what went wrong per question, notebook notes."""
    lines = [f"# Feedback for {student['student']}", "",
             f"Total: **{student['total']:g} / {student['max_total']:g}**", "",
             "| question | points | status |", "|---|---|---|"]
    for qid, r in student["questions"].items():
        lines.append(f"| {qid} | {r['points']:g} / {r['max_points']:g} | {r['status']} |")
    for qid, r in student["questions"].items():
        if r["status"] in ("passed", "not submitted"):
            continue
        lines += ["", f"## {qid}", ""]
        if r["status"] in ("not attempted", "not defined"):
            lines.append(f"- {r['status']}")
            continue
        for i, case in enumerate(r["cases"]):
            if not case.get("passed"):
                lines.append(f"- hidden case {i}: {case.get('message') or case.get('status')}")
        lines += [f"- flag: {f}" for f in r["flags"]]
        if qid in hints:
            lines.append(f"- hint: {hints[qid]}")
    for nb in student["notebooks"]:
        if nb["notes"] or nb["flags"]:
            lines += ["", f"## Notebook {Path(nb['path']).name}", ""]
            lines += [f"- {n}" for n in nb["notes"]] + [f"- flag: {f}" for f in nb["flags"]]
    return "\n".join(lines) + "\n"


def write_feedback(grades: dict, folder: Path, hints: dict) -> list[Path]:
    """One ``<student>.md`` per student in ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for s in grades["students"]:
        path = folder / f"{s['student']}.md"
        path.write_text(feedback_markdown(s, hints), encoding="utf-8")
        paths.append(path)
    return paths
