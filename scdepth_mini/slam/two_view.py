"""Two-view geometry for the monocular baseline: ratio-test matching, reprojection error and
triangulation with the usual quality gates.

Shapes and frames (as :mod:`scdepth_mini.geometry`): K (3,3) pixels; T_c_w (4,4) world →
camera; world points X (M,3); pixels uv (M,2) with u = column, v = row; ORB descriptors
(N,32) uint8.
"""
from __future__ import annotations

import cv2
import numpy as np

from scdepth_mini.slam.frame import project_points


def ratio_matches(matcher, desc_a: np.ndarray, desc_b: np.ndarray,
                  ratio: float) -> "tuple[np.ndarray, np.ndarray]":
    """Lowe-ratio Hamming matches a → b (``matcher``: a cv2 BFMatcher), at most one per b
    keypoint (the smallest distance wins): index arrays (M,) into a and (M,) into b."""
    if len(desc_a) < 2 or len(desc_b) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = [(m[0].distance, m[0].queryIdx, m[0].trainIdx) for m in matcher.knnMatch(desc_a, desc_b, k=2)
             if len(m) == 2 and m[0].distance < ratio * m[1].distance]
    best: dict = {}
    for _, a, b in sorted(pairs):
        best.setdefault(b, a)
    ib = np.fromiter(best.keys(), np.int64, len(best))
    return np.fromiter(best.values(), np.int64, len(best)), ib


def reprojection_error(K: np.ndarray, T_c_w: np.ndarray, X: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Pixel distance (M,) between world points X (M,3) seen by T_c_w and pixels uv (M,2);
    +inf for points not in front of the camera (z ≤ 1e-6)."""
    proj, z = project_points(X, T_c_w, K)
    return np.where(z > 1e-6, np.linalg.norm(proj - uv, axis=1), np.inf)


def triangulate(K: np.ndarray, T1_c_w: np.ndarray, T2_c_w: np.ndarray, uv1: np.ndarray, uv2: np.ndarray,
                max_px: float, min_cos: float) -> "tuple[np.ndarray, np.ndarray]":
    """World points (M,3) from two posed views' pixels (M,2) each, and a (M,) bool mask of the
    good ones: finite, in front of both cameras with reprojection error < ``max_px`` in both,
    and a ray angle whose cosine is below ``min_cos`` (enough parallax). Bad rows of X are 0."""
    X_h = cv2.triangulatePoints(K @ T1_c_w[:3], K @ T2_c_w[:3], uv1.T, uv2.T)  # (4,M)
    with np.errstate(divide="ignore", invalid="ignore"):
        X = (X_h[:3] / X_h[3]).T
    good = np.isfinite(X).all(axis=1)
    X = np.where(good[:, None], X, 0.0)
    rays = []
    for T, uv in ((T1_c_w, uv1), (T2_c_w, uv2)):
        good &= reprojection_error(K, T, X, uv) < max_px
        rays.append(X - np.linalg.inv(T)[:3, 3])
    norms = np.linalg.norm(rays[0], axis=1) * np.linalg.norm(rays[1], axis=1) + 1e-12
    return X, good & (np.sum(rays[0] * rays[1], axis=1) / norms < min_cos)
