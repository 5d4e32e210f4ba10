"""Search by projection: match known 3-D map points to the keypoints of a new frame.

ORB-SLAM2's rule (REFERENCE_FACTS §10): project each map point with the predicted pose,
look for keypoints within ``th·1.2^octave`` pixels (the 16 nearest), require the virtual right coordinate to
agree when both sides have depth, keep the best Hamming distance if it is ≤ 100 (of 256
bits), and give every keypoint to at most one map point (the closest descriptor wins).

Shapes: points_w (M,3) world; T_c_w (4,4) world → camera; K (3,3); keypoints uv (N,2)
pixels (u column, v row); descriptors (·,32) uint8.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from scdepth_mini.slam.frame import SCALE_FACTOR, Frame, project_points  # noqa: F401  (re-exported)

TH_HIGH = 100  # max Hamming distance of a match (ORB-SLAM2 ORBmatcher::TH_HIGH)
MAX_CANDIDATES = 16  # the nearest keypoints inside the radius that are compared per point
_POPCOUNT = np.array([bin(i).count("1") for i in range(256)], dtype=np.int32)


def hamming(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamming distances of two (P,32) uint8 descriptor arrays -> (P,) int."""
    if a.shape != b.shape or a.dtype != np.uint8 or b.dtype != np.uint8:
        raise ValueError(f"hamming: expected two uint8 arrays of one shape, got {a.shape} {a.dtype} "
                         f"and {b.shape} {b.dtype}")
    return _POPCOUNT[np.bitwise_xor(a, b)].sum(axis=-1)


@dataclass(frozen=True)
class Matches:
    """Pairs (point_idx[i], kp_idx[i]) with their Hamming distance; indices into the
    caller's point array and the frame's keypoints."""
    point_idx: np.ndarray
    kp_idx: np.ndarray
    distance: np.ndarray

    def __len__(self) -> int:
        return len(self.point_idx)


def search_by_projection(frame: Frame, T_c_w: np.ndarray, points_w: np.ndarray, desc: np.ndarray,
                         octave: np.ndarray, th: float, bf: float, free: "np.ndarray | None" = None,
                         max_distance: int = TH_HIGH) -> Matches:
    """Match map points (M,3) with descriptors (M,32) and creation octaves (M,) to ``frame``.

    th: search radius in pixels at octave 0 (scaled by 1.2^octave); bf: baseline·fx of the
    virtual stereo pair; free: (N,) bool, keypoints still available (default all).
    """
    h, w = _image_size(frame)
    uv, z = project_points(points_w, T_c_w, frame.K)
    inside = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] <= w - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= h - 1)
    cand = np.flatnonzero(inside)
    free = np.ones(len(frame), bool) if free is None else free
    kp_ids = np.flatnonzero(free)
    if len(cand) == 0 or len(kp_ids) == 0:
        return _empty()
    radius = th * SCALE_FACTOR ** octave[cand]
    k = min(MAX_CANDIDATES, len(kp_ids))
    dist_px, nn = cKDTree(frame.feats.uv[kp_ids]).query(uv[cand], k=k, distance_upper_bound=float(radius.max()))
    dist_px, nn = dist_px.reshape(len(cand), k), nn.reshape(len(cand), k)
    within = dist_px <= radius[:, None]  # misses come back as inf
    if not within.any():
        return _empty()
    rows, cols = np.nonzero(within)
    pi, ki = cand[rows], kp_ids[nn[rows, cols]]
    ok = _right_agrees(frame, ki, uv[pi, 0] - bf / z[pi], radius[rows])
    pi, ki = pi[ok], ki[ok]
    dist = hamming(desc[pi], frame.feats.desc[ki])
    keep = dist <= max_distance
    return _one_to_one(pi[keep], ki[keep], dist[keep])


def _right_agrees(frame: Frame, ki: np.ndarray, ur_pred: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """True where the keypoint has no depth or its u_R is within the radius of the prediction."""
    ur = frame.u_right[ki]
    return (ur < 0) | (np.abs(ur - ur_pred) <= radius)


def _one_to_one(pi: np.ndarray, ki: np.ndarray, dist: np.ndarray) -> Matches:
    """Best keypoint per point, then best point per keypoint (ties: lowest index)."""
    order = np.lexsort((ki, pi, dist))
    pi, ki, dist = pi[order], ki[order], dist[order]
    _, first = np.unique(pi, return_index=True)
    pi, ki, dist = pi[first], ki[first], dist[first]
    order = np.lexsort((pi, dist))
    pi, ki, dist = pi[order], ki[order], dist[order]
    _, first = np.unique(ki, return_index=True)
    return Matches(pi[first], ki[first], dist[first])


def _empty() -> Matches:
    z = np.zeros(0, dtype=np.int64)
    return Matches(z, z.copy(), z.copy())


def _image_size(frame: Frame) -> "tuple[int, int]":
    """(H, W) of the frame's image (or a guess from the principal point when unknown)."""
    if frame.image_size is not None:
        return frame.image_size
    return int(round(2 * frame.K[1, 2])) + 1, int(round(2 * frame.K[0, 2])) + 1
