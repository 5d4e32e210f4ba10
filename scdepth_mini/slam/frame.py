"""One tracked image: ORB keypoints, their depth, and the virtual stereo coordinate.

Conventions (as in :mod:`scdepth_mini.geometry`): pixel ``u`` is the column and ``v`` the row,
pixel centres are integers; depth is z-depth in the camera frame (OpenCV: x right, y down,
z forward); poses are 4×4 ``T_a_b`` mapping frame-b coordinates to frame a. A frame stores
``T_c_w`` (world → camera) internally, like ORB-SLAM2's ``Tcw``; systems report ``T_w_c``.

The pseudo-RGBD idea (SC-Depth §5, ORB-SLAM2's RGB-D mode): every keypoint whose depth is
known gets a *virtual right coordinate* ``u_R = u − bf/d`` as if a stereo camera with
baseline·fx = ``bf`` had seen it, so the same 3-dof residual (u, v, u_R) serves RGB-D input.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

SCALE_FACTOR = 1.2  # ORB pyramid scale between levels (ORB-SLAM2's default)
NUM_LEVELS = 8
DEFAULT_FEATURES = 2000


def to_gray(img: np.ndarray) -> np.ndarray:
    """(H,W,3) uint8 RGB or (H,W) uint8 -> (H,W) uint8 gray; other input is a clear error."""
    img = np.asarray(img)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
        raise ValueError(f"img: expected (H,W,3) or (H,W) uint8, got {img.shape} {img.dtype}")
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img


def make_orb(n_features: int = DEFAULT_FEATURES) -> "cv2.ORB":
    """OpenCV ORB with ORB-SLAM2's pyramid (8 levels, factor 1.2) and a small FAST threshold."""
    if not isinstance(n_features, (int, np.integer)) or n_features < 10:
        raise ValueError(f"n_features: expected an integer >= 10, got {n_features!r}")
    return cv2.ORB_create(nfeatures=int(n_features), scaleFactor=SCALE_FACTOR, nlevels=NUM_LEVELS,
                          edgeThreshold=19, patchSize=31, fastThreshold=7)


@dataclass(frozen=True)
class Features:
    """ORB keypoints of one image.

    uv: (N,2) float64 pixel coordinates (u column, v row); octave: (N,) int pyramid level;
    desc: (N,32) uint8 256-bit descriptors. ``inv_sigma2 = 1.2^(-2·octave)`` is the
    information weight of each keypoint's residual.
    """
    uv: np.ndarray
    octave: np.ndarray
    desc: np.ndarray

    def __len__(self) -> int:
        return len(self.uv)

    @property
    def inv_sigma2(self) -> np.ndarray:
        return SCALE_FACTOR ** (-2.0 * self.octave)


def extract_orb(img: np.ndarray, orb: "cv2.ORB | None" = None, n_features: int = DEFAULT_FEATURES) -> Features:
    """ORB features of an (H,W,3) RGB or (H,W) gray uint8 image (``orb`` from make_orb, reused)."""
    gray = to_gray(img)
    orb = orb if orb is not None else make_orb(n_features)
    kps, desc = orb.detectAndCompute(gray, None)
    if desc is None or not kps:
        return Features(np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros((0, 32), np.uint8))
    uv = np.array([k.pt for k in kps], dtype=np.float64)
    octave = np.array([k.octave for k in kps], dtype=np.int64)
    return Features(uv, octave, desc)


def keypoint_depth(depth: np.ndarray, uv: np.ndarray, edge_ratio: "float | None" = None) -> np.ndarray:
    """(H,W) z-depth sampled at the nearest pixel of each (N,2) keypoint -> (N,); <= 0 or
    non-finite means "no depth" and is returned as 0.

    ``edge_ratio`` (> 1): also 0 where the keypoint's 3×3 pixel neighbourhood spans a depth
    ratio max/min above it (or holds a pixel without depth). Corners like occlusion
    boundaries, and there the depth under a keypoint may belong to either surface — for
    a network's (upsampled) depth it is a blend of both. None keeps every depth (ORB-SLAM2).
    """
    h, w = depth.shape
    cols = np.clip(np.rint(uv[:, 0]).astype(np.int64), 0, w - 1)
    rows = np.clip(np.rint(uv[:, 1]).astype(np.int64), 0, h - 1)
    d = depth[rows, cols].astype(np.float64)
    ok = np.isfinite(d) & (d > 0)
    if edge_ratio is not None:
        if isinstance(edge_ratio, bool) or not np.isfinite(edge_ratio) or edge_ratio <= 1:
            raise ValueError(f"edge_ratio: expected None or a number > 1, got {edge_ratio!r}")
        off = np.arange(-1, 2)
        r = np.clip(rows[:, None, None] + off[None, :, None], 0, h - 1)
        c = np.clip(cols[:, None, None] + off[None, None, :], 0, w - 1)
        patch = depth[r, c].reshape(len(d), 9).astype(np.float64)  # (N,9)
        good = np.isfinite(patch).all(axis=1) & (patch.min(axis=1) > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ok &= good & (patch.max(axis=1) <= edge_ratio * patch.min(axis=1))
    return np.where(ok, d, 0.0)


def project_points(points_w: np.ndarray, T_c_w: np.ndarray, K: np.ndarray):
    """World points (M,3) -> (uv (M,2), z (M,)) in the camera T_c_w; z <= 0 is behind."""
    p_c = points_w @ T_c_w[:3, :3].T + T_c_w[:3, 3]
    z = p_c[:, 2]
    safe = np.where(np.abs(z) > 1e-9, z, 1e-9)
    u = K[0, 0] * p_c[:, 0] / safe + K[0, 2]
    v = K[1, 1] * p_c[:, 1] / safe + K[1, 2]
    return np.stack([u, v], axis=1), z


def right_coordinate(u: np.ndarray, depth: np.ndarray, bf: float) -> np.ndarray:
    """Virtual right-image column ``u_R = u − bf/d`` (N,); −1 where depth <= 0 (ORB-SLAM2's mark)."""
    u, depth = np.asarray(u, np.float64), np.asarray(depth, np.float64)
    safe = np.where(depth > 0, depth, 1.0)
    return np.where(depth > 0, u - bf / safe, -1.0)


@dataclass
class Frame:
    """A frame being tracked: features, per-keypoint depth and u_R, pose, map-point links.

    index: frame number; K: (3,3); T_c_w: (4,4) world → camera (None until tracked);
    depth_kp, u_right: (N,); map_ids: (N,) int, −1 where no map point is associated.
    """
    index: int
    feats: Features
    depth_kp: np.ndarray
    u_right: np.ndarray
    K: np.ndarray
    T_c_w: "np.ndarray | None" = None
    map_ids: np.ndarray = field(default=None)  # type: ignore[assignment]
    image_size: "tuple[int, int] | None" = None  # (H, W)

    def __post_init__(self):
        if self.map_ids is None:
            self.map_ids = np.full(len(self.feats), -1, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.feats)

    def rescale_depth(self, scale: float, bf: float) -> None:
        """Multiply every keypoint depth by ``scale`` > 0 and recompute u_R (no depth stays none)."""
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale: expected a finite number > 0, got {scale!r}")
        self.depth_kp = self.depth_kp * scale
        self.u_right = right_coordinate(self.feats.uv[:, 0], self.depth_kp, bf)

    def backproject(self, idx: np.ndarray) -> np.ndarray:
        """World points (M,3) of keypoints ``idx`` from their depth and the frame pose."""
        if self.T_c_w is None:
            raise ValueError("Frame.backproject: the frame has no pose yet")
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        uv, z = self.feats.uv[idx], self.depth_kp[idx]
        p_c = np.stack([(uv[:, 0] - cx) * z / fx, (uv[:, 1] - cy) * z / fy, z], axis=1)
        T_w_c = np.linalg.inv(self.T_c_w)
        return p_c @ T_w_c[:3, :3].T + T_w_c[:3, 3]


def make_frame(index: int, img: np.ndarray, depth: "np.ndarray | None", K: np.ndarray, bf: float,
               orb: "cv2.ORB | None" = None, max_depth: float = np.inf,
               edge_ratio: "float | None" = None) -> Frame:
    """Extract features and attach depth (None = monocular: every depth 0, every u_R −1).

    depth: (H,W) z-depth in metres (or the network's units), same size as img; keypoints
    with depth outside (0, max_depth], or on a depth edge (``edge_ratio``, see
    :func:`keypoint_depth`), count as "no depth".
    """
    feats = extract_orb(img, orb)
    if depth is None:
        d = np.zeros(len(feats))
    else:
        depth = np.asarray(depth)
        if depth.shape != np.asarray(img).shape[:2]:
            raise ValueError(f"depth: expected shape {np.asarray(img).shape[:2]} (the image's), got {depth.shape}")
        d = keypoint_depth(depth, feats.uv, edge_ratio)
        d = np.where(d <= max_depth, d, 0.0)
    return Frame(index, feats, d, right_coordinate(feats.uv[:, 0], d, bf), np.asarray(K, np.float64),
                 image_size=tuple(np.asarray(img).shape[:2]))
