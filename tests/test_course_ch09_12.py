"""The questions of chapters 09-12: every reference passes its own public and secret cases, the
solutions pass them for several secrets, typical mistakes fail, hints give no solution text,
and the references that are composed from library pieces agree with the library's public
functions."""
import re
from pathlib import Path

import nbformat
import numpy as np
import pytest
import torch

from scdepth_mini.course.registry import chapter_questions, get_question
from scdepth_mini.course.checks import run_case
from scdepth_mini.metrics.depth import scale_consistency

ROOT = Path(__file__).resolve().parents[1]
CHAPTERS = {"09": "ch09_evaluation", "10": "ch10_odometry", "11": "ch11_pseudo_rgbd", "12": "ch12_tsdf"}
BLOCK = re.compile(r"# BEGIN SOLUTION\n(.*?)\n\s*# END SOLUTION", re.S)
SECRETS = (3, 4711)


def cells(chapter: str) -> list[str]:
    nb = nbformat.read(ROOT / "solutions" / f"{CHAPTERS[chapter]}.ipynb", 4)
    return [c.source for c in nb.cells if c.cell_type == "code"]


def solution_functions(chapter: str, edits: "dict[str, str] | None" = None) -> dict:
    """The chapter's imports and functions, executed (each ``old -> new`` in ``edits`` applied)."""
    source = "\n\n".join(c for c in cells(chapter) if c.startswith(("import", "def")))
    for old, new in (edits or {}).items():
        assert old in source, old
        source = source.replace(old, new)
    namespace: dict = {}
    exec(compile(source, f"solutions/{CHAPTERS[chapter]}", "exec"), namespace)
    return namespace


def all_cases(q, secrets=SECRETS):
    out = q.public_cases()
    for secret in secrets:
        out += q.secret_cases(secret)
    return out


def passes(q, fn, cases) -> list[bool]:
    return [run_case(q, fn, case, 20.0)[1].passed for case in cases]


@pytest.mark.parametrize("chapter", sorted(CHAPTERS))
def test_chapter_has_graded_questions(chapter):
    questions = chapter_questions(chapter)
    assert 2 <= len(questions) <= 4
    assert all(q.points > 0 and q.hint and q.edge() for q in questions)
    functions = solution_functions(chapter)
    assert all(callable(functions.get(q.function)) for q in questions)


@pytest.mark.parametrize("qid", [q.id for c in sorted(CHAPTERS) for q in chapter_questions(c)])
def test_reference_passes_its_own_cases(qid):
    q = get_question(qid)
    assert all(passes(q, q.reference, all_cases(q)))


@pytest.mark.parametrize("chapter", sorted(CHAPTERS))
def test_solutions_pass_public_and_secret_cases(chapter):
    functions = solution_functions(chapter)
    for q in chapter_questions(chapter):
        results = passes(q, functions[q.function], all_cases(q, SECRETS + (20240613,)))
        assert all(results), (q.id, results)


MISTAKES = [
    ("09", "median_scaled_errors", {"torch.quantile(g, 0.5) / torch.quantile(p, 0.5)": "g.median() / p.median()"}),
    ("09", "median_scaled_errors", {"torch.clamp(p * ratio, 1e-3, max_depth)": "torch.clamp(p, 1e-3, max_depth) * ratio"}),
    ("09", "scale_ratios", {"relative.std(correction=0)": "relative.std()"}),
    ("10", "umeyama_alignment", {"signs[2] = -1.0": "pass"}),
    ("10", "ate_rmse", {"umeyama_alignment(p, g,": "umeyama_alignment(g, p,"}),
    ("10", "kitti_segment_error", {"travelled > travelled[first]": "travelled >= travelled[first]"}),
    ("11", "right_coordinate", {"torch.full_like(u, -1.0)": "torch.zeros_like(u)"}),
    ("11", "stereo_residual", {"cam[:, 2].clamp(min=1e-6)": "cam[:, 2]"}),
    ("11", "robust_weights", {"torch.full_like(chi2, 5.991)": "torch.full_like(chi2, 7.815)"}),
    ("12", "voxel_centres", {"+ 0.5) * voxel_size": ") * voxel_size"}),
    ("12", "tsdf_update", {"ahead = z > 0": "ahead = z != 0"}),
    ("12", "tsdf_update", {" & (sdf > -trunc)": ""}),
]


@pytest.mark.parametrize("chapter, qid, edits", MISTAKES, ids=lambda x: x if isinstance(x, str) else "")
def test_typical_mistakes_fail(chapter, qid, edits):
    q = get_question(qid)
    wrong = solution_functions(chapter, edits)[q.function]
    assert not all(passes(q, wrong, all_cases(q)))


@pytest.mark.parametrize("chapter", sorted(CHAPTERS))
def test_hints_give_no_solution_text(chapter):
    lines = set()
    for source in cells(chapter):
        for block in BLOCK.findall(source):
            lines |= {l.strip() for l in block.split("\n") if len(l.strip()) >= 12}
    for q in chapter_questions(chapter):
        assert not any(l in q.hint for l in lines), q.id
        assert not re.search(r"torch\.|np\.|\breturn\b|==|\w\(", q.hint), q.id  # prose, not code


def test_scale_ratios_reference_agrees_with_the_library():
    q = get_question("scale_ratios")
    for case in all_cases(q):
        ratios, spread = q.reference(**case)
        lib = scale_consistency(case["gt"], case["pred"], dataset="nyu", protocol="paper",
                                max_depth=case["max_depth"])
        np.testing.assert_allclose(ratios, lib.ratios, rtol=1e-3)
        np.testing.assert_allclose(spread, lib.std_normalised, rtol=1e-3, atol=1e-6)


def test_tsdf_cases_update_some_voxels_and_leave_others():
    q = get_question("tsdf_update")
    changed = []
    for case in q.public_cases():
        _, weight = q.reference(**case)
        changed.append(float((weight != case["weight"]).double().mean()))
    assert min(changed) > 0.05 and any(c < 1.0 for c in changed), changed
    fresh = q.edge()[0]
    tsdf, weight = q.reference(**fresh)
    assert (weight > 0).any() and bool((tsdf[weight == 0] == 1).all())
    blind = q.edge()[1]
    assert torch.equal(q.reference(**blind)[1], blind["weight"])  # no measurement: nothing changes
