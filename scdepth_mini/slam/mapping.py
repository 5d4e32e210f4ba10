"""The map: 3-D points with descriptors, keyframes, and where new points come from.

Pseudo-RGBD mapping (SC-Depth §5 with ORB-SLAM2's RGB-D rules, REFERENCE_FACTS §10): a
keyframe turns keypoints with depth straight into map points — no two-view triangulation —
keeping every *close* one (depth < ``close_depth``) and at least the ``min_new`` nearest.

Shapes: points (M,3) world; desc (M,32) uint8; octave (M,) int; made_depth (M,) metres (the
depth each point had in the frame that made it); keyframe poses T_c_w (4,4).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scdepth_mini.slam.frame import Frame

MIN_NEW_POINTS = 100  # "at least the 100 nearest" (ORB-SLAM2's CreateNewKeyFrame)


@dataclass(frozen=True)
class KeyFrame:
    """index: the frame number; T_c_w (4,4); point_ids (P,) map points it observes and the
    observations of them: obs_uv (P,2) pixels, obs_ur (P,) virtual right coordinate (−1 =
    none), inv_sigma2 (P,). Local bundle adjustment re-uses these."""
    index: int
    T_c_w: np.ndarray
    point_ids: np.ndarray
    obs_uv: np.ndarray
    obs_ur: np.ndarray
    inv_sigma2: np.ndarray


class Map:
    """Growable arrays of map points, plus the list of keyframes."""

    def __init__(self):
        self.points = np.zeros((0, 3))
        self.desc = np.zeros((0, 32), np.uint8)
        self.octave = np.zeros(0, np.int64)
        self.n_obs = np.zeros(0, np.int64)  # keyframes observing each point
        self.made_depth = np.zeros(0)  # depth of each point in the frame that made it
        self.keyframes: list[KeyFrame] = []

    def __len__(self) -> int:
        return len(self.points)

    def add_points(self, points: np.ndarray, desc: np.ndarray, octave: np.ndarray,
                   made_depth: np.ndarray) -> np.ndarray:
        """Append (P,3) points seen at depths ``made_depth`` (P,); returns their new ids (P,)."""
        start = len(self.points)
        self.points = np.concatenate([self.points, points])
        self.made_depth = np.concatenate([self.made_depth, np.asarray(made_depth, np.float64)])
        self.desc = np.concatenate([self.desc, desc])
        self.octave = np.concatenate([self.octave, octave])
        self.n_obs = np.concatenate([self.n_obs, np.zeros(len(points), np.int64)])
        return np.arange(start, start + len(points))

    def add_keyframe(self, frame: Frame) -> KeyFrame:
        """Record a posed frame and its associated map points as a keyframe."""
        kp = np.flatnonzero(frame.map_ids >= 0)
        kf = KeyFrame(frame.index, frame.T_c_w.copy(), frame.map_ids[kp].copy(), frame.feats.uv[kp],
                      frame.u_right[kp], frame.feats.inv_sigma2[kp])
        self.keyframes.append(kf)
        self.n_obs[kf.point_ids] += 1
        return kf

    def reference_points(self) -> int:
        """Points of the last keyframe seen by at least 2 (≤ 2 keyframes) or 3 keyframes:
        ORB-SLAM2's ``nRefMatches`` for the keyframe decision."""
        min_obs = 2 if len(self.keyframes) <= 2 else 3
        return int((self.n_obs[self.keyframes[-1].point_ids] >= min_obs).sum())

    def local_points(self, num_keyframes: int) -> np.ndarray:
        """Ids of the points observed by the last ``num_keyframes`` keyframes (sorted, unique)."""
        kfs = self.keyframes[-num_keyframes:]
        if not kfs:
            return np.zeros(0, np.int64)
        return np.unique(np.concatenate([kf.point_ids for kf in kfs]))


def new_point_candidates(frame: Frame, close_depth: float, min_new: int = MIN_NEW_POINTS) -> np.ndarray:
    """Keypoints (indices) that become new map points: unmatched, with depth, all closer than
    ``close_depth`` and at least the ``min_new`` nearest (sorted near to far)."""
    idx = np.flatnonzero((frame.map_ids < 0) & (frame.depth_kp > 0))
    idx = idx[np.argsort(frame.depth_kp[idx], kind="stable")]
    n_close = int((frame.depth_kp[idx] < close_depth).sum())
    return idx[: max(n_close, min(min_new, len(idx)))]


def create_points(world: Map, frame: Frame, close_depth: float, min_new: int = MIN_NEW_POINTS) -> int:
    """Back-project the candidate keypoints of a posed frame into new map points; returns how many."""
    idx = new_point_candidates(frame, close_depth, min_new)
    if len(idx) == 0:
        return 0
    ids = world.add_points(frame.backproject(idx), frame.feats.desc[idx], frame.feats.octave[idx],
                           frame.depth_kp[idx])
    frame.map_ids[idx] = ids
    return len(idx)
