"""Windowed local bundle adjustment: the last K keyframes' poses and the points they see.

Same residuals as the pose-only optimisation (:mod:`scdepth_mini.slam.optimize`: 3-dof with
depth, 2-dof without, χ² weighted by invSigma2) and the same per-edge Huber kernel as IRLS
weights, now over poses AND points. The oldest keyframe of the window is held fixed (it
anchors the gauge); points are free. Levenberg–Marquardt with analytic Jacobians; each step
eliminates the points first (their 3×3 blocks are independent: the Schur complement), so
the dense system left is only 6·(K−1) wide.

Older keyframes that observe the window's points take part as fixed poses (ORB-SLAM2's
"fixed keyframes" of its local BA): a point's first observation, the one with the depth it
was made from, stays in the problem even after its keyframe has left the window. Without
them the window's points keep only the observations inside it, and since the depth row of
the residual is weak (Δu_R = bf·Δz/z², under a pixel for a 10 % depth error at this
library's virtual baseline) the window drifts almost like a monocular one (room seed 1000,
300 frames, GT depth, 5-keyframe window: ATE 0.84 % without BA, 3.26 % with the window
alone, 1.14 % with the older keyframes).

Status: on for network depth (``pseudo_rgbd.tracker_config("model")``; bench_slam's
``*_no_ba`` rows show what it gains there), off by default otherwise
(``TrackerConfig.local_ba``): with ground-truth depth the points are right from the start
and the BA can only let them drift a little.

Shapes: poses T_c_w (K,4,4); points (P,3) world; observations (E,) of (keyframe, point).
"""
from __future__ import annotations

import numpy as np

from scdepth_mini.slam.mapping import KeyFrame, Map
from scdepth_mini.slam.optimize import (CHI2_2DOF, CHI2_3DOF, apply_update, chi2_of, huber_weight, jacobians,
                                         residuals)



def _edges(kfs: "list[KeyFrame]", points: np.ndarray):
    """Stack the keyframes' observations of the map points ``points`` (sorted ids): kf index
    (E,), point id (E,), uv (E,2), ur (E,), s2 (E,)."""
    keep = [np.isin(kf.point_ids, points) for kf in kfs]
    kf_of = np.concatenate([np.full(int(m.sum()), k) for k, m in enumerate(keep)])
    cat = lambda name: np.concatenate([getattr(kf, name)[m] for kf, m in zip(kfs, keep)])  # noqa: E731
    return kf_of, cat("point_ids"), cat("obs_uv"), cat("obs_ur"), cat("inv_sigma2")


class _Problem:
    """Edges of the window: weighted residuals and their Jacobians w.r.t. the free keyframe
    poses (left perturbation ξ, 6 each) and the points (3 each); ∂e/∂X_w = ∂e/∂ρ · R_c_w."""

    def __init__(self, kf_of, local_pt, uv, ur, s2, K, bf):
        self.kf_of, self.pt, self.uv, self.ur, self.s2, self.K, self.bf = kf_of, local_pt, uv, ur, s2, K, bf

    def evaluate(self, poses, pts, jac: bool = True):
        """e (E,3), J_pose (E,3,6), J_pt (E,3,3) (third rows zero for edges without depth)."""
        E = len(self.kf_of)
        e, J_pose, J_pt = np.empty((E, 3)), np.zeros((E, 3, 6)), np.zeros((E, 3, 3))
        for k, T in enumerate(poses):
            sel = self.kf_of == k
            e[sel], p_c, _ = residuals(T, pts[self.pt[sel]], self.uv[sel], self.ur[sel], self.K, self.bf)
            if jac:
                J_pose[sel] = jacobians(p_c, self.K, self.bf, self.ur[sel] >= 0)
                J_pt[sel] = J_pose[sel][:, :, :3] @ T[:3, :3]
        return e, J_pose, J_pt


def _schur_step(prob: _Problem, e, J_pose, J_pt, w, n_fixed: int, n_free: int, n_pts: int, lam: float):
    """Solve the damped normal equations by eliminating the points (3×3 blocks) first; the
    first ``n_fixed`` poses are held."""
    free = prob.kf_of >= n_fixed
    J_pose = J_pose * free[:, None, None]
    col = np.clip(prob.kf_of - n_fixed, 0, None)
    Hpp = np.zeros((n_free, 6, n_free, 6))
    np.add.at(Hpp, (col, slice(None), col), np.einsum("e,eki,ekj->eij", w, J_pose, J_pose))
    Hpp = Hpp.reshape(6 * n_free, 6 * n_free)
    Hxx = np.zeros((n_pts, 3, 3))
    np.add.at(Hxx, prob.pt, np.einsum("e,eki,ekj->eij", w, J_pt, J_pt))
    Hpx = np.zeros((n_free, 6, n_pts, 3))
    np.add.at(Hpx, (col, slice(None), prob.pt), np.einsum("e,eki,ekj->eij", w, J_pose, J_pt))
    Hpx = Hpx.reshape(6 * n_free, 3 * n_pts)
    gp = np.zeros((n_free, 6))
    np.add.at(gp, col, np.einsum("e,eki,ek->ei", w, J_pose, e))
    gx = np.zeros((n_pts, 3))
    np.add.at(gx, prob.pt, np.einsum("e,eki,ek->ei", w, J_pt, e))
    Hpp += lam * np.diag(np.diag(Hpp) + 1e-9)
    Hxx = Hxx + lam * (Hxx * np.eye(3)) + 1e-9 * np.eye(3)
    Hxx_inv = np.linalg.inv(Hxx)
    HpxD = (Hpx.reshape(6 * n_free, n_pts, 3)[:, :, None, :] @ Hxx_inv[None]).reshape(6 * n_free, 3 * n_pts)
    S = Hpp - HpxD @ Hpx.T
    dp = np.linalg.solve(S, -(gp.ravel() - HpxD @ gx.ravel()))
    dx = -np.einsum("pij,pj->pi", Hxx_inv, gx + (Hpx.T @ dp).reshape(n_pts, 3))
    return dp.reshape(n_free, 6), dx


def _cost(prob, poses, pts, w):
    e = prob.evaluate(poses, pts, jac=False)[0]
    return float((w * (e**2).sum(1)).sum())


def local_bundle_adjustment(world: Map, K: np.ndarray, bf: float, window: int = 5, iterations: int = 10) -> float:
    """Refine the last ``window`` keyframes (oldest fixed) and their points in ``world`` in
    place by Levenberg–Marquardt with IRLS Huber weights; returns the final weighted cost.
    Older keyframes that observe those points take part as fixed poses (ORB-SLAM2's fixed
    keyframes of the local BA): they keep each point tied to the depth it was made from."""
    kfs = world.keyframes[-window:]
    if len(kfs) < 2:
        return 0.0
    points = np.unique(np.concatenate([kf.point_ids for kf in kfs]))
    older = [kf for kf in world.keyframes[:-window] if np.isin(kf.point_ids, points).any()]
    n_fixed = len(older) + 1
    kf_of, pid, uv, ur, s2 = _edges(older + kfs, points)
    local_pt = np.searchsorted(points, pid)
    prob = _Problem(kf_of, local_pt, uv, ur, s2, K, bf)
    poses, pts = [kf.T_c_w for kf in older + kfs], world.points[points].copy()
    delta2 = np.where(ur >= 0, CHI2_3DOF, CHI2_2DOF)
    lam, cost = 1e-3, 0.0
    for _ in range(iterations):
        e, J_pose, J_pt = prob.evaluate(poses, pts)
        w = s2 * huber_weight(chi2_of(e, s2), delta2)
        cost = float((w * (e**2).sum(1)).sum())
        dp, dx = _schur_step(prob, e, J_pose, J_pt, w, n_fixed, len(kfs) - 1, len(points), lam)
        new_poses = poses[:n_fixed] + [apply_update(T, d) for T, d in zip(poses[n_fixed:], dp)]
        new_cost = _cost(prob, new_poses, pts + dx, w)
        if new_cost < cost:
            poses, pts, lam = new_poses, pts + dx, max(lam / 10, 1e-7)
            if cost - new_cost < 1e-6 * cost:
                cost = new_cost
                break
            cost = new_cost
        else:
            lam *= 10
    world.points[points] = pts
    world.keyframes[-len(kfs):] = [KeyFrame(kf.index, T, kf.point_ids, kf.obs_uv, kf.obs_ur, kf.inv_sigma2)
                                   for kf, T in zip(kfs, poses[len(older):])]
    return cost
