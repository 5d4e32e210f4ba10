"""Weak rectification of hand-held video (SC-Depth Table 4 "WR", Bian et al. 2020).

A pose network finds image rotation hard to learn, so for each training pair the relative
rotation is removed before training: the source image is re-rendered as if the source
camera had the target's orientation, leaving only translation between the pair.

Geometry (conventions of ``geometry.py``): ``X_src = R X_tgt + t`` with ``T_src_tgt = [R | t]``.
Define the derotated source camera src' at the source's position with the target's
orientation, ``X_src' = Rᵀ X_src``. Its pixel x' and the source pixel x are related by the
pure-rotation homography ``x ~ K R K⁻¹ x'``, so the derotated image is the source resampled
there, ``I_src'(x') = I_src(K R K⁻¹ x')``, and the pair's remaining motion is

    T_src'_tgt = [Rᵀ | 0] @ T_src_tgt = [I | Rᵀ t]    (when the R used is the true one).

Pixels whose ray leaves the source image come out black (0); they are inside the image
frame, so the warp's out-of-view mask does not flag them. ``derotate_valid`` marks them:
``SnippetDataset`` hands them on as ``Snippet.content_src`` and the objective drops every
pixel that would learn from them. At offset 6 in the room, 16° turns blacken up to a quarter
of a source; with those pixels left in, a run's L_G rose from 0.1 to 0.8 over 800 steps (the
depths there turn inconsistent, and M_s then hides their photometric error); without them it
stays near 0.04.

At inference a model trained on rectified pairs needs each pair derotated the same way:
``video_rotations`` (ORB or GT per consecutive pair) and ``inference.predict_relative_poses``.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch


ROTATION_SOURCES = ("orb", "gt")
MIN_INLIERS = 15
# MAGSAC++ (OpenCV's USAC, deterministic seed) halves plain RANSAC's worst rotation errors on
# rendered hand-held pairs; builds without USAC fall back to RANSAC.
ESSENTIAL_METHOD = getattr(cv2, "USAC_MAGSAC", cv2.RANSAC)


@dataclass(frozen=True)
class RotationEstimate:
    """R: (3,3) float64 R_src_tgt (target-camera directions into the source camera);
    num_matches: cross-checked ORB matches; num_inliers: RANSAC inliers kept by recoverPose;
    ok: False when there were too few inliers and R fell back to the identity."""
    R: np.ndarray
    num_matches: int
    num_inliers: int
    ok: bool


def _grey(img: np.ndarray, name: str) -> np.ndarray:
    img = np.asarray(img)
    if img.ndim != 3 or img.shape[-1] != 3 or img.dtype != np.uint8:
        raise ValueError(f"{name}: expected an (H,W,3) uint8 RGB image, got {img.shape} {img.dtype}")
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)


def _matches(grey_tgt, grey_src, num_features: int) -> tuple[np.ndarray, np.ndarray]:
    """Matched pixel coordinates (M,2) float64 in the target and in the source (ORB + cross-check)."""
    orb = cv2.ORB_create(nfeatures=num_features, edgeThreshold=15, patchSize=15, fastThreshold=5)
    kp_t, des_t = orb.detectAndCompute(grey_tgt, None)
    kp_s, des_s = orb.detectAndCompute(grey_src, None)
    if des_t is None or des_s is None:
        return np.zeros((0, 2)), np.zeros((0, 2))
    matches = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(des_t, des_s)
    pts_t = np.array([kp_t[m.queryIdx].pt for m in matches], dtype=np.float64).reshape(-1, 2)
    pts_s = np.array([kp_s[m.trainIdx].pt for m in matches], dtype=np.float64).reshape(-1, 2)
    return pts_t, pts_s


def estimate_rotation(img_tgt: np.ndarray, img_src: np.ndarray, K, num_features: int = 2000,
                      min_inliers: int = MIN_INLIERS) -> RotationEstimate:
    """Relative rotation R_src_tgt of a pair from ORB matches and the essential matrix.

    Args: img_tgt, img_src (H,W,3) uint8 RGB; K (3,3) pixels (shared); num_features: ORB
        keypoints per image; min_inliers: below this R falls back to the identity (ok=False).

    OpenCV's ``recoverPose(E, pts1, pts2, K)`` returns R, t with ``x2 = R x1 + t`` for a
    point x1 in camera 1 — i.e. ``T_2_1``. Passing the target's points as pts1 and the
    source's as pts2 therefore gives ``T_src_tgt`` directly: R is R_src_tgt (and t, unused,
    is only a unit direction).

    Accuracy: on small rotation-heavy pairs a sideways translation and a yaw look alike
    (the rotation-translation ambiguity of narrow fields of view), so expect ~1° errors at
    128×160; the derotated pair is still photometrically close, which is what WR needs.
    """
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3):
        raise ValueError(f"K: expected (3,3) intrinsics, got {K.shape}")
    pts_t, pts_s = _matches(_grey(img_tgt, "img_tgt"), _grey(img_src, "img_src"), num_features)
    fail = RotationEstimate(np.eye(3), len(pts_t), 0, False)
    if len(pts_t) < max(min_inliers, 5):
        return fail
    E, mask = cv2.findEssentialMat(pts_t, pts_s, K, method=ESSENTIAL_METHOD, prob=0.999, threshold=1.0)
    if E is None or E.shape != (3, 3):  # degenerate: none, or several stacked solutions
        return fail
    inliers, R, _, mask = cv2.recoverPose(E, pts_t, pts_s, K, mask=mask)
    if inliers < min_inliers:
        return RotationEstimate(np.eye(3), len(pts_t), int(inliers), False)
    return RotationEstimate(np.asarray(R, dtype=np.float64), len(pts_t), int(inliers), True)


def rotation_homography(K, R_src_tgt) -> np.ndarray:
    """H (3,3) = K R K⁻¹: maps a derotated (target-oriented) pixel [u,v,1] to source pixels."""
    K, R = np.asarray(K, dtype=np.float64), np.asarray(R_src_tgt, dtype=np.float64)
    if K.shape != (3, 3) or R.shape != (3, 3):
        raise ValueError(f"K, R_src_tgt: expected (3,3) each, got {K.shape} and {R.shape}")
    return K @ R @ np.linalg.inv(K)


def derotate(img_src: np.ndarray, K, R_src_tgt) -> np.ndarray:
    """The source image seen with the target's orientation: ``out(x') = img_src(K R K⁻¹ x')``.

    Args: img_src (H,W,3) or (H,W) (any dtype cv2 warps, e.g. uint8); K (3,3); R_src_tgt (3,3).
    Returns: the same shape and dtype; pixels whose ray leaves the source are 0 (black).
    ``cv2.warpPerspective`` with ``WARP_INVERSE_MAP`` samples ``src(M x)`` for every output
    pixel x, which is exactly the resampling above with M = K R K⁻¹.
    """
    img_src = np.asarray(img_src)
    h, w = img_src.shape[:2]
    return cv2.warpPerspective(img_src, rotation_homography(K, R_src_tgt), (w, h),
                               flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def derotate_valid(shape, K, R_src_tgt) -> np.ndarray:
    """(H,W) bool: True where the derotated image of ``shape`` (H,W,…) saw the source."""
    return derotate(np.full(tuple(shape[:2]), 255, np.uint8), K, R_src_tgt) == 255


def _gt_rotation(T_w_c: np.ndarray, t: int, s: int) -> np.ndarray:
    """R_src_tgt (3,3) from camera-to-world poses: R_w_srcᵀ R_w_tgt."""
    return T_w_c[s, :3, :3].T @ T_w_c[t, :3, :3]


def rectified_sources(seq, t: int, sources, rotation: str = "orb") -> tuple[np.ndarray, np.ndarray]:
    """Derotate the source frames of target ``t``.

    Args: seq: object with ``images`` (N,H,W,3) uint8, ``K`` (3,3) and, for rotation="gt",
        ``T_w_c`` (N,4,4); t: target index; sources: source indices; rotation: "orb"
        (estimate_rotation, identity where it fails) or "gt" (the ground-truth rotation).
    Returns: imgs_src (S,H,W,3) uint8 derotated, R (S,3,3) float64 the R_src_tgt used.
    """
    Rs = source_rotations(seq, t, sources, rotation)
    K = np.asarray(seq.K, dtype=np.float64)
    return np.stack([derotate(seq.images[s], K, R) for s, R in zip(sources, Rs)]), Rs


def source_rotations(seq, t: int, sources, rotation: str = "orb") -> np.ndarray:
    """R_src_tgt (S,3,3) float64 of target ``t`` and each of ``sources`` (the rotations
    :func:`rectified_sources` derotates with; arguments as there)."""
    T_w_c = getattr(seq, "T_w_c", None)
    _check_rotation_source(rotation, T_w_c, "seq.T_w_c")
    K = np.asarray(seq.K, dtype=np.float64)
    return np.stack([_pair_rotation(seq.images, K, T_w_c, t, s, rotation) for s in sources])


def video_rotations(images: np.ndarray, K, rotation: str = "orb", T_w_c=None) -> np.ndarray:
    """R_{i−1}_i (N,3,3) float64 of every consecutive pair (target i, source i − 1); entry 0 = I.

    What a model trained on weakly rectified pairs needs at inference (see
    ``inference.predict_relative_poses``). images (N,H,W,3) uint8, K (3,3) at their size;
    rotation "orb" (estimate_rotation, identity where it fails) or "gt" (needs T_w_c (N,4,4)).
    """
    _check_rotation_source(rotation, T_w_c, "T_w_c")
    K = np.asarray(K, dtype=np.float64)
    out = np.tile(np.eye(3), (len(images), 1, 1))
    for i in range(1, len(images)):
        out[i] = _pair_rotation(images, K, T_w_c, i, i - 1, rotation)
    return out


def _check_rotation_source(rotation: str, T_w_c, where: str) -> None:
    if rotation not in ROTATION_SOURCES:
        raise ValueError(f"rotation: expected one of {list(ROTATION_SOURCES)}, got {rotation!r}")
    if rotation == "gt" and T_w_c is None:
        raise ValueError(f"rotation: 'gt' needs {where} (ground-truth poses); it is missing, use 'orb'")


def _pair_rotation(images, K, T_w_c, t: int, s: int, rotation: str) -> np.ndarray:
    if rotation == "gt":
        return _gt_rotation(np.asarray(T_w_c, dtype=np.float64), t, s)
    return estimate_rotation(images[t], images[s], K).R


def derotated_poses(T_src_tgt: torch.Tensor, R_src_tgt: torch.Tensor) -> torch.Tensor:
    """T_src'_tgt (S,4,4) = [R_usedᵀ | 0] @ T_src_tgt: the pair's motion after derotation.

    With the true rotation this is [I | Rᵀ t]; with an estimate, the residual rotation stays.
    Args: T_src_tgt (S,4,4); R_src_tgt (S,3,3) the rotations used by :func:`derotate`.
    """
    D = torch.eye(4, dtype=T_src_tgt.dtype).repeat(len(T_src_tgt), 1, 1)
    D[:, :3, :3] = R_src_tgt.to(T_src_tgt.dtype).transpose(1, 2)
    return D @ T_src_tgt
