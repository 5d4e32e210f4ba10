"""Frame-to-frame tracking of the Pseudo-RGBD SLAM (ORB-SLAM2's RGB-D ``Tracking``, trimmed).

Per frame: predict the pose (constant velocity, or the caller's relative pose, e.g.
PoseNet's), match the last frame's map points by projection (radius ``th_last``), optimise
the pose, then match the local map (points of the last ``local_keyframes`` keyframes,
radius ``th_local``) and optimise again; decide on a keyframe and create map points from
depth. States: INIT (nothing yet), OK, LOST (tracking failed on this frame: the system
re-initialises from the current depth at the predicted pose instead of stopping).

Poses: ``T_c_w`` (4,4) world → camera inside; ``rel_pose`` = T_prev_cur, the current
camera in the previous camera's frame (what PoseNet(tgt=cur, src=prev) returns as T_src_tgt).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scdepth_mini.slam.bundle import local_bundle_adjustment
from scdepth_mini.slam.frame import Frame
from scdepth_mini.slam.mapping import Map, create_points
from scdepth_mini.slam.matching import Matches, search_by_projection
from scdepth_mini.slam.optimize import optimize_pose

INIT, OK, LOST = "INIT", "OK", "LOST"


@dataclass(frozen=True)
class TrackerConfig:
    """Thresholds (ORB-SLAM2's where it has one; pixels at octave 0 for radii)."""
    th_last: float = 15.0  # search radius against the last frame
    th_local: float = 3.0  # search radius against the local map
    min_init_points: int = 500  # keypoints with depth needed to initialise
    min_inliers_last: int = 10
    min_inliers_local: int = 30
    local_keyframes: int = 5
    keyframe_ratio: float = 0.75  # new KF when inliers < ratio · points of the reference KF
    max_frames_between_keyframes: int = 10
    close_tracked_min: int = 100  # ... or fewer close points tracked than this
    close_untracked_min: int = 70  # ... while more close points than this could be added
    local_ba: bool = False  # windowed local bundle adjustment after each new keyframe
    ba_window: int = 8  # keyframes in the window (the oldest is fixed; ORB-SLAM2 takes every covisible one)
    min_new_points: int = 300  # a keyframe adds all close points, at least this many (ORB-SLAM2: 100)
    # keypoints whose 3×3 neighbourhood spans a depth ratio above this get no depth (None: keep
    # all, as ORB-SLAM2; pseudo_rgbd sets 1.05 for network depth); see slam.frame.keypoint_depth
    depth_edge_ratio: "float | None" = None
    # rescale each frame's depth to the map before the local-map search and before it makes
    # new points: s = median(map depth / own depth) over the points matched against the last
    # frame (see map_depth_scale). An experiment for network depth whose scale wanders from
    # frame to frame; off = ORB-SLAM2, which trusts a sensor's depth. Off for network depth too:
    # on top of the local BA it helps the room (seed 1000: PoseNet-alone/SLAM 2.9× → 4.0×) but
    # hurts the corridor (5.1× → 3.5×); without the BA it is a wash on most videos (issue notes)
    align_depth_scale: bool = False
    # ... measured only on points whose depth in this frame is within this fraction of the depth
    # they were made at (inf: all matched points). A network's depth error depends on the
    # distance; a point made far and seen near compares two different errors, and on all points
    # that bias compounds through the map frame after frame (corridor: the scale drifts to 0.6)
    align_max_change: float = 0.1

    def __post_init__(self):
        r = self.depth_edge_ratio
        if r is not None and (isinstance(r, bool) or not isinstance(r, (int, float)) or not r > 1 or r == float("inf")):
            raise ValueError(f"TrackerConfig.depth_edge_ratio: expected None or a finite number > 1, got {r!r}")
        c = self.align_max_change
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not c > 0:
            raise ValueError(f"TrackerConfig.align_max_change: expected a number > 0 (inf: no limit), got {c!r}")


@dataclass(frozen=True)
class TrackStats:
    """What one call to Tracker.track did (for the per-frame statistics): matched_last =
    inliers against the last frame; tracked = map points matched (last frame + local map)
    before the final optimisation; inliers = those that survived it."""
    state: str
    matched_last: int
    tracked: int
    inliers: int
    keyframe: bool
    new_points: int
    depth_scale: float = 1.0  # factor applied to the frame's depth (align_depth_scale), else 1


class Tracker:
    """Owns the map and the motion model; ``track(frame, rel_pose)`` poses the frame in place."""

    def __init__(self, bf: float, close_depth: float, cfg: TrackerConfig = TrackerConfig()):
        self.bf, self.close_depth, self.cfg = float(bf), float(close_depth), cfg
        self.map = Map()
        self.state = INIT
        self.last: "Frame | None" = None
        self.velocity: "np.ndarray | None" = None  # T_cur_prev of the last step
        self.frames_since_keyframe = 0
        self.anchors: dict = {}  # frame index -> (keyframe position, T_c_ref) for the final trajectory

    def track(self, frame: Frame, rel_pose: "np.ndarray | None" = None) -> TrackStats:
        """Pose ``frame`` (sets frame.T_c_w and frame.map_ids) and update the map."""
        if self.state == INIT:
            return self._initialize(frame, np.eye(4))
        T_pred = self.predict(rel_pose)
        stats = self._track_pose(frame, T_pred)
        if stats is None:  # LOST: restart the map locally from this frame's depth
            return self._initialize(frame, T_pred, state=LOST)
        return stats

    def predict(self, rel_pose: "np.ndarray | None") -> np.ndarray:
        """Predicted T_c_w of the next frame: rel_pose (T_prev_cur) or constant velocity."""
        if rel_pose is not None:
            return np.linalg.inv(rel_pose) @ self.last.T_c_w
        V = self.velocity if self.velocity is not None else np.eye(4)
        return V @ self.last.T_c_w

    def _initialize(self, frame: Frame, T_c_w: np.ndarray, state: str = OK) -> TrackStats:
        n_depth = int((frame.depth_kp > 0).sum())
        if state == OK and n_depth < self.cfg.min_init_points:
            frame.T_c_w = None
            return TrackStats(INIT, 0, 0, 0, False, 0)
        frame.T_c_w = T_c_w.copy()
        frame.map_ids[:] = -1
        n_new = create_points(self.map, frame, np.inf, 0)  # every keypoint with depth
        self._add_keyframe(frame)
        self._accept(frame, keyframe=True)
        self.state = OK
        return TrackStats(state, 0, n_new, n_new, True, n_new)

    def _track_pose(self, frame: Frame, T_pred: np.ndarray) -> "TrackStats | None":
        last = self.last
        ids_last = last.map_ids[last.map_ids >= 0]
        m = self._search(frame, T_pred, ids_last, self.cfg.th_last)
        if len(m) < 20:
            m = self._search(frame, T_pred, ids_last, 2 * self.cfg.th_last)
        res = self._optimize(frame, T_pred, m)
        if res is None or res.n_inliers < self.cfg.min_inliers_last:
            return None
        matched_last = res.n_inliers
        frame.map_ids[:] = -1
        frame.map_ids[m.kp_idx[res.inlier]] = m.point_idx[res.inlier]
        scale = 1.0
        if self.cfg.align_depth_scale:
            ids = m.point_idx[res.inlier]
            scale = map_depth_scale(frame, res.T_c_w, self.map.points[ids], m.kp_idx[res.inlier],
                                    self.map.made_depth[ids], self.cfg.align_max_change)
            frame.rescale_depth(scale, self.bf)
        local = np.setdiff1d(self.map.local_points(self.cfg.local_keyframes), frame.map_ids[frame.map_ids >= 0])
        m2 = self._search(frame, res.T_c_w, local, self.cfg.th_local, free=frame.map_ids < 0)
        both = Matches(np.concatenate([m.point_idx[res.inlier], m2.point_idx]),
                       np.concatenate([m.kp_idx[res.inlier], m2.kp_idx]),
                       np.concatenate([m.distance[res.inlier], m2.distance]))
        res2 = self._optimize(frame, res.T_c_w, both)
        if res2 is None or res2.n_inliers < self.cfg.min_inliers_local:
            return None
        frame.T_c_w = res2.T_c_w
        frame.map_ids[:] = -1
        frame.map_ids[both.kp_idx[res2.inlier]] = both.point_idx[res2.inlier]
        keyframe = self._need_keyframe(frame, res2.n_inliers)
        n_new = create_points(self.map, frame, self.close_depth, self.cfg.min_new_points) if keyframe else 0
        if keyframe:
            self._add_keyframe(frame)
        self._accept(frame, keyframe)
        return TrackStats(OK, matched_last, len(both), res2.n_inliers, keyframe, n_new, scale)

    def _search(self, frame, T_c_w, ids, th, free=None) -> Matches:
        m = search_by_projection(frame, T_c_w, self.map.points[ids], self.map.desc[ids],
                                 self.map.octave[ids], th, self.bf, free=free)
        return Matches(ids[m.point_idx], m.kp_idx, m.distance)

    def _optimize(self, frame: Frame, T_c_w: np.ndarray, m: Matches):
        if len(m) < 3:
            return None
        k = m.kp_idx
        return optimize_pose(T_c_w, self.map.points[m.point_idx], frame.feats.uv[k], frame.u_right[k],
                             frame.feats.inv_sigma2[k], frame.K, self.bf)

    def _need_keyframe(self, frame: Frame, inliers: int) -> bool:
        cfg = self.cfg
        ref_points = self.map.reference_points()
        close = (frame.depth_kp > 0) & (frame.depth_kp < self.close_depth)
        tracked_close = int((close & (frame.map_ids >= 0)).sum())
        untracked_close = int((close & (frame.map_ids < 0)).sum())
        need_close = tracked_close < cfg.close_tracked_min and untracked_close > cfg.close_untracked_min
        due = self.frames_since_keyframe + 1 >= cfg.max_frames_between_keyframes
        return inliers > 15 and (inliers < cfg.keyframe_ratio * ref_points or need_close or due)

    def _add_keyframe(self, frame: Frame) -> None:
        self.map.add_keyframe(frame)
        if self.cfg.local_ba and len(self.map.keyframes) >= 2:
            local_bundle_adjustment(self.map, frame.K, self.bf, self.cfg.ba_window)
            frame.T_c_w = self.map.keyframes[-1].T_c_w.copy()

    def trajectory_c_w(self, index: int) -> "np.ndarray | None":
        """Final T_c_w of frame ``index``: its pose relative to its reference keyframe composed
        with that keyframe's (possibly bundle-adjusted) pose; None if never tracked."""
        if index not in self.anchors:
            return None
        k, T_c_ref = self.anchors[index]
        return T_c_ref @ self.map.keyframes[k].T_c_w

    def _accept(self, frame: Frame, keyframe: bool) -> None:
        k = len(self.map.keyframes) - 1
        self.anchors[frame.index] = (k, frame.T_c_w @ np.linalg.inv(self.map.keyframes[k].T_c_w))
        if self.last is not None and self.last.T_c_w is not None:
            self.velocity = frame.T_c_w @ np.linalg.inv(self.last.T_c_w)
        self.last = frame
        self.frames_since_keyframe = 0 if keyframe else self.frames_since_keyframe + 1


MIN_SCALE_POINTS = 20  # matched points with depth needed to measure a frame's depth scale


def map_depth_scale(frame: Frame, T_c_w: np.ndarray, points: np.ndarray, kp_idx: np.ndarray,
                    made_depth: np.ndarray, max_change: float) -> float:
    """How much the map says the frame's depth should be scaled: the median over matched
    keypoints ``kp_idx`` (M,) with depth of z_map / z_own, z_map = depth of their map
    ``points`` (M,3) world in the camera ``T_c_w`` (4,4), counting only points whose z_map is
    within ``max_change`` (a fraction; inf: all) of ``made_depth`` (M,), the depth they were
    made at. 1.0 (leave the frame as it is) when fewer than MIN_SCALE_POINTS pairs are usable."""
    z_map = points @ T_c_w[2, :3] + T_c_w[2, 3]
    z_own = frame.depth_kp[kp_idx]
    changed = np.abs(z_map / np.where(made_depth > 0, made_depth, np.nan) - 1)
    ok = (z_own > 0) & (z_map > 0) & (changed <= max_change)
    if ok.sum() < MIN_SCALE_POINTS:
        return 1.0
    return float(np.median(z_map[ok] / z_own[ok]))
