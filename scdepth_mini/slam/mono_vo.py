"""A classic monocular visual-odometry baseline: what SC-Depth's Pseudo-RGBD SLAM is compared to.

Without depth a single camera must first *see parallax* before it knows any 3-D point:
it waits (state ``"INIT"``) until the ORB matches between a reference frame and the
current frame move by ``min_parallax_px`` (median), then fits an essential matrix
(RANSAC), recovers [R|t] and triangulates the map. ``‖t‖`` of that pair is unobservable:
it is set to 1 (or to ``scale``, e.g. the GT distance of the pair, for a fair comparison),
and every later pose inherits it, so the scale drifts as errors accumulate (no bundle
adjustment here). Each later frame is tracked by PnP RANSAC + LM refinement against the map
points seen in the previous frame; new points are triangulated against the last keyframe
once its (rotation-compensated) parallax suffices. Too few PnP inliers -> ``"LOST"``; the
system then re-initialises with the last tracked frame as reference, which anchors the new
map at that pose but gives it a NEW scale (a jump in the trajectory's scale; ``segment``
numbers the maps, and scale-aligned metrics should be taken per segment).

Frames (as :mod:`scdepth_mini.geometry`): OpenCV cameras (x right, y down, z forward), pixel
u = column, v = row; ``T_a_b`` maps frame-b coordinates into frame a; trajectories are
``T_w_c``. The world frame is the camera of the first initialisation's reference frame
(frame 0 unless frame 0 had too few matches left), so that frame's pose is the identity.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import cv2
import numpy as np

from scdepth_mini.metrics.odometry import ScaleDrift, scale_drift  # noqa: F401  (re-exported)
from scdepth_mini.metrics.trajectory import ate
from scdepth_mini.slam.frame import DEFAULT_FEATURES, Frame, make_frame, make_orb
from scdepth_mini.slam.two_view import ratio_matches, reprojection_error, triangulate

STATES = ("INIT", "OK", "LOST")
ScaleArg = "None | float | Callable[[int, int], float]"


@dataclass(frozen=True, eq=False)
class MonoVOResult:
    """Per-frame output of ``run_mono_vo`` over N frames."""

    T_w_c: np.ndarray  # (N,4,4) float64 camera-to-world; NaN where not tracked (INIT / LOST)
    tracked: np.ndarray  # (N,) int64 keypoints associated with map points
    inliers: np.ndarray  # (N,) int64 PnP inliers (init frames: triangulated points)
    state: tuple  # (N,) "INIT" (waiting for parallax), "OK" or "LOST"
    initialized_at: int  # frame of the first initialisation, -1 if none
    seconds: np.ndarray  # (N,) wall time of ``track`` per frame
    scale: float  # baseline length given to the first init pair (NaN if none)
    segment: np.ndarray  # (N,) int64 map number (0 = first map, +1 per re-init), -1 untracked
    inits: tuple = ()  # frame index of every (re-)initialisation

    @property
    def valid(self) -> np.ndarray:
        """(N,) bool, True where a pose was estimated."""
        return np.isfinite(self.T_w_c).all(axis=(1, 2))


def tracked_ate(gt_T_w_c: np.ndarray, result: MonoVOResult, align: str = "sim3",
                segment: "int | None" = 0) -> "tuple[float, float]":
    """ATE (m) over the tracked frames of one map ``segment`` (None = all) and the GT path
    length (m) over the same frames. gt_T_w_c: (N,4,4) GT camera-to-world poses."""
    keep = result.valid & ((result.segment == segment) if segment is not None else True)
    if keep.sum() < 3:
        raise ValueError(f"result: expected >= 3 tracked frames in segment {segment}, got {int(keep.sum())}")
    g = np.asarray(gt_T_w_c, np.float64)[keep]
    length = float(np.linalg.norm(np.diff(g[:, :3, 3], axis=0), axis=1).sum())
    return ate(g, result.T_w_c[keep], align=align), length


def _check_K(K) -> np.ndarray:
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3) or not np.isfinite(K).all() or min(K[0, 0], K[1, 1]) <= 0 or not np.allclose(K[2], [0, 0, 1]):
        raise ValueError(f"K: expected finite (3,3) intrinsics, fx, fy > 0, last row [0,0,1], got {K.tolist()}")
    return K


def _check_positive(name: str, value, integer: bool = False):
    kinds = (int, np.integer) if integer else (int, float, np.integer, np.floating)
    if isinstance(value, bool) or not isinstance(value, kinds) or not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name}: expected a positive finite {'integer' if integer else 'number'}, got {value!r}")
    return value


def _pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, np.ravel(t)
    return T


class MonoVO:
    """Monocular VO: ``track(img)`` per frame -> T_w_c (4,4) or None (INIT / LOST).

    Args:
        K: (3,3) intrinsics, pixels. n_features: ORB features per image.
        min_parallax_px: median match displacement (init) / rotation-compensated parallax to
            the last keyframe (new points) that must be reached, pixels.
        min_points: matches and triangulated points an initialisation needs.
        min_inliers: PnP inliers under which the frame is LOST.
        ratio: Lowe ratio of the Hamming matches. reproj_px: RANSAC / inlier threshold, px.
        min_angle_deg: smallest ray angle of a triangulated point.
        scale: length of the init pair's translation: None = 1 (arbitrary units), a number,
            or a callable ``scale(ref_index, cur_index)`` (e.g. the GT distance: a fair
            comparison with a metric method); called again at each re-initialisation.
    """

    def __init__(self, K, n_features: int = DEFAULT_FEATURES, min_parallax_px: float = 5.0,
                 min_points: int = 50, min_inliers: int = 15, ratio: float = 0.8,
                 reproj_px: float = 2.0, min_angle_deg: float = 1.0, scale: ScaleArg = None):
        self.K = _check_K(K)
        self.orb = make_orb(n_features)
        self.min_parallax_px = float(_check_positive("min_parallax_px", min_parallax_px))
        self.min_points = int(_check_positive("min_points", min_points, integer=True))
        self.min_inliers = int(_check_positive("min_inliers", min_inliers, integer=True))
        if not 0 < _check_positive("ratio", ratio) <= 1:
            raise ValueError(f"ratio: expected a number in (0, 1], got {ratio!r}")
        self.ratio = float(ratio)
        self.reproj_px = float(_check_positive("reproj_px", reproj_px))
        self.min_cos = float(np.cos(np.radians(_check_positive("min_angle_deg", min_angle_deg))))
        if scale is not None and not callable(scale):
            _check_positive("scale", scale)
        self.scale = scale
        self.matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
        self.points = np.zeros((0, 3))  # (M,3) map points, world frame
        self.state, self.index, self.segment = "INIT", -1, -1
        self.tracked = self.inliers = 0
        self.inits: list = []
        self.scales: list = []
        self.anchored: dict = {}  # untracked reference frame -> (T_w_c, segment, points) set by its init
        self._ref = self._last = self._kf = None
        self._shape = None

    def track(self, img: np.ndarray) -> "np.ndarray | None":
        """Track one (H,W,3) uint8 RGB image; returns its T_w_c (4,4) or None."""
        img = np.asarray(img)
        if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
            raise ValueError(f"img: expected (H,W,3) uint8 RGB, got {img.shape} {img.dtype}")
        if self._shape is not None and img.shape != self._shape:
            raise ValueError(f"img: expected the first frame's shape {self._shape}, got {img.shape}")
        self._shape, self.index = img.shape, self.index + 1
        frame = make_frame(self.index, img, None, self.K, 1.0, self.orb)
        self.tracked = self.inliers = 0
        if self.state != "OK":
            return self._try_init(frame)
        if not self._track_frame(frame):
            self.state, self._ref = "LOST", self._last  # re-initialise from the last tracked pose
            return None
        self._update_map(frame)
        self._last = frame
        self.tracked = int((frame.map_ids >= 0).sum())
        return np.linalg.inv(frame.T_c_w)

    def _try_init(self, frame: Frame) -> "np.ndarray | None":
        """Two-view initialisation against the reference frame (essential matrix + triangulation)."""
        ref = self._ref
        i_ref, i_cur = ([], []) if ref is None else ratio_matches(self.matcher, ref.feats.desc, frame.feats.desc,
                                                                  self.ratio)
        if len(i_ref) < self.min_points:  # reference lost from view: start again from here
            self._ref = frame
            return None
        uv_ref, uv_cur = ref.feats.uv[i_ref], frame.feats.uv[i_cur]
        if np.median(np.linalg.norm(uv_cur - uv_ref, axis=1)) < self.min_parallax_px:
            return None
        E, mask = cv2.findEssentialMat(uv_ref, uv_cur, self.K, cv2.RANSAC, 0.999, self.reproj_px / 2)
        if E is None or E.shape[0] < 3:
            return None
        n, R, t, mask = cv2.recoverPose(E[:3], uv_ref, uv_cur, self.K, mask=mask)
        if n < self.min_points:
            return None
        scale = 1.0 if self.scale is None else self.scale(ref.index, frame.index) if callable(self.scale) else self.scale
        _check_positive("scale", scale)
        # a reference never tracked (after LOST) is anchored at the last tracked pose
        T_ref_w = ref.T_c_w if ref.T_c_w is not None else self._last.T_c_w if self._last else np.eye(4)
        T_cur_w = _pose(R, t.ravel() * scale) @ T_ref_w
        X, good = triangulate(self.K, T_ref_w, T_cur_w, uv_ref, uv_cur, self.reproj_px, self.min_cos)
        good &= mask.ravel() > 0
        if good.sum() < self.min_points:
            return None
        if ref.T_c_w is None:
            ref.T_c_w = T_ref_w
            self.anchored[ref.index] = (np.linalg.inv(T_ref_w), self.segment + 1, int(good.sum()))
        self.points, ref.map_ids[:] = np.zeros((0, 3)), -1  # a new map
        self._add_points(X[good], (ref, i_ref[good]), (frame, i_cur[good]))
        frame.T_c_w = T_cur_w
        self.state, self.segment, self._kf, self._last = "OK", self.segment + 1, frame, frame
        self.inits.append(frame.index)
        self.scales.append(float(scale))
        self.tracked = self.inliers = int(good.sum())
        return np.linalg.inv(T_cur_w)

    def _add_points(self, X: np.ndarray, *views: "tuple[Frame, np.ndarray]") -> None:
        """Append (M,3) world points and link them to keypoint indices (M,) of each view."""
        ids = len(self.points) + np.arange(len(X))
        self.points = np.concatenate([self.points, X])
        for frame, idx in views:
            frame.map_ids[idx] = ids

    def _track_frame(self, frame: Frame) -> bool:
        """PnP RANSAC + LM refinement against the map points seen in the last frame."""
        ids, i_cur = self._map_matches(self._last, frame)
        if self._kf is not self._last:  # the keyframe's points the last frame missed
            ids_kf, i_kf = self._map_matches(self._kf, frame)
            new = ~np.isin(i_kf, i_cur) & ~np.isin(ids_kf, ids)
            ids, i_cur = np.concatenate([ids, ids_kf[new]]), np.concatenate([i_cur, i_kf[new]])
        if len(i_cur) < max(self.min_inliers, 6):
            return False
        uv = frame.feats.uv[i_cur]
        ok, rvec, tvec, inl = cv2.solvePnPRansac(self.points[ids], uv, self.K, None, iterationsCount=200,
                                                 reprojectionError=self.reproj_px, confidence=0.999)
        if not ok or inl is None or len(inl) < self.min_inliers:
            return False
        inl = inl.ravel()
        rvec, tvec = cv2.solvePnPRefineLM(self.points[ids[inl]], uv[inl], self.K, None, rvec, tvec)
        T_c_w = _pose(cv2.Rodrigues(rvec)[0], tvec)
        good = reprojection_error(self.K, T_c_w, self.points[ids], uv) < self.reproj_px
        self.inliers = int(good.sum())
        if self.inliers < self.min_inliers:
            return False
        frame.T_c_w, frame.map_ids[i_cur[good]] = T_c_w, ids[good]
        return True

    def _map_matches(self, view: Frame, frame: Frame) -> "tuple[np.ndarray, np.ndarray]":
        """Map ids (M,) of ``view``'s keypoints matched to ``frame``'s keypoints (M,)."""
        has = np.flatnonzero(view.map_ids >= 0)
        i_view, i_cur = ratio_matches(self.matcher, view.feats.desc[has], frame.feats.desc, self.ratio)
        return view.map_ids[has[i_view]], i_cur

    def _update_map(self, frame: Frame) -> None:
        """Link keyframe map points the frame sees; triangulate new ones once parallax suffices."""
        kf = self._kf
        i_kf, i_cur = ratio_matches(self.matcher, kf.feats.desc, frame.feats.desc, self.ratio)
        free = frame.map_ids[i_cur] < 0
        i_kf, i_cur = i_kf[free], i_cur[free]
        ids = kf.map_ids[i_kf]
        seen = ids >= 0
        close = reprojection_error(self.K, frame.T_c_w, self.points[ids[seen]], frame.feats.uv[i_cur[seen]]) < self.reproj_px
        frame.map_ids[i_cur[seen][close]] = ids[seen][close]
        T_cur_kf = frame.T_c_w @ np.linalg.inv(kf.T_c_w)
        H = self.K @ T_cur_kf[:3, :3] @ np.linalg.inv(self.K)  # pure-rotation homography kf -> cur
        uv_kf = kf.feats.uv[i_kf[~seen]]
        uv_rot = np.c_[uv_kf, np.ones(len(uv_kf))] @ H.T
        uv_rot = uv_rot[:, :2] / uv_rot[:, 2:]
        uv_cur = frame.feats.uv[i_cur[~seen]]
        if len(uv_cur) == 0 or np.median(np.linalg.norm(uv_cur - uv_rot, axis=1)) < self.min_parallax_px:
            return
        X, good = triangulate(self.K, kf.T_c_w, frame.T_c_w, uv_kf, uv_cur, self.reproj_px, self.min_cos)
        self._add_points(X[good], (kf, i_kf[~seen][good]), (frame, i_cur[~seen][good]))
        self._kf = frame


def run_mono_vo(images: np.ndarray, K, *, n_features: int = DEFAULT_FEATURES, scale: ScaleArg = None,
                progress: bool = False, **options) -> MonoVOResult:
    """Run ``MonoVO`` over a video: images (N,H,W,3) uint8 RGB, K (3,3) -> MonoVOResult.

    ``scale`` and ``options`` (min_parallax_px, min_points, ...) go to ``MonoVO``. The first
    map's reference frame gets T_w_c = I and state "OK" afterwards (its pose is only known
    once the initialisation succeeds; ``track`` returned None for it).
    """
    images = np.asarray(images)
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8 or len(images) < 1:
        raise ValueError(f"images: expected (N,H,W,3) uint8 RGB with N >= 1, got {images.shape} {images.dtype}")
    vo = MonoVO(K, n_features=n_features, scale=scale, **options)
    n = len(images)
    T = np.full((n, 4, 4), np.nan)
    tracked, inliers, seconds, segment = np.zeros((4, n), np.int64)
    seconds, segment[:], state = seconds.astype(np.float64), -1, []
    for i, img in enumerate(images):
        t0 = time.perf_counter()
        pose = vo.track(img)
        seconds[i] = time.perf_counter() - t0
        state.append(vo.state)
        tracked[i], inliers[i] = vo.tracked, vo.inliers
        if pose is not None:
            T[i], segment[i] = pose, vo.segment
        if progress and (i + 1) % 50 == 0:
            print(f"mono_vo: frame {i + 1}/{n} {state[-1]} tracked {tracked[i]}", flush=True)
    for j, (T_w_ref, seg, num) in vo.anchored.items():
        T[j], state[j], segment[j], tracked[j], inliers[j] = T_w_ref, "OK", seg, num, num
    return MonoVOResult(T_w_c=T, tracked=tracked, inliers=inliers, state=tuple(state),
                        initialized_at=vo.inits[0] if vo.inits else -1, seconds=seconds,
                        scale=vo.scales[0] if vo.scales else float("nan"), segment=segment,
                        inits=tuple(vo.inits))
