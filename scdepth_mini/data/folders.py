"""Your own videos as training data: SC-Depth prepared folders, image folders, video files.

Every loader returns a :class:`VideoFrames` (images (N,H,W,3) uint8 RGB and K (3,3)
float64 pixels, pixel centres at integers), which :class:`~scdepth_mini.data.snippets.SnippetDataset`
accepts as it accepts a rendered :class:`~scdepth_mini.data.synthetic.Sequence`.

- :func:`load_prepared_folder`: the format of the authors' prepared data sets
  (``root/<scene>/*.jpg|png`` + ``root/<scene>/cam.txt``, ``root/train.txt``, ``root/val.txt``).
- :func:`load_image_folder`, :func:`load_video`: a plain folder of frames or a video file;
  K is given, or guessed from a horizontal field of view (and the note says so).
- :class:`FrameFiles` (``lazy=True``): frames read from their files when indexed, for data
  sets larger than memory.
- The motion checks (:func:`static_spans`, :func:`check_motion`, …) live in
  :mod:`~scdepth_mini.data.motion` and are re-exported here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from scdepth_mini import geometry

from .motion import (STATIC_THRESHOLD, STATIC_WIDTH, MotionReport, check_motion, describe,  # noqa: F401 (re-exported)
                     frame_differences, static_spans)

FRAME_SUFFIXES = (".jpg", ".jpeg", ".png")
DEFAULT_FOV_DEG = 60.0


@dataclass(frozen=True, eq=False)
class VideoFrames:
    """Frames of one video with its intrinsics (no ground truth).

    images (N,H,W,3) uint8 RGB (an array, or a :class:`FrameFiles` read on access); K (3,3)
    float64 pixels; name: a short label (the scene folder or file stem); source: the path
    read; frame_indices: (N,) indices of the kept frames in the original video/folder order;
    intrinsics_note: how K was obtained.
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


def _check_resize(resize) -> tuple[int, int]:
    if len(resize) != 2 or min(resize) < 8:
        raise ValueError(f"resize: expected (height, width) of at least 8 pixels, got {resize!r}")
    return int(resize[0]), int(resize[1])


def _resize_frame(img: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """One frame (H,W,3) to ``size`` = (H', W'): area average when shrinking, bilinear otherwise."""
    (h, w), (nh, nw) = img.shape[:2], size
    return cv2.resize(img, (nw, nh), interpolation=cv2.INTER_AREA if nh * nw < h * w else cv2.INTER_LINEAR)


def _scaled_K(K: np.ndarray, src: tuple, dst: tuple) -> np.ndarray:
    """K of frames (H,W) = ``src`` resized to ``dst``, with the realised ratios (clean profile)."""
    return geometry.scale_intrinsics(torch.from_numpy(K), dst[1] / src[1], dst[0] / src[0], "clean").numpy()


def _resize(images: np.ndarray, K: np.ndarray, resize) -> tuple[np.ndarray, np.ndarray]:
    """Scale frames (N,H,W,3) to ``resize`` = (H', W') and K with the realised ratios (clean profile)."""
    if resize is None:
        return images, K
    size = _check_resize(resize)
    return np.stack([_resize_frame(img, size) for img in images]), _scaled_K(K, images.shape[1:3], size)


class FrameFiles:
    """Frames read from image files when indexed, never all held in memory (for data sets
    larger than RAM): ``files[i]`` is frame i, (H,W,3) uint8 RGB, resized to ``size`` (H, W)
    when given; ``files[a:b:k]`` is another FrameFiles; ``len``, ``shape`` (N,H,W,3) and
    ``dtype`` as an array's; ``np.asarray(files)`` reads them all. A frame whose size differs
    from the first one's is an error naming its file when it is read."""

    dtype = np.dtype(np.uint8)

    def __init__(self, paths, size=None, _first_shape=None):
        self.paths = tuple(Path(p) for p in paths)
        if not self.paths:
            raise ValueError("paths: expected at least one frame file, got none")
        self.size = None if size is None else _check_resize(size)
        self.first_shape = _first_shape or _read_frame(self.paths[0]).shape  # the files' own (H, W, 3)

    def __len__(self) -> int:
        return len(self.paths)

    @property
    def shape(self) -> tuple[int, int, int, int]:
        return (len(self), *(self.size or self.first_shape[:2]), 3)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return FrameFiles(self.paths[i], self.size, self.first_shape)
        img = _read_frame(self.paths[i])
        if img.shape != self.first_shape:
            raise ValueError(f"{self.paths[i]}: frame size {img.shape[:2]} differs from the first frame's "
                             f"{self.first_shape[:2]}")
        return img if self.size is None else _resize_frame(img, self.size)

    def __array__(self, dtype=None, copy=None):
        images = np.stack([self[i] for i in range(len(self))])
        return images if dtype is None else images.astype(dtype)


def _frames(paths: list, K: np.ndarray, resize, lazy: bool) -> tuple:
    """(images, K) of the frame files ``paths``: an array, or a FrameFiles when ``lazy``."""
    if not lazy:
        return _resize(_stack([_read_frame(p) for p in paths], paths), K, resize)
    files = FrameFiles(paths, resize)
    return files, (K if resize is None else _scaled_K(K, files.first_shape[:2], files.size))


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


def load_prepared_folder(root, split: str = "train", step: int = 1, resize=None,
                         lazy: bool = False) -> list[VideoFrames]:
    """Load the scenes of one split of an SC-Depth prepared folder.

    Layout: ``root/train.txt`` and ``root/val.txt`` list scene folder names one per line;
    ``root/<scene>/`` holds frames (*.jpg / *.png, in name order) and ``cam.txt`` (K, 3×3).
    Returns one :class:`VideoFrames` per listed scene (at least 3 frames each), every
    ``step``-th frame, resized to ``resize`` = (H, W) scene by scene when given (K follows);
    ``lazy``: the images are :class:`FrameFiles`, read from disk when a frame is indexed.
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
        images, K = _frames(paths[::step], K, resize, lazy)
        videos.append(VideoFrames(images, K, name, str(folder), tuple(range(0, len(paths), step)),
                                  f"K from {folder / 'cam.txt'}"))
    return videos


def _check_step(step) -> None:
    if not isinstance(step, int) or step < 1:
        raise ValueError(f"step: expected an int ≥ 1 (keep every step-th frame), got {step!r}")


def load_image_folder(folder, K=None, fov_deg: float | None = None, step: int = 1, resize=None,
                      lazy: bool = False) -> VideoFrames:
    """A folder of frames (*.jpg / *.png, in name order) as a video.

    Args: K (3,3) pixels at the files' resolution, or fov_deg (horizontal field of view),
        or neither (a 60° guess, stated in ``intrinsics_note``); step: keep every step-th
        frame; resize: optional (H, W) for the returned frames (K follows exactly); lazy:
        images as :class:`FrameFiles`, read from disk when a frame is indexed.
    """
    _check_step(step)
    folder = Path(folder)
    paths = _frame_paths(folder)[::step]
    first = FrameFiles(paths[:1]).first_shape
    K, note = _intrinsics(first[:2], K, fov_deg)
    images, K = _frames(paths, K, resize, lazy)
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
