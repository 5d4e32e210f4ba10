"""Your own videos as training data: SC-Depth prepared folders, image folders, video files.

Every loader returns a :class:`VideoFrames` (images (N,H,W,3) uint8 RGB and K (3,3)
float64 pixels, pixel centres at integers), which :class:`~scdepth_mini.data.snippets.SnippetDataset`
accepts as it accepts a rendered :class:`~scdepth_mini.data.synthetic.Sequence`.

- :func:`load_prepared_folder`: the format of the authors' prepared data sets
  (``root/<scene>/*.jpg|png`` + ``root/<scene>/cam.txt``, ``root/train.txt``, ``root/val.txt``).
- :func:`load_image_folder`, :func:`load_video`: a plain folder of frames or a video file;
  K is given, or guessed from a horizontal field of view (and the note says so).
- :func:`static_spans`, :func:`check_motion`: frames where the camera does not move teach
  nothing (every depth explains a zero-motion pair), so find them before training.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from scdepth_mini import geometry

FRAME_SUFFIXES = (".jpg", ".jpeg", ".png")
DEFAULT_FOV_DEG = 60.0
# Mean absolute difference (0-255 grey levels) of consecutive frames downscaled to 64 px wide
# below which the pair counts as static. Downscaling averages sensor and codec noise down to
# ~0.1-0.3 levels; a rendered room pair moving at a path turning point still differs by ~1.
STATIC_THRESHOLD = 0.5
STATIC_WIDTH = 64


@dataclass(frozen=True, eq=False)
class VideoFrames:
    """Frames of one video with its intrinsics (no ground truth).

    images (N,H,W,3) uint8 RGB; K (3,3) float64 pixels; name: a short label (the scene
    folder or file stem); source: the path read; frame_indices: (N,) indices of the kept
    frames in the original video/folder order; intrinsics_note: how K was obtained.
    ``depths`` and ``T_w_c`` are None (SnippetDataset then yields no ground truth).
    """
    images: np.ndarray
    K: np.ndarray
    name: str
    source: str
    frame_indices: tuple[int, ...]
    intrinsics_note: str
    depths: None = None
    T_w_c: None = None

    def __len__(self) -> int:
        return len(self.images)


@dataclass(frozen=True)
class MotionReport:
    """What :func:`check_motion` found: num_frames; static_spans: (start, end) ranges, end
    exclusive, of frames that barely differ from their predecessor; fraction_static: share
    of the num_frames − 1 consecutive pairs that are static."""
    num_frames: int
    static_spans: tuple[tuple[int, int], ...]
    fraction_static: float


# --- intrinsics ----------------------------------------------------------------------------

def fov_intrinsics(height: int, width: int, fov_deg: float = DEFAULT_FOV_DEG) -> np.ndarray:
    """K (3,3) of a pinhole camera with horizontal field of view ``fov_deg`` and square pixels:
    fx = fy = (W/2)/tan(fov/2), cx = (W−1)/2, cy = (H−1)/2."""
    if not 0 < fov_deg < 180:
        raise ValueError(f"fov_deg: expected a field of view in (0, 180) degrees, got {fov_deg!r}")
    f = (width / 2) / math.tan(math.radians(fov_deg) / 2)
    return np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])


def check_intrinsics(K, name: str = "K") -> np.ndarray:
    """K as (3,3) float64 after checking it is a pinhole matrix (fx, fy > 0, last row 0 0 1)."""
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3) or not np.isfinite(K).all():
        raise ValueError(f"{name}: expected a finite (3,3) intrinsics matrix, got shape {K.shape}")
    if K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
        raise ValueError(f"{name}: expected [[fx,s,cx],[0,fy,cy],[0,0,1]] with fx, fy > 0, got {K.tolist()}")
    return K


def _intrinsics(shape, K, fov_deg) -> tuple[np.ndarray, str]:
    """(K, note) for frames of ``shape`` (H,W): the given K, or a field-of-view guess."""
    if K is not None and fov_deg is not None:
        raise ValueError("K, fov_deg: pass at most one of them (K is the calibration; fov_deg a guess)")
    if K is not None:
        return check_intrinsics(K), "K given by the caller"
    if fov_deg is None:
        return fov_intrinsics(*shape), (f"K from a {DEFAULT_FOV_DEG:g}° horizontal field-of-view guess; "
                                        "pass K= for real calibration")
    return fov_intrinsics(*shape, fov_deg), f"K from a {fov_deg:g}° horizontal field of view given by the caller"


def _resize(images: np.ndarray, K: np.ndarray, resize) -> tuple[np.ndarray, np.ndarray]:
    """Scale frames (N,H,W,3) to ``resize`` = (H', W') and K with the realised ratios (clean profile)."""
    if resize is None:
        return images, K
    if len(resize) != 2 or min(resize) < 8:
        raise ValueError(f"resize: expected (height, width) of at least 8 pixels, got {resize!r}")
    (h, w), (nh, nw) = images.shape[1:3], (int(resize[0]), int(resize[1]))
    interp = cv2.INTER_AREA if nh * nw < h * w else cv2.INTER_LINEAR
    images = np.stack([cv2.resize(img, (nw, nh), interpolation=interp) for img in images])
    K = geometry.scale_intrinsics(torch.from_numpy(K), nw / w, nh / h, "clean").numpy()
    return images, K


# --- loaders -----------------------------------------------------------------------------

def _read_frame(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"{path}: unreadable image (cv2.imread failed; corrupt or not an image)")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _stack(frames: list[np.ndarray], paths: list) -> np.ndarray:
    """Stack equally sized frames (N,H,W,3), naming the first frame whose size differs."""
    for img, path in zip(frames, paths):
        if img.shape != frames[0].shape:
            raise ValueError(f"{path}: frame size {img.shape[:2]} differs from the first frame's {frames[0].shape[:2]}")
    return np.stack(frames)


def _frame_paths(folder: Path, min_frames: int = 1) -> list[Path]:
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: frame folder not found")
    paths = sorted(p for p in folder.iterdir() if p.suffix.lower() in FRAME_SUFFIXES)
    if len(paths) < min_frames:
        raise ValueError(f"{folder}: expected at least {min_frames} frames (*.jpg / *.png), found {len(paths)}")
    return paths


def read_cam_txt(path: Path) -> np.ndarray:
    """K (3,3) from an SC-Depth ``cam.txt`` (9 whitespace-separated numbers, row major)."""
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing; the SC-Depth prepared format needs the 3×3 intrinsics there")
    try:
        values = [float(v) for v in path.read_text().split()]
    except ValueError as err:
        raise ValueError(f"{path}: expected 9 numbers (the 3×3 intrinsics), got text that is not a number ({err})")
    if len(values) != 9:
        raise ValueError(f"{path}: expected 9 numbers (the 3×3 intrinsics), got {len(values)}")
    return check_intrinsics(np.array(values).reshape(3, 3), name=str(path))


def _scene_names(root: Path, split: str) -> list[str]:
    if split not in ("train", "val"):
        raise ValueError(f"split: expected 'train' or 'val', got {split!r}")
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: prepared data folder not found")
    listing = root / f"{split}.txt"
    if not listing.is_file():
        raise FileNotFoundError(f"{listing}: missing; the SC-Depth prepared format lists the {split} scenes there")
    names = [line.strip() for line in listing.read_text().splitlines() if line.strip()]
    if not names:
        raise ValueError(f"{listing}: lists no scene folders")
    return names


def load_prepared_folder(root, split: str = "train", step: int = 1, resize=None) -> list[VideoFrames]:
    """Load the scenes of one split of an SC-Depth prepared folder.

    Layout: ``root/train.txt`` and ``root/val.txt`` list scene folder names one per line;
    ``root/<scene>/`` holds frames (*.jpg / *.png, in name order) and ``cam.txt`` (K, 3×3).
    Returns one :class:`VideoFrames` per listed scene (at least 3 frames each), every
    ``step``-th frame, resized to ``resize`` = (H, W) scene by scene when given (K follows).
    """
    _check_step(step)
    root = Path(root)
    videos = []
    for name in _scene_names(root, split):
        folder = root / name
        if not folder.is_dir():
            raise FileNotFoundError(f"{folder}: scene folder listed in {root / (split + '.txt')} not found")
        paths = _frame_paths(folder)
        if len(paths) < 3:
            raise ValueError(f"{folder}: a scene needs at least 3 frames for one snippet, found {len(paths)}")
        K = read_cam_txt(folder / "cam.txt")
        images, K = _resize(_stack([_read_frame(p) for p in paths[::step]], paths[::step]), K, resize)
        videos.append(VideoFrames(images, K, name, str(folder), tuple(range(0, len(paths), step)),
                                  f"K from {folder / 'cam.txt'}"))
    return videos


def _check_step(step) -> None:
    if not isinstance(step, int) or step < 1:
        raise ValueError(f"step: expected an int ≥ 1 (keep every step-th frame), got {step!r}")


def load_image_folder(folder, K=None, fov_deg: float | None = None, step: int = 1, resize=None) -> VideoFrames:
    """A folder of frames (*.jpg / *.png, in name order) as a video.

    Args: K (3,3) pixels at the files' resolution, or fov_deg (horizontal field of view),
        or neither (a 60° guess, stated in ``intrinsics_note``); step: keep every step-th
        frame; resize: optional (H, W) for the returned frames (K follows exactly).
    """
    _check_step(step)
    folder = Path(folder)
    paths = _frame_paths(folder)[::step]
    images = _stack([_read_frame(p) for p in paths], paths)
    K, note = _intrinsics(images.shape[1:3], K, fov_deg)
    images, K = _resize(images, K, resize)
    return VideoFrames(images, K, folder.name, str(folder), tuple(range(0, len(paths) * step, step)), note)


def _read_video(path: Path, step: int, max_frames: int | None) -> tuple[list[np.ndarray], list[int]]:
    cap = cv2.VideoCapture(str(path))
    frames, kept, i = [], [], 0
    try:
        while cap.isOpened() and (max_frames is None or len(frames) < max_frames):
            ok, bgr = cap.read()
            if not ok:
                break
            if i % step == 0:
                frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
                kept.append(i)
            i += 1
    finally:
        cap.release()
    return frames, kept


def load_video(path, K=None, fov_deg: float | None = None, step: int = 1, max_frames: int | None = None,
               resize=None) -> VideoFrames:
    """A video file (anything cv2.VideoCapture decodes) as frames (N,H,W,3) uint8 RGB.

    Args: K / fov_deg as in :func:`load_image_folder`; step: keep every step-th frame
        (a 30 fps clip with step=3 moves like KITTI's 10 fps); max_frames: stop after this
        many kept frames; resize: optional (H, W).
    """
    _check_step(step)
    if max_frames is not None and (not isinstance(max_frames, int) or max_frames < 1):
        raise ValueError(f"max_frames: expected an int ≥ 1 or None, got {max_frames!r}")
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: video file not found")
    frames, kept = _read_video(path, step, max_frames)
    if not frames:
        raise ValueError(f"{path}: no frames could be decoded (unreadable video or unsupported codec)")
    images = np.stack(frames)
    K, note = _intrinsics(images.shape[1:3], K, fov_deg)
    images, K = _resize(images, K, resize)
    return VideoFrames(images, K, path.stem, str(path), tuple(kept), note)


# --- motion checks -------------------------------------------------------------------------

def frame_differences(images: np.ndarray, width: int = STATIC_WIDTH) -> np.ndarray:
    """Mean abs difference (N−1,) in grey levels 0-255 between consecutive frames, each
    converted to grey and downscaled (area average) to ``width`` pixels wide first."""
    images = np.asarray(images)
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise ValueError(f"images: expected (N,H,W,3) uint8, got {images.shape} {images.dtype}")
    h, w = images.shape[1:3]
    size = (min(width, w), max(1, round(h * min(width, w) / w)))
    grey = np.stack([cv2.resize(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), size, interpolation=cv2.INTER_AREA)
                     for img in images]).astype(np.float32)
    return np.abs(np.diff(grey, axis=0)).mean(axis=(1, 2))


def static_spans(images: np.ndarray, threshold: float = STATIC_THRESHOLD) -> list[tuple[int, int]]:
    """Runs of frames that barely differ from their predecessor, as (start, end), end exclusive.

    Frame i (i ≥ 1) is static when ``frame_differences(images)[i-1] < threshold`` (grey
    levels; default 0.5, see ``STATIC_THRESHOLD``). Same convention as render_sequence's
    ``static_spans``: a camera that stops for frames 3..6 gives [(3, 7)].
    """
    static = np.concatenate([[0], frame_differences(images) < threshold, [0]]).astype(np.int8)
    edges = np.diff(static)  # edges[i] = +1: a run starts at frame i+1; -1: it ends before i+1
    return [(int(a) + 1, int(b) + 1) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))]


def check_motion(video, threshold: float = STATIC_THRESHOLD) -> MotionReport:
    """Report the static spans of ``video`` (anything with ``images`` (N,H,W,3) uint8).

    Raises ValueError when every consecutive pair is static: a camera that does not move
    gives no parallax, so no depth can be learned from the clip.
    """
    images = np.asarray(video.images)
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
    images, K = np.asarray(video.images), np.asarray(video.K)
    n, h, w = images.shape[:3]
    spans = static_spans(images, threshold) if n > 1 else []
    lines = [f"{getattr(video, 'name', 'video')}: {n} frames of {h}x{w} (H x W) from {getattr(video, 'source', '?')}",
             f"  K: fx={K[0, 0]:.1f} fy={K[1, 1]:.1f} cx={K[0, 2]:.1f} cy={K[1, 2]:.1f}"
             f" ({getattr(video, 'intrinsics_note', 'intrinsics given')})",
             f"  static spans (end exclusive): {spans if spans else 'none'}"]
    return "\n".join(lines)
