"""Pose-only optimisation (ORB-SLAM2's ``Optimizer::PoseOptimization``) with IRLS Huber.

Residual of one observation (REFERENCE_FACTS §10), with ``X_c = T_c_w X_w`` = (X, Y, Z):
    with depth (3 dof):    e = (u, v, u_R) − (fx X/Z + cx, fy Y/Z + cy, fx X/Z + cx − bf/Z)
    without depth (2 dof): e = (u, v) − (fx X/Z + cx, fy Y/Z + cy)
"Without depth" means u_R < 0, as in ORB-SLAM2 (so a near point at the left border, where
u − bf/d < 0, also counts as a 2-dof edge).
    χ² = invSigma2 · ‖e‖²   (invSigma2 = 1.2^(−2·octave))
The robust kernel is Huber on the whole edge's χ² (δ² = 7.815 for 3 dof, 5.991 for 2 dof),
applied as iteratively re-weighted least squares with weight ``min(1, δ/√χ²)`` — scipy's
``least_squares(loss="huber")`` would apply it per component instead. Four rounds of up to
10 Levenberg–Marquardt iterations; after each round every edge is re-classified as inlier
(χ² ≤ δ²) or outlier, outliers are left out of the next round, and the last round runs
without the kernel.

The update is a left perturbation ``T_c_w ← [exp(φ^), ρ; 0, 1] · T_c_w`` with ξ = (ρ, φ),
so ∂X_c/∂ξ = [I | −X_c^].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CHI2_3DOF = 7.815  # 95 % of χ²(3)
CHI2_2DOF = 5.991  # 95 % of χ²(2)
ROUNDS = 4
ITERATIONS = 10


@dataclass(frozen=True)
class PoseResult:
    """T_c_w (4,4) refined; inlier (M,) bool; chi2 (M,) of the final pose; n_inliers."""
    T_c_w: np.ndarray
    inlier: np.ndarray
    chi2: np.ndarray

    @property
    def n_inliers(self) -> int:
        return int(self.inlier.sum())


def so3_exp(phi: np.ndarray) -> np.ndarray:
    """Rotation matrix (3,3) of the axis-angle vector (3,) (Rodrigues)."""
    theta = float(np.linalg.norm(phi))
    k = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])
    if theta < 1e-12:
        return np.eye(3) + k
    k = k / theta
    return np.eye(3) + np.sin(theta) * k + (1 - np.cos(theta)) * (k @ k)


def residuals(T_c_w, points_w, obs_uv, obs_ur, K, bf):
    """e (M,3) (third column 0 where obs_ur < 0), X_c (M,3) and the stereo flag (M,)."""
    p_c = points_w @ T_c_w[:3, :3].T + T_c_w[:3, 3]
    z = np.where(p_c[:, 2] > 1e-6, p_c[:, 2], 1e-6)
    u = K[0, 0] * p_c[:, 0] / z + K[0, 2]
    v = K[1, 1] * p_c[:, 1] / z + K[1, 2]
    stereo = obs_ur >= 0
    e = np.stack([obs_uv[:, 0] - u, obs_uv[:, 1] - v, np.where(stereo, obs_ur - (u - bf / z), 0.0)], axis=1)
    return e, p_c, stereo


def jacobians(p_c: np.ndarray, K: np.ndarray, bf: float, stereo: "np.ndarray | None" = None) -> np.ndarray:
    """∂e/∂ξ (M,3,6) of the residuals above (e = obs − pred, so the sign is negative); the
    third row is zero where ``stereo`` (M,) is False (no depth: a 2-dof edge)."""
    fx, fy = K[0, 0], K[1, 1]
    x, y = p_c[:, 0], p_c[:, 1]
    z = np.where(p_c[:, 2] > 1e-6, p_c[:, 2], 1e-6)
    m = len(p_c)
    d_pred = np.zeros((m, 3, 3))  # ∂pred/∂X_c
    d_pred[:, 0, 0], d_pred[:, 0, 2] = fx / z, -fx * x / z**2
    d_pred[:, 1, 1], d_pred[:, 1, 2] = fy / z, -fy * y / z**2
    d_pred[:, 2, 0], d_pred[:, 2, 2] = fx / z, -fx * x / z**2 + bf / z**2
    d_x = np.zeros((m, 3, 6))  # ∂X_c/∂ξ = [I | −X_c^]
    d_x[:, :, :3] = np.eye(3)
    d_x[:, 0, 4], d_x[:, 0, 5] = p_c[:, 2], -p_c[:, 1]
    d_x[:, 1, 3], d_x[:, 1, 5] = -p_c[:, 2], p_c[:, 0]
    d_x[:, 2, 3], d_x[:, 2, 4] = p_c[:, 1], -p_c[:, 0]
    J = -d_pred @ d_x
    if stereo is not None:
        J[~stereo, 2] = 0.0
    return J


def huber_weight(chi2: np.ndarray, delta2: np.ndarray) -> np.ndarray:
    """IRLS weight of a Huber kernel on χ²: 1 inside, δ/√χ² outside (per edge, not per component)."""
    return np.where(chi2 <= delta2, 1.0, np.sqrt(delta2 / np.maximum(chi2, 1e-300)))


def chi2_of(e: np.ndarray, inv_sigma2: np.ndarray) -> np.ndarray:
    return inv_sigma2 * (e**2).sum(axis=1)


def apply_update(T_c_w: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """[exp(φ^), ρ] · T_c_w for ξ = (ρ, φ) (6,)."""
    D = np.eye(4)
    D[:3, :3], D[:3, 3] = so3_exp(xi[3:]), xi[:3]
    return D @ T_c_w


def _lm(T, points_w, obs_uv, obs_ur, inv_s2, K, bf, use: np.ndarray, robust: bool, iters: int):
    """Levenberg–Marquardt on the edges ``use`` (IRLS weights re-computed every iteration);
    stops early once an accepted step lowers the weighted cost by less than 1e-6 (relative)."""
    delta2 = np.where(obs_ur >= 0, CHI2_3DOF, CHI2_2DOF)[use]
    pts, uv, ur, s2 = points_w[use], obs_uv[use], obs_ur[use], inv_s2[use]
    lam = 1e-3
    e, p_c, _ = residuals(T, pts, uv, ur, K, bf)
    for _ in range(iters):
        w = s2 * (huber_weight(chi2_of(e, s2), delta2) if robust else 1.0)
        J = jacobians(p_c, K, bf, ur >= 0)
        sw = np.sqrt(w)[:, None, None]
        Jw = (J * sw).reshape(-1, 6)
        ew = (e * sw[:, :, 0]).reshape(-1)
        H, g, cost = Jw.T @ Jw, Jw.T @ ew, float(ew @ ew)
        xi = np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-9), -g)
        T_new = apply_update(T, xi)
        e_new, p_new, _ = residuals(T_new, pts, uv, ur, K, bf)
        cost_new = float((w * (e_new**2).sum(1)).sum())
        if cost_new < cost:
            T, e, p_c, lam = T_new, e_new, p_new, max(lam / 10, 1e-7)
            if cost - cost_new < 1e-6 * cost:
                break
        else:
            lam *= 10
    return T


def optimize_pose(T_c_w, points_w, obs_uv, obs_ur, inv_sigma2, K, bf, rounds: int = ROUNDS,
                  iterations: int = ITERATIONS) -> PoseResult:
    """Refine T_c_w (4,4) from M matches: points_w (M,3), obs_uv (M,2), obs_ur (M,) (−1 =
    no depth), inv_sigma2 (M,); returns the pose and the final inlier classification."""
    points_w, obs_uv = np.asarray(points_w, float), np.asarray(obs_uv, float)
    obs_ur, inv_sigma2 = np.asarray(obs_ur, float), np.asarray(inv_sigma2, float)
    m = len(points_w)
    if not (obs_uv.shape == (m, 2) and obs_ur.shape == (m,) and inv_sigma2.shape == (m,)):
        raise ValueError(f"optimize_pose: expected points (M,3), obs_uv (M,2), obs_ur (M,), inv_sigma2 "
                         f"(M,), got {points_w.shape}, {obs_uv.shape}, {obs_ur.shape}, {inv_sigma2.shape}")
    T = np.asarray(T_c_w, float).copy()
    delta2 = np.where(obs_ur >= 0, CHI2_3DOF, CHI2_2DOF)
    inlier = np.ones(m, bool)
    for r in range(rounds):
        if inlier.sum() < 3:
            break
        T = _lm(T, points_w, obs_uv, obs_ur, inv_sigma2, K, bf, inlier, robust=r < rounds - 1, iters=iterations)
        e, p_c, _ = residuals(T, points_w, obs_uv, obs_ur, K, bf)
        chi2 = chi2_of(e, inv_sigma2)
        inlier = (chi2 <= delta2) & (p_c[:, 2] > 0)
    e, p_c, _ = residuals(T, points_w, obs_uv, obs_ur, K, bf)
    chi2 = chi2_of(e, inv_sigma2)
    return PoseResult(T, (chi2 <= delta2) & (p_c[:, 2] > 0), chi2)
