"""Chapter 11 — Pseudo-RGBD SLAM: the virtual right coordinate, the 3-dof stereo reprojection
residual and the per-edge IRLS Huber weights of the pose-only optimisation (the library's
:mod:`scdepth_mini.slam.frame` and :mod:`scdepth_mini.slam.optimize`)."""
from __future__ import annotations

import numpy as np
import torch

from scdepth_mini import geometry
from scdepth_mini.course.questions.inputs import generator, intrinsics, size, uniform
from scdepth_mini.course.registry import question
from scdepth_mini.slam import frame, optimize

F64 = torch.float64


def _numpy(*xs):
    return [x.numpy() if torch.is_tensor(x) else np.asarray(x, np.float64) for x in xs]


def _torch(*xs):
    """float64 tensors, so that a notebook falling back on a reference gets what an answer returns."""
    out = tuple(torch.as_tensor(np.asarray(x), dtype=F64) for x in xs)
    return out if len(out) > 1 else out[0]


def _right(u, depth, bf):
    return _torch(frame.right_coordinate(*_numpy(u, depth), bf))


def _right_edge():
    u = torch.tensor([0.0, 10.0, 20.0, 30.0], dtype=F64)
    return [{"u": u, "depth": torch.tensor([1.0, 0.0, -2.0, 1e-3], dtype=F64), "bf": 40.0},
            {"u": u[:1], "depth": torch.tensor([0.0], dtype=F64), "bf": 1.0}]


@question("right_coordinate", chapter="11", points=1, reference=_right, edge=_right_edge,
          rtol=1e-9, atol=1e-9,
          hint="a stereo camera with baseline·fx = bf sees a point at depth d shifted to the "
               "left by its disparity; keypoints without a usable depth get ORB-SLAM2's "
               "marker value instead.")
def _right_cases(seed: int) -> dict:
    g = generator(seed)
    n = size(g, 3, 12)
    depth = uniform(g, (n,), 0.3, 20.0, F64)
    depth = torch.where(uniform(g, (n,), 0, 1, F64) < 0.25, torch.zeros_like(depth), depth)
    return {"u": uniform(g, (n,), 0.0, 640.0, F64), "depth": depth,
            "bf": float(uniform(g, (1,), 5.0, 60.0, F64))}


def _residual(T_c_w, points_w, obs_uv, obs_ur, K, bf):
    e, _, _ = optimize.residuals(*_numpy(T_c_w, points_w, obs_uv, obs_ur, K), bf)
    return _torch(e)


def _scene(g: torch.Generator, m: int, ur_missing: float = 0.3, noise: float = 2.0) -> dict:
    """A camera pose, M world points in front of it and noisy (u, v, u_R) observations."""
    K = intrinsics(g, 1, 48, 64, F64)[0]
    T_c_w = geometry.pose_vec_to_mat(torch.cat([uniform(g, (1, 3), -1, 1, F64),
                                                uniform(g, (1, 3), -0.3, 0.3, F64)], 1))[0]
    p_c = torch.stack([uniform(g, (m,), -2, 2, F64), uniform(g, (m,), -1.5, 1.5, F64),
                       uniform(g, (m,), 1.0, 8.0, F64)], 1)
    T_w_c = torch.linalg.inv(T_c_w)
    points_w = p_c @ T_w_c[:3, :3].T + T_w_c[:3, 3]
    bf = float(uniform(g, (1,), 5.0, 40.0, F64))
    u = K[0, 0] * p_c[:, 0] / p_c[:, 2] + K[0, 2]
    v = K[1, 1] * p_c[:, 1] / p_c[:, 2] + K[1, 2]
    obs_uv = torch.stack([u, v], 1) + noise * uniform(g, (m, 2), -1, 1, F64)
    obs_ur = u - bf / p_c[:, 2] + noise * uniform(g, (m,), -1, 1, F64)
    obs_ur = torch.where(uniform(g, (m,), 0, 1, F64) < ur_missing, torch.full_like(obs_ur, -1.0), obs_ur)
    return {"T_c_w": T_c_w, "points_w": points_w, "obs_uv": obs_uv, "obs_ur": obs_ur, "K": K, "bf": bf}


def _residual_edge():
    behind = _scene(generator(111), 5)
    flip = torch.diag(torch.tensor([1.0, -1.0, -1.0, 1.0], dtype=F64))  # turn the camera around
    behind["T_c_w"] = flip @ behind["T_c_w"]  # every point now has Z < 0: Z counts as 1e-6
    return [_scene(generator(112), 4, ur_missing=1.0), _scene(generator(113), 6, noise=0.0), behind]


@question("stereo_residual", chapter="11", points=3, reference=_residual, edge=_residual_edge,
          rtol=1e-6, atol=1e-6, library=("residuals", "jacobians", "optimize_pose", "chi2_of"),
          hint="move the points into the camera first; the residual is observation minus "
               "prediction, and the third prediction is where a stereo partner would see the "
               "point. Edges whose observation has no right coordinate have only two dof.")
def _residual_cases(seed: int) -> dict:
    g = generator(seed)
    return _scene(g, size(g, 4, 15))


def _robust(e, obs_ur, inv_sigma2):
    e, obs_ur, inv_sigma2 = _numpy(e, obs_ur, inv_sigma2)
    chi2 = optimize.chi2_of(e, inv_sigma2)
    delta2 = np.where(obs_ur >= 0, optimize.CHI2_3DOF, optimize.CHI2_2DOF)
    return _torch(chi2, optimize.huber_weight(chi2, delta2))


def _edges(g: torch.Generator, m: int) -> dict:
    obs_ur = torch.where(uniform(g, (m,), 0, 1, F64) < 0.3, torch.full((m,), -1.0, dtype=F64),
                         uniform(g, (m,), 0.0, 640.0, F64))
    e = uniform(g, (m, 3), -6.0, 6.0, F64)
    e[:, 2] = torch.where(obs_ur < 0, torch.zeros(m, dtype=F64), e[:, 2])
    octave = torch.randint(0, 8, (m,), generator=g).to(F64)
    return {"e": e, "obs_ur": obs_ur, "inv_sigma2": 1.2 ** (-2 * octave)}


def _robust_edge():
    zero = {"e": torch.zeros(3, 3, dtype=F64), "obs_ur": torch.tensor([5.0, -1.0, 0.0], dtype=F64),
            "inv_sigma2": torch.ones(3, dtype=F64)}
    big = _edges(generator(121), 6)
    big["e"] = big["e"] * 100  # every edge an outlier
    return [zero, big]


@question("robust_weights", chapter="11", points=2, reference=_robust, edge=_robust_edge,
          rtol=1e-9, atol=1e-12, library=("huber_weight", "chi2_of", "optimize_pose"),
          hint="one χ² per edge, scaled by that keypoint's pyramid level; the threshold depends "
               "on how many dof the edge has. The weight treats the whole edge at once, "
               "never component by component, and is continuous at the threshold.")
def _robust_cases(seed: int) -> dict:
    g = generator(seed)
    return _edges(g, size(g, 4, 16))
