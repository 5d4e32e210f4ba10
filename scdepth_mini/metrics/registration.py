"""Point-cloud registration metrics: Open3D's ``evaluate_registration`` and the paper's
depth-consistency test (Table 5 of SC-Depth, REFERENCE_FACTS §8).

``registration_metrics(source, target, threshold, T)`` moves the SOURCE points by ``T``,
gives each of them its one nearest TARGET point (``scipy.spatial.cKDTree``) and counts it
as an inlier iff ``d² < threshold²`` (strict). ``fitness = inliers / #source points`` and
``inlier_rmse = sqrt(Σ d² over inliers / inliers)``, both 0 without inliers. The metric
is asymmetric: only source points look for partners, and only they are counted.

Points are numpy float64 (N,3) inside; inputs may be numpy arrays or torch tensors.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial import cKDTree

from scdepth_mini import geometry
from scdepth_mini.metrics.arrays import as_float64


@dataclass(frozen=True)
class RegistrationResult:
    """Open3D's RegistrationResult without the transformation and correspondence set."""

    fitness: float  # inliers / number of source points, in [0, 1]
    inlier_rmse: float  # sqrt(mean d² over the inliers), in the points' unit (metres)
    num_correspondences: int  # number of inliers


def registration_metrics(source, target, threshold: float, T=None) -> RegistrationResult:
    """Open3D ``evaluate_registration(source, target, threshold, T)``.

    Args:
        source: (N,3) points, moved by ``T`` before matching; numpy or torch, float32/64.
        target: (M,3) points.
        threshold: max correspondence distance (> 0); inlier iff d² < threshold².
        T: (4,4) or (3,4) rigid transform applied to the source (identity when None).
    Returns: RegistrationResult(fitness, inlier_rmse, num_correspondences).

    >>> registration_metrics(np.zeros((2, 3)), np.zeros((1, 3)), 0.1).fitness
    1.0
    """
    src, tgt = _points("source", source), _points("target", target)
    if tgt.shape[0] == 0:
        raise ValueError("target: expected at least one point, got an empty (0,3) cloud")
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) \
            or not np.isfinite(threshold) or threshold <= 0:
        raise ValueError(f"threshold: expected a finite number > 0, got {threshold!r}")
    T = np.eye(4) if T is None else _matrix("T", T)
    if src.shape[0] == 0:
        return RegistrationResult(0.0, 0.0, 0)
    moved = src @ T[:3, :3].T + T[:3, 3]  # (N,3) source points in the target frame
    _, idx = cKDTree(tgt).query(moved, k=1)
    # the squared distance from the coordinates, as Open3D compares it (exact at d == thr)
    d2 = np.sum((moved - tgt[idx]) ** 2, axis=1)
    inlier = d2 < float(threshold) ** 2
    count = int(inlier.sum())
    if count == 0:
        return RegistrationResult(0.0, 0.0, 0)
    return RegistrationResult(fitness=count / src.shape[0],
                              inlier_rmse=float(np.sqrt(d2[inlier].sum() / count)),
                              num_correspondences=count)


def backproject(depth, K, stride: int = 1, mask=None) -> np.ndarray:
    """Camera-frame points of the measured pixels of one depth map.

    Args:
        depth: (H,W), (1,H,W) or (1,1,H,W) z-depth in metres; pixels with depth 0 (or
            non-finite) are left out. numpy or torch.
        K: (3,3) intrinsics in pixels (of this resolution).
        stride: keep every ``stride``-th row and column (pixel (0,0) is always kept).
        mask: optional bool (H,W) (or the shape of ``depth``); False pixels are left out.
    Returns: pts (N,3) float64, ``depth · K⁻¹ [u,v,1]ᵀ`` (geometry.unproject), row-major order.
    """
    d = _as_tensor("depth", depth)
    if d.dim() not in (2, 3, 4) or any(s != 1 for s in d.shape[:-2]):
        raise ValueError(f"depth: expected shape (H,W) or (1,1,H,W), got {tuple(d.shape)}")
    d = d.reshape(1, 1, *d.shape[-2:])
    if (d < 0).any():
        raise ValueError(f"depth: expected values ≥ 0 (0 = no measurement), got minimum {float(d.min()):.4g}")
    if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
        raise ValueError(f"stride: expected an int ≥ 1, got {stride!r}")
    Kt = torch.as_tensor(_matrix_of("K", K, (3, 3)))
    keep = torch.isfinite(d) & (d > 0)  # (1,1,H,W)
    if mask is not None:
        if not isinstance(mask, (np.ndarray, torch.Tensor)):
            raise TypeError(f"mask: expected a bool numpy array or torch.Tensor, got {type(mask).__name__}")
        m = torch.as_tensor(mask).cpu()
        if m.numel() != keep.numel():
            raise ValueError(f"mask: expected {tuple(d.shape[-2:])} like depth, got {tuple(m.shape)}")
        keep &= m.reshape(keep.shape).bool()
    pts = geometry.unproject(torch.where(keep, d, torch.zeros_like(d)), Kt)[0]  # (3,H,W)
    pts, keep = pts[:, ::stride, ::stride], keep[0, 0, ::stride, ::stride]
    return pts.permute(1, 2, 0)[keep].numpy()  # (N,3)


def depth_consistency(depth_i, depth_j, K, T_i_j, threshold: float, stride: int = 1) -> RegistrationResult:
    """Depth consistency of two frames (Table 5 of SC-Depth): register frame j onto frame i.

    Args:
        depth_i, depth_j: (H,W) or (1,1,H,W) predicted depth of frames i and j (0 = none).
        K: (3,3) intrinsics shared by both frames.
        T_i_j: (4,4) relative pose, ``X_i = T_i_j X_j`` (e.g. inverse(T_w_i) @ T_w_j).
        threshold: max correspondence distance, metres (the paper uses a few centimetres).
        stride: back-project every ``stride``-th pixel (speed).
    Returns: RegistrationResult with frame j's points as the source, frame i's as the target.
    """
    target = backproject(depth_i, K, stride)
    source = backproject(depth_j, K, stride)
    return registration_metrics(source, target, threshold, T=T_i_j)


def _as_tensor(name: str, x) -> torch.Tensor:
    """A real array/tensor as a float64 CPU tensor."""
    return as_float64(name, x)


def _points(name: str, x) -> np.ndarray:
    """A point cloud as float64 (N,3) with finite values."""
    p = _as_tensor(name, x)
    if p.dim() != 2 or p.shape[1] != 3:
        raise ValueError(f"{name}: expected points of shape (N,3), got {tuple(p.shape)}")
    if not torch.isfinite(p).all():
        raise ValueError(f"{name}: expected finite coordinates, got {int((~torch.isfinite(p)).sum())} non-finite")
    return p.numpy()


def _matrix_of(name: str, x, shape: "tuple[int, int]") -> np.ndarray:
    """A finite float64 matrix of ``shape`` (a leading batch of 1 is accepted)."""
    m = _as_tensor(name, x)
    if m.dim() == 3 and m.shape[0] == 1:
        m = m[0]
    if tuple(m.shape) != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {tuple(m.shape)}")
    if not torch.isfinite(m).all():
        raise ValueError(f"{name}: expected finite values")
    return m.numpy()


def _matrix(name: str, x) -> np.ndarray:
    """A rigid transform (4,4) from (4,4), (3,4), (1,4,4) or (1,3,4)."""
    m = _as_tensor(name, x)
    rows = m.shape[-2] if m.dim() >= 2 else 0
    if rows == 3:
        top = _matrix_of(name, m, (3, 4))
        return np.vstack([top, [0.0, 0.0, 0.0, 1.0]])
    return _matrix_of(name, m, (4, 4))
