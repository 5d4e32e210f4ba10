"""The Pseudo-RGBD SLAM system: images + depth (+ optional relative-pose guesses) → trajectory.

``PseudoRGBDSLAM(K).track(img, depth, pose_guess=None) -> T_w_c`` runs one frame;
``run_slam(images, depths, K, pose_guesses=None) -> SlamResult`` runs a whole video with
per-frame statistics (state, tracked map points, inliers, keyframe flag, time per stage).

Depth units are whatever the depth source uses (metres for GT, the network's unknown but
consistent scale for SC-Depth). The virtual stereo baseline and the "close point" threshold
are therefore set relative to the first frame's median depth ``m0``: baseline = 0.04·m0,
close = 35·baseline (ORB-SLAM2's KITTI settings, b = 0.54 m and ThDepth = 35, over a typical
KITTI median depth), so scaling every depth map by s scales the trajectory by s and
changes nothing else. Frame 0 defines the world: T_w_c[0] = I.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from scdepth_mini.slam.frame import DEFAULT_FEATURES, make_frame, make_orb
from scdepth_mini.slam.tracking import INIT, Tracker, TrackerConfig

BASELINE_OF_MEDIAN = 0.04
CLOSE_OF_BASELINE = 35.0


@dataclass(frozen=True)
class SlamResult:
    """A tracked video of N frames.

    T_w_c (N,4,4) camera-to-world (NaN where not tracked, i.e. while INIT); state: tuple of
    "INIT"/"OK"/"LOST"; tracked, inliers, matched_last (N,) int; keyframe (N,) bool;
    seconds (N,) per frame; stage_seconds: stage -> (N,) (extract, track, map); map_points
    (M,3) world; keyframes: frame indices; initialized_at: first tracked frame (−1 = never);
    bf: the virtual stereo baseline·fx; depth_scale (N,) the factor each frame's depth was
    scaled by to agree with the map (TrackerConfig.align_depth_scale; 1 where off).
    """
    T_w_c: np.ndarray
    state: tuple
    tracked: np.ndarray
    inliers: np.ndarray
    matched_last: np.ndarray
    keyframe: np.ndarray
    seconds: np.ndarray
    stage_seconds: dict
    map_points: np.ndarray
    keyframes: tuple
    initialized_at: int
    bf: float
    depth_scale: "np.ndarray | None" = None

    @property
    def lost_frames(self) -> int:
        return sum(s == "LOST" for s in self.state)

    def frames(self) -> list:
        """Per-frame dicts (frame, state, tracked, inliers, keyframe, seconds) for JSON."""
        return [dict(frame=i, state=s, tracked=int(self.tracked[i]), inliers=int(self.inliers[i]),
                     keyframe=bool(self.keyframe[i]), seconds=float(self.seconds[i]))
                for i, s in enumerate(self.state)]


@dataclass
class _Log:
    rows: list = field(default_factory=list)


class PseudoRGBDSLAM:
    """ORB-SLAM2-style RGB-D tracking fed with (predicted) depth; see the module docstring."""

    def __init__(self, K, n_features: int = DEFAULT_FEATURES, bf: "float | None" = None,
                 close_depth: "float | None" = None, config: TrackerConfig = TrackerConfig()):
        K = np.asarray(K, np.float64)
        if K.shape != (3, 3) or not np.isfinite(K).all() or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ValueError(f"K: expected a (3,3) intrinsics matrix with fx, fy > 0, got {K.tolist()}")
        self.K, self.config = K, config
        self.orb = make_orb(n_features)
        self.bf, self.close_depth = bf, close_depth
        self.tracker: "Tracker | None" = None
        self.index = 0
        self._log = _Log()

    def track(self, img, depth, pose_guess=None) -> np.ndarray:
        """Track one (H,W,3) uint8 image with its (H,W) depth; pose_guess = T_prev_cur (4,4)
        or None (constant-velocity model). Returns T_w_c (4,4), NaN while INIT."""
        depth = _check_depth(depth, np.asarray(img).shape[:2])
        if pose_guess is not None:
            pose_guess = _check_pose("pose_guess", pose_guess)
        if self.tracker is None:
            self._start(depth)
        t0 = time.perf_counter()
        frame = make_frame(self.index, img, depth, self.K, self.tracker.bf, self.orb,
                           edge_ratio=self.config.depth_edge_ratio)
        t1 = time.perf_counter()
        use_guess = pose_guess if self.tracker.state != INIT else None
        stats = self.tracker.track(frame, use_guess)
        t2 = time.perf_counter()
        self._log.rows.append((frame, stats, t1 - t0, t2 - t1))
        self.index += 1
        return _pose_or_nan(frame.T_c_w)

    def _start(self, depth: np.ndarray) -> None:
        m0 = float(np.median(depth[depth > 0])) if (depth > 0).any() else 1.0
        bf = self.bf if self.bf is not None else self.K[0, 0] * BASELINE_OF_MEDIAN * m0
        close = self.close_depth if self.close_depth is not None else CLOSE_OF_BASELINE * bf / self.K[0, 0]
        self.tracker = Tracker(bf, close, self.config)

    def result(self) -> SlamResult:
        """Everything tracked so far as a SlamResult."""
        rows = self._log.rows
        n = len(rows)
        T = np.stack([_pose_or_nan(self.tracker.trajectory_c_w(f.index)) for f, *_ in rows]) if n else np.zeros((0, 4, 4))
        state = tuple(s.state for _, s, *_ in rows)
        col = lambda name: np.array([getattr(s, name) for _, s, *_ in rows], dtype=np.int64)  # noqa: E731
        extract = np.array([r[2] for r in rows])
        track = np.array([r[3] for r in rows])
        first = next((i for i, s in enumerate(state) if s != INIT), -1)
        world = self.tracker.map if self.tracker else None
        return SlamResult(T, state, col("tracked"), col("inliers"), col("matched_last"),
                          np.array([s.keyframe for _, s, *_ in rows], bool), extract + track,
                          {"extract": extract, "track": track},
                          world.points.copy() if world else np.zeros((0, 3)),
                          tuple(kf.index for kf in world.keyframes) if world else (), first,
                          float(self.tracker.bf) if self.tracker else float("nan"),
                          np.array([s.depth_scale for _, s, *_ in rows], np.float64))


def run_slam(images, depths, K, pose_guesses=None, *, n_features: int = DEFAULT_FEATURES,
             config: TrackerConfig = TrackerConfig(), progress: bool = False, **kwargs) -> SlamResult:
    """Track a video: images (N,H,W,3) uint8, depths (N,H,W); pose_guesses None or (N,4,4)
    where entry i is T_{i-1}_i (entry 0 unused), e.g. chained from PoseNet."""
    images = np.asarray(images)
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise ValueError(f"images: expected (N,H,W,3) uint8, got {images.shape} {images.dtype}")
    if len(depths) != len(images):
        raise ValueError(f"depths: expected {len(images)} depth maps (one per image), got {len(depths)}")
    if pose_guesses is not None and len(pose_guesses) != len(images):
        raise ValueError(f"pose_guesses: expected {len(images)} poses (entry 0 unused), got {len(pose_guesses)}")
    slam = PseudoRGBDSLAM(K, n_features=n_features, config=config, **kwargs)
    frames = range(len(images))
    if progress:
        from tqdm.auto import tqdm
        frames = tqdm(frames, desc="SLAM", unit="frame")
    for i in frames:
        slam.track(images[i], depths[i], None if pose_guesses is None or i == 0 else pose_guesses[i])
    return slam.result()


def _pose_or_nan(T_c_w) -> np.ndarray:
    return np.full((4, 4), np.nan) if T_c_w is None else np.linalg.inv(T_c_w)


def _check_depth(depth, shape) -> np.ndarray:
    depth = np.asarray(depth, dtype=np.float64)
    if depth.shape != tuple(shape):
        raise ValueError(f"depth: expected shape {tuple(shape)} (the image's H,W), got {depth.shape}")
    if np.isnan(depth).any() or (depth < 0).any():
        raise ValueError("depth: expected finite values >= 0 (0 = no depth), got NaN or negative values")
    return depth


def _check_pose(name: str, T) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ValueError(f"{name}: expected a finite (4,4) pose, got shape {T.shape}")
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-4 or abs(np.linalg.det(R) - 1) > 1e-4:
        raise ValueError(f"{name}: expected a rigid transform (orthonormal rotation), got {R.tolist()}")
    return T
