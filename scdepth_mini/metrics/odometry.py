"""Odometry benchmarks of the SC-Depth tables (REFERENCE_FACTS §7): the KITTI odometry
segment errors (t_err %, r_err deg/100 m), the 5-frame SfMLearner snippet errors, and the
scale drift of a monocular estimate (segment length ratios, ``scale_drift``).

Trajectories are camera-to-world ``T_w_c`` (N,4,4) or (N,3,4), metres, numpy or torch;
they are checked by ``metrics.trajectory.as_poses`` (rigid, finite).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scdepth_mini import validate
from scdepth_mini.metrics.trajectory import (
    apply_alignment, as_pose_pair, inverse_poses, rotation_angle, umeyama_alignment,
)

KITTI_ALIGN = ("none", "scale", "6dof", "7dof")
KITTI_LENGTHS = (100, 200, 300, 400, 500, 600, 700, 800)  # metres, the devkit's lengths


@dataclass(frozen=True)
class KittiErrors:
    """KITTI odometry errors pooled over all segments.

    Unpacks as the contract's pair: ``t_err, r_err = kitti_odometry_errors(gt, est)``.
    """

    t_err_percent: float  # 100 · mean(‖t_E‖ / L)
    r_err_deg_per_100m: float  # mean(angle(R_E) / L) · (180/π) · 100
    num_segments: int  # segments (first, L) that entered the means

    def __iter__(self):
        return iter((self.t_err_percent, self.r_err_deg_per_100m))


def kitti_odometry_errors(gt, est, align: str = "none", *, lengths=KITTI_LENGTHS,
                          step: int = 10) -> KittiErrors:
    """KITTI devkit errors as SC-Depth's evaluation computes them.

    Both trajectories are first re-expressed relative to their frame 0 (P_0⁻¹ P_i), then the
    estimate is aligned onto GT on the positions: "scale" multiplies them by Σx·y/Σx²;
    "6dof" / "7dof" apply Umeyama SE(3) / Sim(3) (needs N ≥ 3). Segments: dist = cumulative
    GT path length; for first = 0, step, 2·step, ... and L in ``lengths``, last = the first
    index with dist > dist[first] + L (strict; no such index = no segment);
    E = (P_f⁻¹ P_l)⁻¹ (G_f⁻¹ G_l), t = ‖t_E‖, r = arccos(clip((tr R_E − 1)/2)).
    An SE(3) alignment cannot change the result (E is invariant to it); only scale does.

    Args:
        gt: (N,4,4) or (N,3,4) GT camera-to-world poses, metres.
        est: (N,4,4) or (N,3,4) estimated poses, frame i matching GT frame i.
        align: "none", "scale", "6dof" or "7dof".
        lengths: segment lengths L in metres (the devkit's 100..800 by default; pass e.g.
            (10, 20, 40) for short synthetic sequences).
        step: frame step between segment starts (the devkit's 10).
    Returns: KittiErrors(t_err_percent, r_err_deg_per_100m, num_segments).
    Raises: ValueError when the GT path is too short for any segment.
    """
    validate.choice("align", align, KITTI_ALIGN)
    lengths = _lengths(lengths)
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 1:
        raise ValueError(f"step: expected an integer ≥ 1, got {step!r}")
    g, p = as_pose_pair(gt, est, 3 if align == "7dof" else 2)
    g = inverse_poses(g[:1]) @ g  # (N,4,4) relative to frame 0
    p = _kitti_align(g, inverse_poses(p[:1]) @ p, align)
    dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(g[:, :3, 3], axis=0), axis=1))])
    first = np.repeat(np.arange(0, len(g), step), len(lengths))  # (M,) every (first, L)
    L = np.tile(lengths, len(first) // len(lengths))
    last = np.searchsorted(dist, dist[first] + L, side="right")  # first index with dist > .
    keep = last < len(g)
    if not keep.any():
        raise ValueError(f"gt: expected a path longer than the shortest segment length "
                         f"{lengths.min():g} m, got a GT path of {dist[-1]:.4g} m, which gives "
                         f"no segment; pass lengths=(...) with shorter lengths (e.g. (10, 20))")
    f, l, L = first[keep], last[keep], L[keep]
    E = inverse_poses(inverse_poses(p[f]) @ p[l]) @ (inverse_poses(g[f]) @ g[l])
    t = np.linalg.norm(E[:, :3, 3], axis=1)
    r = rotation_angle(E[:, :3, :3])
    return KittiErrors(t_err_percent=float(100 * np.mean(t / L)),
                       r_err_deg_per_100m=float(np.mean(r / L) * (180 / np.pi) * 100),
                       num_segments=int(len(L)))


def _lengths(lengths) -> np.ndarray:
    x = np.asarray(lengths, dtype=np.float64).reshape(-1)
    if x.size == 0 or not np.isfinite(x).all() or (x <= 0).any():
        raise ValueError(f"lengths: expected a non-empty sequence of finite lengths > 0 "
                         f"(metres), got {lengths!r}")
    return x


def _kitti_align(g: np.ndarray, p: np.ndarray, align: str) -> np.ndarray:
    """The estimate (N,4,4) aligned onto GT on the positions, as SC-Depth's kitti eval."""
    x, y = p[:, :3, 3], g[:, :3, 3]
    if align == "none":
        return p
    if align == "scale":
        denom = np.sum(x ** 2)
        if denom <= 0:
            raise ValueError("est: expected positions not all at frame 0 for a scale "
                             "alignment (Σx² > 0), got Σx² = 0")
        return apply_alignment(p, np.eye(3), np.zeros(3), float(np.sum(x * y) / denom))
    return apply_alignment(p, *umeyama_alignment(x, y, align == "7dof"))


@dataclass(frozen=True)
class SnippetPoseError:
    """SfMLearner snippet errors; unpacks as ``ate, re = snippet_pose_error(gt, pred)``."""

    ate: float  # ‖gt − s·pred‖_F / N over the positions, metres (not an RMSE)
    re: float  # mean rotation error, radians
    scale: float  # s = Σ gt·pred / Σ pred²

    def __iter__(self):
        return iter((self.ate, self.re))


def snippet_pose_error(gt, pred) -> SnippetPoseError:
    """The SfMLearner / SC-Depth pose-table errors of one snippet (5 frames in the papers).

    Both snippets are re-expressed relative to their first frame (P_0⁻¹ P_i; a no-op for a
    snippet already given that way). On the positions (N,3): s = Σ gt·pred / Σ pred²,
    ATE = ‖gt − s·pred‖_F / N (the square root of the SSE divided by N, as the reference
    code; not an RMSE). RE = mean over the N frames of
    atan2(‖(R01−R10, R12−R21, R02−R20)‖, tr R − 1) with R = R_gt R_pred⁻¹, radians.

    Args:
        gt: (N,4,4) or (N,3,4) GT poses of the snippet, N ≥ 2 (any N is accepted; the
            published tables use N = 5).
        pred: (N,4,4) or (N,3,4) predicted poses, frame i matching gt frame i.
    Returns: SnippetPoseError(ate, re, scale).
    """
    g, p = as_pose_pair(gt, pred, 2, ("gt", "pred"))
    g, p = inverse_poses(g[:1]) @ g, inverse_poses(p[:1]) @ p
    tg, tp = g[:, :3, 3], p[:, :3, 3]
    denom = np.sum(tp ** 2)
    if denom <= 0:
        raise ValueError("pred: expected positions not all at the first frame "
                         "(Σ pred² > 0 for the scale factor), got Σ pred² = 0")
    s = float(np.sum(tg * tp) / denom)
    ate = float(np.linalg.norm(tg - s * tp) / len(g))
    R = g[:, :3, :3] @ np.linalg.inv(p[:, :3, :3])  # (N,3,3)
    sin2 = np.linalg.norm(np.stack([R[:, 0, 1] - R[:, 1, 0], R[:, 1, 2] - R[:, 2, 1],
                                    R[:, 0, 2] - R[:, 2, 0]], axis=1), axis=1)
    re = float(np.mean(np.arctan2(sin2, np.trace(R, axis1=1, axis2=2) - 1)))
    return SnippetPoseError(ate=ate, re=re, scale=s)


@dataclass(frozen=True)
class ScaleDrift:
    """Scale of the estimate along the path: ratio = ‖Δp_est‖ / ‖Δp_gt‖ per segment."""

    start: np.ndarray  # (M,) first frame of each segment (i, i + step)
    ratio: np.ndarray  # (M,) estimated / GT translation length of each segment
    drift: float  # ratio[-1] / ratio[0]: > 1 the scale grew, < 1 it shrank
    spread: float  # max(ratio) / min(ratio) >= 1


def scale_drift(gt_T_w_c: np.ndarray, est_T_w_c: np.ndarray, step: int = 10) -> ScaleDrift:
    """Segment scale ratios of an estimate (N,4,4, NaN = untracked) against GT (N,4,4).

    Segments are (i, i + step) for i = 0, step, 2·step, ... with both poses finite and a GT
    translation > 1e-6 m. A constant ratio (any value) means no drift.
    """
    gt, est = np.asarray(gt_T_w_c, np.float64), np.asarray(est_T_w_c, np.float64)
    if gt.ndim != 3 or gt.shape[1:] != (4, 4) or est.shape != gt.shape:
        raise ValueError(f"est_T_w_c: expected the shape of gt_T_w_c (N,4,4), got {est.shape} vs {gt.shape}")
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 1:
        raise ValueError(f"step: expected an integer >= 1, got {step!r}")
    i = np.arange(0, len(gt) - step, step)
    d_gt = np.linalg.norm(gt[i + step, :3, 3] - gt[i, :3, 3], axis=1)
    d_est = np.linalg.norm(est[i + step, :3, 3] - est[i, :3, 3], axis=1)
    keep = np.isfinite(d_est) & (d_gt > 1e-6)
    if keep.sum() < 2:
        raise ValueError(f"est_T_w_c: expected >= 2 segments of {step} frames with finite poses "
                         f"and GT motion, got {int(keep.sum())}")
    r = d_est[keep] / d_gt[keep]
    return ScaleDrift(i[keep], r, float(r[-1] / r[0]), float(r.max() / max(r.min(), 1e-12)))
