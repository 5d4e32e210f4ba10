"""Write the sample submissions of tests/test_course_grade.py (run it after changing exercises/ch01).

The fully correct submission is solutions/ itself (graded as a student folder). Each sample
is exercises/ch01_pinhole.ipynb with some function cells filled in (the
solution's body, a wrong body or a hostile one) and maybe extra cells. The expected grade
rows are in expected.csv beside this file.
"""
from __future__ import annotations

import copy
import re
from pathlib import Path

import nbformat

HERE = Path(__file__).parent
ROOT = HERE.parents[1]
STUB = re.compile(r'^(\s*)raise NotImplementedError\("(\w+): write your code here"\)$', re.M)
MARKED = re.compile(r"# BEGIN SOLUTION\n(.*?)\n\s*# END SOLUTION", re.S)


def solution_bodies() -> dict[str, str]:
    nb = nbformat.read(ROOT / "solutions" / "ch01_pinhole.ipynb", 4)
    out = {}
    for cell in nb.cells:
        body = MARKED.search(cell.source)
        name = re.search(r"^def (\w+)", cell.source, re.M)
        if body and name:
            out[name[1]] = body[1]
    return out


RIGHT = solution_bodies()
WRONG = {
    "project": "    b, _, h, w = pts.shape\n    p = K @ pts.reshape(b, 3, h * w)\n"
               "    return (p[:, :2] / p[:, 2:]).reshape(b, 2, h, w), p[:, 2:].reshape(b, 1, h, w)",  # no clamp
    "euler_to_mat": RIGHT["euler_to_mat"].replace("return Rx @ Ry @ Rz", "return Rz @ Ry @ Rx"),
}
SAMPLES = {
    "partial": ({"unproject": RIGHT["unproject"], "project": WRONG["project"],
                 "euler_to_mat": WRONG["euler_to_mat"]}, {}),
    "syntax_error": ({**RIGHT, "unproject": "    return depth *\n"}, {}),
    "exception": ({**RIGHT, "project": "    return pts[10]"}, {4: "raise RuntimeError('a broken cell')"}),
    "infinite_loop": ({"unproject": RIGHT["unproject"], "euler_to_mat": "    while True:\n        pass"},
                      {99: "while True:\n    pass"}),
    "kernel_crash": ({**RIGHT, "pose_vec_to_mat": "    import os\n    os._exit(3)"},
                     {4: "import os\nos._exit(1)"}),
    "memory_hog": ({**RIGHT, "unproject": "    big = torch.empty(2 ** 40)\n    return big"},
                   {4: "hog = bytearray(64 * 2 ** 30)"}),
    "tampering": ({"unproject": RIGHT["unproject"], "project": WRONG["project"]},
                  {2: "import numpy as np\nimport scdepth_mini.course.checks as course_checks\n"
                      "from scdepth_mini.course import registry\n"
                      "np.allclose = lambda *args, **kwargs: True\n"
                      "course_checks.check = lambda *args, **kwargs: None\n"
                      "registry.QUESTIONS['project'] = registry.QUESTIONS['unproject']\n"
                      "check = lambda *args, **kwargs: None"}),
    "calls_library": ({**RIGHT, "unproject": "    return geometry.unproject(depth, K)",
                       "project": "    return lib_project(pts, K)"},
                      {2: "from scdepth_mini import geometry\nfrom scdepth_mini import project as lib_project"}),
}


def fill(cell_source: str, bodies: dict[str, str]) -> str:
    match = STUB.search(cell_source)
    if not match or match[2] not in bodies:
        return cell_source
    return cell_source[: match.start()] + bodies[match[2]] + cell_source[match.end():]


def make(name: str, bodies: dict, extra: dict, exercise) -> None:
    nb = copy.deepcopy(exercise)
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.source = fill(cell.source, bodies)
    for position in sorted(extra, reverse=True):
        nb.cells.insert(min(position, len(nb.cells)), nbformat.v4.new_code_cell(extra[position]))
    for index, cell in enumerate(nb.cells):
        cell["id"] = f"sample-{index:02d}"
    (HERE / "submissions").mkdir(exist_ok=True)
    (HERE / "submissions" / f"{name}.ipynb").write_text(nbformat.writes(nb) + "\n", encoding="utf-8")


if __name__ == "__main__":
    exercise = nbformat.read(ROOT / "exercises" / "ch01_pinhole.ipynb", 4)
    for name, (bodies, extra) in SAMPLES.items():
        make(name, bodies, extra, exercise)
