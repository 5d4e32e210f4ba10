"""check(), answer_or_reference, the comparison, the registry and the static source checks."""
import ast
import math

import numpy as np
import pytest
import torch

from scdepth_mini import geometry
from scdepth_mini.course import answer_or_reference, check, get_question, load_questions
from scdepth_mini.course import static
from scdepth_mini.course.compare import compare, flatten
from scdepth_mini.course.registry import Question, register


def test_correct_function_passes(capsys):
    result = check("unproject", geometry.unproject)
    assert result.status == "passed" and result.ok and result.passed == result.total == 3
    assert result.max_error == 0.0
    assert "3/3 cases passed" in capsys.readouterr().out


def test_wrong_function_fails_with_error_and_hint(capsys):
    result = check("unproject", lambda depth, K: geometry.unproject(depth, K) * 1.01)
    out = capsys.readouterr().out
    assert result.status == "failed" and result.passed == 0
    assert 0.001 < result.max_error < 1.0
    assert "hint:" in out and "FAIL" in out and "largest error" in out


def test_raising_function_is_reported_not_raised(capsys):
    result = check("project", lambda pts, K: pts[99])
    assert result.status == "failed"
    assert "IndexError" in capsys.readouterr().out


def test_not_attempted(capsys):
    def stub(depth, K):
        raise NotImplementedError("unproject: write your code here")
    result = check("unproject", stub)
    assert result.status == "not attempted" and not result.ok
    assert "not attempted" in capsys.readouterr().out


def test_time_limit_per_case(capsys):
    def loop(angles):
        while True:
            pass
    result = check("euler_to_mat", loop, time_limit=0.3)
    assert result.status == "failed" and len(result.cases) == 1  # stops after the timeout
    assert "time limit" in capsys.readouterr().out


def test_wrong_shape_and_unknown_id_never_raise(capsys):
    assert check("euler_to_mat", lambda angles: torch.zeros(3, 3)).status == "failed"
    assert "shape" in capsys.readouterr().out
    assert check("no_such_question", print).status == "failed"
    assert "unknown question" in capsys.readouterr().out


def test_result_is_frozen():
    result = check("pose_vec_to_mat", geometry.pose_vec_to_mat, quiet=True)
    with pytest.raises(Exception):
        result.status = "failed"


def test_answer_or_reference(capsys):
    mine = lambda angles: geometry.euler_to_mat(angles)
    assert answer_or_reference("euler_to_mat", mine) is mine
    def stub(angles):
        raise NotImplementedError
    fallback = answer_or_reference("euler_to_mat", stub)
    assert fallback is get_question("euler_to_mat").reference
    assert "using the library's reference" in capsys.readouterr().out


def test_compare_rules():
    want = {"": np.ones((2, 3))}
    assert compare({"": np.ones((2, 3)) + 1e-7}, want, 1e-4, 1e-5).passed
    assert not compare({"": np.ones((3, 2))}, want, 1e-4, 1e-5).passed
    nan = np.ones((2, 3))
    nan[0, 0] = np.nan
    assert not compare({"": nan}, want, 1, 1).passed
    off = np.ones((2, 3))
    off[1, 2] = 5
    ignore = np.zeros((2, 3), bool)
    ignore[1, 2] = True
    assert not compare({"": off}, want, 1e-4, 1e-5).passed
    assert compare({"": off}, want, 1e-4, 1e-5, ignore).passed
    assert flatten((torch.ones(2), 3.0)).keys() == {"[0]", "[1]"}


def same_input(x, y) -> bool:
    """Equal case inputs: tensors by value, lists and tuples (of tensors) element-wise."""
    if torch.is_tensor(x):
        return torch.is_tensor(y) and torch.equal(x, y)
    if isinstance(x, (list, tuple)):
        return type(x) is type(y) and len(x) == len(y) and all(map(same_input, x, y))
    return x == y


def test_registry_cases_are_deterministic_and_references_run():
    questions = load_questions()
    assert {"unproject", "project", "euler_to_mat", "pose_vec_to_mat", "uv_to_grid", "inverse_warp",
            "ssim_loss_map", "photometric_map", "smoothness_loss"} <= set(questions)
    for q in questions.values():
        a, b = q.secret_cases(5), q.secret_cases(5)
        assert len(a) > len(q.public_cases()) - 1
        for x, y in zip(a, b):
            assert x.keys() == y.keys() and all(same_input(x[k], y[k]) for k in x)
        assert q.secret_cases(6)[0] is not None and q.hint and q.points > 0
        for case in a:
            assert all(math.isfinite(float(v.max())) for v in flatten(q.reference(**case)).values())


def test_register_rejects_duplicates():
    q = get_question("unproject")
    with pytest.raises(ValueError, match="already registered"):
        register(Question(**{**q.__dict__, "module": "elsewhere"}))
    with pytest.raises(ValueError, match="already grades"):
        register(Question(**{**q.__dict__, "id": "unproject_again"}))


def _trees(*cells):
    return [(i, ast.parse(c)) for i, c in enumerate(cells)]


@pytest.mark.parametrize("cells, flagged", [
    (["from scdepth_mini import geometry\ndef unproject(depth, K):\n    return geometry.unproject(depth, K)"], True),
    (["from scdepth_mini.geometry import unproject as u\ndef unproject(depth, K):\n    return u(depth, K)"], True),
    (["import scdepth_mini as s\nunproject = s.unproject"], True),
    (["def unproject(depth, K):\n    return __import__('scdepth_mini').geometry.unproject(depth, K)"], True),
    (["from scdepth_mini import pixel_grid\ndef unproject(depth, K):\n    return pixel_grid(1, 2, 3) * depth"], False),
])
def test_library_use(cells, flagged):
    trees = _trees(*cells)
    binding = static.definitions(trees)["unproject"]
    assert bool(static.library_use(binding, ("unproject",), trees)) == flagged


def test_tampering_detection():
    trees = _trees("import numpy as np\nimport torch\nimport signal\nimport scdepth_mini.course.checks as c",
                   "np.allclose = lambda *a: True", "torch.backends.cudnn.benchmark = True",
                   "setattr(c, 'check', print)", "signal.signal(signal.SIGALRM, signal.SIG_IGN)", "x = np.ones(3)")
    found = static.tampering(trees)
    assert any("np.allclose" in f for f in found) and any("c.check" in f for f in found)
    assert any("signal" in f for f in found)
    assert not any("cudnn" in f for f in found) and len(found) == 3
