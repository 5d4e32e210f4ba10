"""Chapter 10 — visual odometry metrics: Umeyama alignment (with and without scale), the ATE
after alignment, and one KITTI segment error (the library's
:mod:`scdepth_mini.metrics.trajectory` and :mod:`scdepth_mini.metrics.odometry`)."""
from __future__ import annotations

import numpy as np
import torch

from scdepth_mini import geometry
from scdepth_mini.course.questions.inputs import generator, size, uniform
from scdepth_mini.course.registry import question
from scdepth_mini.metrics import odometry, trajectory


def _rotation(g: torch.Generator, limit: float = 3.0) -> torch.Tensor:
    """A random rotation (3,3) float64."""
    return geometry.euler_to_mat(uniform(g, (1, 3), -limit, limit, torch.float64))[0]


def _umeyama(x, y, with_scale):
    R, t, s = trajectory.umeyama_alignment(x, y, with_scale)
    return R, t, s


def _similar(g: torch.Generator, x: torch.Tensor, noise: float) -> torch.Tensor:
    """s R x + t + noise for a random similarity."""
    s = float(uniform(g, (1,), 0.3, 3.0, torch.float64))
    t = uniform(g, (3,), -5.0, 5.0, torch.float64)
    return s * x @ _rotation(g).T + t + noise * uniform(g, x.shape, -1.0, 1.0, torch.float64)


def _umeyama_edge():
    g = generator(101)
    x = uniform(g, (6, 3), -2.0, 2.0, torch.float64)
    mirrored = _similar(g, x, 0.0) * torch.tensor([1.0, 1.0, -1.0], dtype=torch.float64)  # no rotation fits
    flat = x.clone()
    flat[:, 2] = 0.0  # coplanar points: the covariance has rank 2
    return [{"x": x, "y": mirrored, "with_scale": True},
            {"x": x, "y": mirrored, "with_scale": False},
            {"x": flat, "y": _similar(g, flat, 0.01), "with_scale": True},
            {"x": x, "y": x.clone(), "with_scale": False}]


@question("umeyama_alignment", chapter="10", points=3, reference=_umeyama, edge=_umeyama_edge,
          rtol=1e-6, atol=1e-8, library=("ate_result", "apply_alignment"),
          hint="centre both point sets, take the SVD of their cross-covariance (y against x, "
               "divided by N) and guard against a reflection; the scale compares the singular "
               "values with the spread of x only.")
def _umeyama_cases(seed: int) -> dict:
    g = generator(seed)
    x = uniform(g, (size(g, 4, 12), 3), -3.0, 3.0, torch.float64)
    return {"x": x, "y": _similar(g, x, 0.05), "with_scale": bool(size(g, 0, 1))}


def _trajectory(g: torch.Generator, n: int, step: float = 1.0) -> torch.Tensor:
    """(n,4,4) float64 T_w_c of a camera driving forward ~step metres per frame, turning slowly."""
    turn = torch.cumsum(uniform(g, (n, 3), -0.1, 0.1, torch.float64), 0)
    forward = geometry.euler_to_mat(turn)[:, :, 2] * step * uniform(g, (n, 1), 0.5, 1.5, torch.float64)
    position = torch.cumsum(forward, 0) - forward[:1]
    return geometry.pose_vec_to_mat(torch.cat([position, turn], 1))


def _estimate(g: torch.Generator, gt: torch.Tensor, noise: float, moved: bool = True) -> torch.Tensor:
    """gt with noisy positions and rotations, seen in another frame at another scale if ``moved``."""
    wobble = torch.cat([noise * uniform(g, (len(gt), 3), -1, 1, torch.float64),
                        0.1 * noise * uniform(g, (len(gt), 3), -1, 1, torch.float64)], 1)
    est = gt @ geometry.pose_vec_to_mat(wobble)
    if not moved:
        return est
    frame = geometry.pose_vec_to_mat(torch.cat([uniform(g, (1, 3), -3, 3, torch.float64),
                                                uniform(g, (1, 3), -1, 1, torch.float64)], 1))[0]
    est = frame @ est
    est[:, :3, 3] *= float(uniform(g, (1,), 0.3, 3.0, torch.float64))
    return est


def _ate(gt_T_w_c, est_T_w_c, align):
    return trajectory.ate(gt_T_w_c, est_T_w_c, align)


def _ate_edge():
    g = generator(102)
    gt = _trajectory(g, 6)
    scaled = gt.clone()
    scaled[:, :3, 3] *= 0.5
    return [{"gt_T_w_c": gt, "est_T_w_c": gt.clone(), "align": "none"},
            {"gt_T_w_c": gt, "est_T_w_c": scaled, "align": "se3"},
            {"gt_T_w_c": gt, "est_T_w_c": scaled, "align": "sim3"}]


@question("ate_rmse", chapter="10", points=2, reference=_ate, edge=_ate_edge, rtol=1e-6, atol=1e-8,
          library=("ate", "ate_result", "apply_alignment"),
          hint="only the camera positions enter: align the estimate's positions onto the GT's "
               "(not the other way round), then take the root of the mean squared distance.")
def _ate_cases(seed: int) -> dict:
    g = generator(seed)
    gt = _trajectory(g, size(g, 4, 15))
    align = ("none", "se3", "sim3")[size(g, 0, 2)]
    return {"gt_T_w_c": gt, "est_T_w_c": _estimate(g, gt, 0.2), "align": align}


def _segment(gt_T_w_c, est_T_w_c, first, length):
    """One segment: the devkit's errors over the poses from ``first`` on, lengths (length,)."""
    n = len(gt_T_w_c)
    result = odometry.kitti_odometry_errors(gt_T_w_c[first:], est_T_w_c[first:], lengths=(length,), step=n)
    assert result.num_segments == 1
    return result.t_err_percent, result.r_err_deg_per_100m


def _path(gt: torch.Tensor) -> np.ndarray:
    steps = torch.linalg.norm(gt[1:, :3, 3] - gt[:-1, :3, 3], dim=1).numpy()
    return np.concatenate([[0.0], np.cumsum(steps)])


def _segment_edge():
    g = generator(103)
    line = torch.eye(4, dtype=torch.float64).repeat(12, 1, 1)
    line[:, 2, 3] = torch.arange(12, dtype=torch.float64)  # 1 m per frame: dist is exact
    est = _estimate(g, line, 0.1, moved=False)
    return [{"gt_T_w_c": line, "est_T_w_c": est, "first": 2, "length": 5.0},  # last = 8, not 7
            {"gt_T_w_c": line, "est_T_w_c": line.clone(), "first": 0, "length": 3.5}]


@question("kitti_segment_error", chapter="10", points=2, reference=_segment, edge=_segment_edge,
          rtol=1e-6, atol=1e-4, library=("kitti_odometry_errors", "rotation_angle", "inverse_poses"),
          hint="the segment's end is found with the GT path length, accumulated frame to frame "
               "(not the straight-line distance); compare the two relative motions over the "
               "segment and divide by the segment length you were given.")
def _segment_cases(seed: int) -> dict:
    g = generator(seed)
    gt = _trajectory(g, size(g, 15, 30))
    dist = _path(gt)
    first = size(g, 0, len(gt) // 3)
    room = dist[-1] - dist[first] - 1.0  # leave a frame after the segment's end
    length = float(uniform(g, (1,), 0.3, 0.9, torch.float64)) * room
    return {"gt_T_w_c": gt, "est_T_w_c": _estimate(g, gt, 0.05, moved=False), "first": first,
            "length": float(length)}
