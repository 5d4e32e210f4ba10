"""Motion checks of a video (layer 1, data/): which consecutive frames barely differ.

Frames where the camera does not move teach nothing (every depth explains a zero-motion
pair), so find them before training: :func:`frame_differences`, :func:`static_spans`,
:func:`check_motion` (which refuses a clip that never moves), :func:`describe`. Every
function reads the frames one at a time, so ``images`` may be an (N,H,W,3) uint8 array or
any sequence of such frames (e.g. :class:`~scdepth_mini.data.folders.FrameFiles`).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

# Mean absolute difference (0-255 grey levels) of consecutive frames downscaled to 64 px wide
# below which the pair counts as static. Downscaling averages sensor and codec noise down to
# ~0.1-0.3 levels; a rendered room pair moving at a path turning point still differs by ~1.
STATIC_THRESHOLD = 0.5
STATIC_WIDTH = 64


@dataclass(frozen=True)
class MotionReport:
    """What :func:`check_motion` found: num_frames; static_spans: (start, end) ranges, end
    exclusive, of frames that barely differ from their predecessor; fraction_static: share
    of the num_frames − 1 consecutive pairs that are static."""
    num_frames: int
    static_spans: tuple[tuple[int, int], ...]
    fraction_static: float


def _frame(images, i: int) -> np.ndarray:
    img = np.asarray(images[i])
    if img.ndim != 3 or img.shape[-1] != 3 or img.dtype != np.uint8:
        raise ValueError(f"images: expected (N,H,W,3) uint8 frames, got frame {i} of shape {img.shape} {img.dtype}")
    return img


def frame_differences(images, width: int = STATIC_WIDTH) -> np.ndarray:
    """Mean abs difference (N−1,) in grey levels 0-255 between consecutive frames, each
    converted to grey and downscaled (area average) to ``width`` pixels wide first.
    ``images``: (N,H,W,3) uint8, or a sequence of such frames (read one at a time)."""
    if isinstance(images, np.ndarray) and (images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8):
        raise ValueError(f"images: expected (N,H,W,3) uint8, got {images.shape} {images.dtype}")
    out, prev = np.zeros(max(len(images) - 1, 0), np.float32), None
    for i in range(len(images)):
        img = _frame(images, i)
        h, w = img.shape[:2]
        size = (min(width, w), max(1, round(h * min(width, w) / w)))
        grey = cv2.resize(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), size, interpolation=cv2.INTER_AREA).astype(np.float32)
        if prev is not None:
            out[i - 1] = np.abs(grey - prev).mean()
        prev = grey
    return out


def static_spans(images, threshold: float = STATIC_THRESHOLD) -> list[tuple[int, int]]:
    """Runs of frames that barely differ from their predecessor, as (start, end), end exclusive.

    Frame i (i ≥ 1) is static when ``frame_differences(images)[i-1] < threshold`` (grey
    levels; default 0.5, see ``STATIC_THRESHOLD``). Same convention as render_sequence's
    ``static_spans``: a camera that stops for frames 3..6 gives [(3, 7)].
    """
    static = np.concatenate([[0], frame_differences(images) < threshold, [0]]).astype(np.int8)
    edges = np.diff(static)  # edges[i] = +1: a run starts at frame i+1; -1: it ends before i+1
    return [(int(a) + 1, int(b) + 1) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))]


def check_motion(video, threshold: float = STATIC_THRESHOLD) -> MotionReport:
    """Report the static spans of ``video`` (anything with ``images``: (N,H,W,3) uint8 frames).

    Raises ValueError when every consecutive pair is static: a camera that does not move
    gives no parallax, so no depth can be learned from the clip.
    """
    images = video.images
    name = getattr(video, "name", "video")
    if len(images) < 2:
        raise ValueError(f"{name}: expected at least 2 frames to check motion, got {len(images)}")
    spans = static_spans(images, threshold)
    num_static = sum(b - a for a, b in spans)
    if num_static == len(images) - 1:
        raise ValueError(f"{name}: the whole clip is static (no camera motion); depth cannot be learned from it")
    return MotionReport(len(images), tuple(spans), num_static / (len(images) - 1))


def describe(video, threshold: float = STATIC_THRESHOLD) -> str:
    """A short summary of ``video`` (a VideoFrames or any object with images and K) for printing."""
    images, K = video.images, np.asarray(video.K)
    n, (h, w) = len(images), np.asarray(images[0]).shape[:2]
    spans = static_spans(images, threshold) if n > 1 else []
    lines = [f"{getattr(video, 'name', 'video')}: {n} frames of {h}x{w} (H x W) from {getattr(video, 'source', '?')}",
             f"  K: fx={K[0, 0]:.1f} fy={K[1, 1]:.1f} cx={K[0, 2]:.1f} cy={K[1, 2]:.1f}"
             f" ({getattr(video, 'intrinsics_note', 'intrinsics given')})",
             f"  static spans (end exclusive): {spans if spans else 'none'}"]
    return "\n".join(lines)
