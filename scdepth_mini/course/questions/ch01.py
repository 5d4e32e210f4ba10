"""Chapter 01 — the pinhole camera and pose vectors: unproject, project, euler_to_mat,
pose_vec_to_mat (the library's :mod:`scdepth_mini.geometry`)."""
from __future__ import annotations

import math

import torch

from scdepth_mini import geometry
from scdepth_mini.course.questions.inputs import generator, intrinsics, size, uniform
from scdepth_mini.course.registry import question


def _project(pts, K):
    return geometry.project(pts, K)


def _unproject_edge():
    eye = torch.eye(3)[None]
    return [{"depth": torch.ones(1, 1, 1, 1), "K": eye},  # one pixel at the principal point
            {"depth": uniform(generator(7), (1, 1, 3, 4), 0.5, 2.0, torch.float64),
             "K": intrinsics(generator(8), 1, 3, 4, torch.float64)}]  # float64 stays float64


@question("unproject", chapter="01", points=2, reference=geometry.unproject, edge=_unproject_edge,
          hint="build the homogeneous pixel grid [u, v, 1] (u = column, pixel centres at "
               "integers), turn it into rays with the inverse intrinsics, then scale each ray by "
               "its z-depth; the result has z equal to the depth.")
def _unproject_cases(seed: int) -> dict:
    g = generator(seed)
    b, h, w = size(g, 1, 3), size(g, 2, 6), size(g, 2, 7)
    return {"depth": uniform(g, (b, 1, h, w), 0.5, 10.0), "K": intrinsics(g, b, h, w)}


def _project_edge():
    pts = torch.tensor([[[[0.0, 1.0, -1.0]], [[0.0, 2.0, 0.5]], [[2.0, 1e-5, -3.0]]]])  # (1,3,1,3)
    return [{"pts": pts, "K": intrinsics(generator(5), 1, 4, 4)}]  # z ≈ 0 and z < 0: the clamp


@question("project", chapter="01", points=2, reference=_project, edge=_project_edge,
          library=("reproject",),
          hint="multiply the points by K, clamp the third coordinate to at least 1e-3 before "
               "dividing by it, and return both the pixel coordinates and that clamped depth.")
def _project_cases(seed: int) -> dict:
    g = generator(seed)
    b, h, w = size(g, 1, 3), size(g, 2, 5), size(g, 2, 6)
    xy = uniform(g, (b, 2, h, w), -2.0, 2.0)
    z = uniform(g, (b, 1, h, w), 0.5, 8.0)
    return {"pts": torch.cat([xy, z], 1), "K": intrinsics(g, b, h, w)}


def _euler_edge():
    q = math.pi / 2
    return [{"angles": torch.zeros(1, 3)},
            {"angles": torch.tensor([[q, 0.0, 0.0], [0.0, q, 0.0], [0.0, 0.0, q], [q, q, q]])}]


@question("euler_to_mat", chapter="01", points=1, reference=geometry.euler_to_mat, edge=_euler_edge,
          library=("pose_vec_to_mat", "as_matrix", "_axis_rotations"),
          hint="write the three elementary rotations about x, y and z and multiply them in the "
               "order R = Rx @ Ry @ Rz; check each against a 90° turn by hand.")
def _euler_cases(seed: int) -> dict:
    g = generator(seed)
    return {"angles": uniform(g, (size(g, 1, 5), 3), -math.pi, math.pi)}


def _pose_edge():
    return [{"pose_vec": torch.zeros(1, 6)},
            {"pose_vec": torch.tensor([[1.0, -2.0, 3.0, 0.0, 0.0, 0.0]], dtype=torch.float64)}]


@question("pose_vec_to_mat", chapter="01", points=1, reference=geometry.pose_vec_to_mat,
          edge=_pose_edge, library=("as_matrix", "euler_to_mat", "_axis_rotations"),
          hint="the first three entries are the translation, the last three Euler angles; put "
               "R and t in the top three rows and [0, 0, 0, 1] in the last.")
def _pose_cases(seed: int) -> dict:
    g = generator(seed)
    b = size(g, 1, 4)
    return {"pose_vec": torch.cat([uniform(g, (b, 3), -3, 3), uniform(g, (b, 3), -1.5, 1.5)], 1)}
