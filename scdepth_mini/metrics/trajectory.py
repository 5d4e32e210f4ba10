"""Trajectory metrics: Umeyama alignment, ATE, RPE, KITTI odometry errors and the 5-frame
snippet protocol (REFERENCE_FACTS §7).

Every trajectory is a stack of camera-to-world poses ``T_w_c``: numpy arrays or torch
tensors of shape (N,4,4) or (N,3,4), metres. Inside they are float64 numpy (N,4,4). Each
rotation must be orthonormal (‖RᵀR − I‖_F ≤ 1e-6, |det R − 1| ≤ 1e-6); a failing pose is
named by its index. Alignment always moves the ESTIMATE onto the ground truth (GT).

- ``umeyama_alignment(x, y, with_scale)``: (R, t, s) minimising Σ‖y_i − (s R x_i + t)‖².
- ``ate`` / ``ate_result``: RMSE of the position errors after alignment (evo ``ape``;
  ``"se3"`` = ``evo -a``, ``"sim3"`` = ``evo -as``).
- ``rpe``: relative pose errors over frame pairs (i, i+δ) (evo ``rpe``).
- ``kitti_odometry_errors`` and ``snippet_pose_error`` live in ``metrics.odometry``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scdepth_mini import validate
from scdepth_mini.metrics.arrays import as_float64

RIGID_TOL = 1e-6  # tolerance of the orthonormality and det checks
ATE_ALIGN = ("none", "se3", "sim3")


def as_poses(name: str, T, min_len: int = 2) -> np.ndarray:
    """(N,4,4) or (N,3,4) camera-to-world poses as checked float64 numpy (N,4,4).

    Raises ValueError for a wrong shape, fewer than ``min_len`` poses, non-finite values,
    a last row other than [0,0,0,1] or a non-rigid rotation (naming the first bad index).
    """
    x = as_float64(name, T, "poses").numpy()
    if x.ndim != 3 or x.shape[1:] not in ((4, 4), (3, 4)):
        raise ValueError(f"{name}: expected shape (N,4,4) or (N,3,4), got {x.shape}")
    if x.shape[0] < min_len:
        raise ValueError(f"{name}: expected at least {min_len} poses, got {x.shape[0]}")
    bad = ~np.isfinite(x).reshape(len(x), -1).all(axis=1)
    if bad.any():
        raise ValueError(f"{name}: expected finite values, got NaN/inf in pose {int(np.argmax(bad))}")
    out = np.tile(np.eye(4), (len(x), 1, 1))
    out[:, :3] = x[:, :3]
    if x.shape[1] == 4:
        bad = np.abs(x[:, 3] - [0, 0, 0, 1]).max(axis=1) > RIGID_TOL
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"{name}: expected last row [0,0,0,1], got {x[i, 3].tolist()} in pose {i}")
    R = out[:, :3, :3]
    ortho = np.linalg.norm(np.swapaxes(R, 1, 2) @ R - np.eye(3), axis=(1, 2))
    det = np.linalg.det(R)
    bad = (ortho > RIGID_TOL) | (np.abs(det - 1) > RIGID_TOL)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{name}: expected a rotation (‖RᵀR−I‖ ≤ {RIGID_TOL}, det 1) in every "
                         f"pose, got ‖RᵀR−I‖ = {ortho[i]:.3g}, det = {det[i]:.6g} in pose {i}")
    return out


def as_pose_pair(gt, est, min_len: int = 2, names=("gt", "est")) -> "tuple[np.ndarray, np.ndarray]":
    """Both trajectories checked by ``as_poses`` and of equal length N."""
    g, p = as_poses(names[0], gt, min_len), as_poses(names[1], est, min_len)
    validate.same_size(names[1], len(p), len(g), "number of poses", names[0])
    return g, p


def inverse_poses(T: np.ndarray) -> np.ndarray:
    """(N,4,4) inverses of rigid transforms: [Rᵀ | −Rᵀt]."""
    Rt = np.swapaxes(T[:, :3, :3], 1, 2)
    out = np.tile(np.eye(4), (len(T), 1, 1))
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -(Rt @ T[:, :3, 3:])[..., 0]
    return out


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """(...,3,3) rotations -> (...) angles arccos(clip((tr R − 1)/2, −1, 1)), radians."""
    return np.arccos(np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0))


def umeyama_alignment(x, y, with_scale: bool) -> "tuple[np.ndarray, np.ndarray, float]":
    """Least-squares similarity (or rigid) transform mapping points ``x`` onto ``y``.

    Umeyama (1991), as evo: μx, μy, σx² = mean‖x−μx‖², Σ = mean (y−μy)(x−μx)ᵀ = U D Vᵀ,
    S = diag(1,1,−1) when det U·det V < 0 (else I), R = U S Vᵀ, s = tr(D S)/σx² (or 1),
    t = μy − s R μx, so that y_i ≈ s R x_i + t.

    Args:
        x: (N,3) source points (the estimate's positions), numpy or torch.
        y: (N,3) target points (the GT positions).
        with_scale: estimate s (Sim(3), needs σx² > 0) or fix s = 1 (SE(3)).
    Returns: R (3,3), t (3,), s float.

    >>> R, t, s = umeyama_alignment(np.eye(3), 2 * np.eye(3) + 1, True)
    >>> round(s, 6), np.allclose(R, np.eye(3)), np.allclose(t, 1)
    (2.0, True, True)
    """
    xs, ys = as_float64("x", x, "points").numpy(), as_float64("y", y, "points").numpy()
    for name, a in (("x", xs), ("y", ys)):
        if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 1:
            raise ValueError(f"{name}: expected shape (N,3) with N ≥ 1, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"{name}: expected finite values, got NaN/inf")
    validate.same_size("y", len(ys), len(xs), "number of points", "x")
    mu_x, mu_y = xs.mean(axis=0), ys.mean(axis=0)
    var_x = np.mean(np.sum((xs - mu_x) ** 2, axis=1))
    cov = (ys - mu_y).T @ (xs - mu_x) / len(xs)  # (3,3) Σ = mean (y−μy)(x−μx)ᵀ
    U, D, Vt = np.linalg.svd(cov)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    if with_scale and var_x <= 0:
        raise ValueError("x: expected points that are not all equal for a Sim(3) "
                         "alignment (σx² > 0), got σx² = 0")
    s = float(np.trace(np.diag(D) @ S) / var_x) if with_scale else 1.0
    return R, mu_y - s * R @ mu_x, s


def apply_alignment(T: np.ndarray, R: np.ndarray, t: np.ndarray, s: float) -> np.ndarray:
    """(N,4,4) poses moved by a similarity: [R|t]·[R_i | s p_i] (§7)."""
    out = T.copy()
    out[:, :3, :3] = R @ T[:, :3, :3]
    out[:, :3, 3] = s * T[:, :3, 3] @ R.T + t
    return out


@dataclass(frozen=True, eq=False)
class ATEResult:
    """Absolute trajectory error (translation part) after aligning the estimate onto GT."""

    rmse: float  # sqrt(mean ‖p'_i − p^G_i‖²), metres (what ``ate`` returns)
    mean: float  # mean ‖p'_i − p^G_i‖
    median: float  # median ‖p'_i − p^G_i‖
    max: float  # max ‖p'_i − p^G_i‖
    errors: np.ndarray  # (N,) ‖p'_i − p^G_i‖
    R: np.ndarray  # (3,3) alignment rotation (identity for "none")
    t: np.ndarray  # (3,) alignment translation
    s: float  # alignment scale (1 unless "sim3")
    est_aligned: np.ndarray  # (N,4,4) the aligned estimate T_w_c, GT world frame


def ate_result(gt_T_w_c, est_T_w_c, align: str = "none") -> ATEResult:
    """ATE with its statistics, the alignment and the aligned estimate.

    Args:
        gt_T_w_c: (N,4,4) or (N,3,4) GT camera-to-world poses, metres.
        est_T_w_c: (N,4,4) or (N,3,4) estimated poses, frame i matching GT frame i.
        align: "none" (as given), "se3" (Umeyama rigid, evo -a) or "sim3" (with scale,
            evo -as; needs N ≥ 3) on the positions.
    Returns: ATEResult.
    """
    validate.choice("align", align, ATE_ALIGN)
    g, p = as_pose_pair(gt_T_w_c, est_T_w_c, 3 if align == "sim3" else 2,
                        ("gt_T_w_c", "est_T_w_c"))
    R, t, s = np.eye(3), np.zeros(3), 1.0
    if align != "none":
        R, t, s = umeyama_alignment(p[:, :3, 3], g[:, :3, 3], align == "sim3")
    aligned = apply_alignment(p, R, t, s)
    err = np.linalg.norm(aligned[:, :3, 3] - g[:, :3, 3], axis=1)
    return ATEResult(rmse=float(np.sqrt(np.mean(err ** 2))), mean=float(err.mean()),
                     median=float(np.median(err)), max=float(err.max()), errors=err,
                     R=R, t=t, s=s, est_aligned=aligned)


def ate(gt_T_w_c, est_T_w_c, align: str = "none") -> float:
    """ATE RMSE in metres (``ate_result(...).rmse``); see ``ate_result`` for the arguments.

    >>> T = np.tile(np.eye(4), (3, 1, 1)); T[:, 0, 3] = [0, 1, 2]
    >>> ate(T, T)
    0.0
    """
    return ate_result(gt_T_w_c, est_T_w_c, align).rmse


@dataclass(frozen=True)
class RPEResult:
    """Relative pose errors over the evaluated frame pairs."""

    trans_rmse: float  # sqrt(mean ‖t_E‖²), metres
    rot_rmse_deg: float  # sqrt(mean angle(R_E)²), degrees
    trans_mean: float  # mean ‖t_E‖
    rot_mean_deg: float  # mean angle(R_E), degrees
    num_pairs: int


def rpe(gt, est, delta: int = 1, all_pairs: bool = False) -> RPEResult:
    """Relative pose error (evo ``rpe`` with ``--delta δ --delta_unit f``).

    For each pair (i, j = i+δ): E = (G_i⁻¹ G_j)⁻¹ (P_i⁻¹ P_j), translation error ‖t_E‖ and
    rotation error arccos(clip((tr R_E − 1)/2)). Pairs: i = 0, δ, 2δ, ... (non-overlapping)
    by default, every i with ``all_pairs``.

    Args:
        gt: (N,4,4) or (N,3,4) GT camera-to-world poses G_i.
        est: (N,4,4) or (N,3,4) estimated poses P_i.
        delta: frame step δ ≥ 1, less than N.
        all_pairs: use every start frame i (overlapping pairs).
    Returns: RPEResult.
    """
    g, p = as_pose_pair(gt, est)
    if isinstance(delta, bool) or not isinstance(delta, (int, np.integer)) or not 1 <= delta < len(g):
        raise ValueError(f"delta: expected an integer in [1, {len(g) - 1}] (N = {len(g)}), got {delta!r}")
    i = np.arange(0, len(g) - delta, 1 if all_pairs else delta)
    j = i + delta
    rel_g = inverse_poses(g[i]) @ g[j]
    rel_p = inverse_poses(p[i]) @ p[j]
    E = inverse_poses(rel_g) @ rel_p
    t_err = np.linalg.norm(E[:, :3, 3], axis=1)
    r_err = np.degrees(rotation_angle(E[:, :3, :3]))
    return RPEResult(trans_rmse=float(np.sqrt(np.mean(t_err ** 2))),
                     rot_rmse_deg=float(np.sqrt(np.mean(r_err ** 2))),
                     trans_mean=float(t_err.mean()), rot_mean_deg=float(r_err.mean()),
                     num_pairs=len(i))
