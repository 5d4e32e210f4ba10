"""Training data from a path: what ``TrainConfig(data=...)`` and ``scdepth-mini train --data`` read.

:func:`load_training_data` takes one path and decides what it is:

- a folder holding ``train.txt``: an SC-Depth prepared folder (:func:`load_prepared_folder`);
  its ``val.txt`` scenes, when listed, become the validation videos;
- any other folder: a plain folder of frames (:func:`load_image_folder`), with K from a
  ``cam.txt`` inside it when there is one, else from a field of view;
- a file: a video (:func:`load_video`).

Every video is thinned to every ``step``-th frame, resized to the training size (K follows
exactly) and cut into its moving runs (:func:`moving_runs`): a static pair gives every depth
the same photometric error, so snippets must not straddle a stop. Frames from image files
stay on disk (:class:`~scdepth_mini.data.folders.FrameFiles`) and are read when a snippet
needs them, so a data set larger than memory trains; a video file is decoded into memory.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from .folders import (STATIC_THRESHOLD, VideoFrames, load_image_folder, load_prepared_folder, load_video,
                      read_cam_txt, static_spans)
from .snippets import SnippetDataset
from .synthetic import render_sequence


@dataclass(frozen=True, eq=False)
class TrainingData:
    """What :func:`load_training_data` read. train, val: tuples of :class:`VideoFrames`, all at
    one (H, W), each a moving run of at least ``min_frames`` frames (val may be empty: only
    prepared folders have a validation split); kind: "prepared" | "folder" | "video";
    note: a few lines on what was read (frames kept, how K was obtained, stops dropped)."""
    train: tuple
    val: tuple
    kind: str
    note: str


def moving_runs(video: VideoFrames, threshold: float = STATIC_THRESHOLD, min_frames: int = 3) -> list[VideoFrames]:
    """The stretches of ``video`` between its static spans (:func:`static_spans`) that hold at
    least ``min_frames`` frames, as VideoFrames named ``name[a:b]`` (frames a … b−1); the whole
    video, unchanged, when it never stops; [] when no stretch is long enough."""
    n = len(video.images)
    spans = static_spans(video.images, threshold) if n > 1 else []
    if not spans:
        return [video] if n >= min_frames else []
    cuts = [0] + [x for span in spans for x in span] + [n]
    return [VideoFrames(video.images[a:b], video.K, f"{video.name}[{a}:{b}]", video.source, video.frame_indices[a:b],
                        video.intrinsics_note)
            for a, b in zip(cuts[::2], cuts[1::2]) if b - a >= min_frames]


def load_frames(path, step: int = 1, resize=None, fov_deg: "float | None" = None, lazy: bool = False) -> VideoFrames:
    """One video from a path: a folder of frames (K from a ``cam.txt`` inside it when there is
    one, else from ``fov_deg``, else a stated 60° guess; ``lazy``: frames read on access,
    :class:`~scdepth_mini.data.folders.FrameFiles`) or a video file; every ``step``-th frame,
    resized to ``resize`` (H, W) with K following."""
    path = Path(path)
    if path.is_dir():
        cam = path / "cam.txt"
        if not cam.is_file():
            return load_image_folder(path, fov_deg=fov_deg, step=step, resize=resize, lazy=lazy)
        if fov_deg is not None:
            raise ValueError(f"data_fov: {cam} gives the folder's K; a field of view is only for frames without "
                             f"calibration, got {fov_deg!r}")
        video = load_image_folder(path, K=read_cam_txt(cam), step=step, resize=resize, lazy=lazy)
        return replace(video, intrinsics_note=f"K from {cam}")
    if path.is_file():
        return load_video(path, fov_deg=fov_deg, step=step, resize=resize)
    raise FileNotFoundError(f"data: {path} not found (expected a folder of frames or a video file)")


def _read(path: Path, step: int, fov_deg, size) -> "tuple[str, list, list]":
    """(kind, train videos, val videos) at ``size``, every ``step``-th frame, before the cut."""
    if path.is_dir() and (path / "train.txt").is_file():
        if fov_deg is not None:
            raise ValueError(f"data_fov: {path} is a prepared folder whose scenes carry their K in cam.txt; "
                             f"a field of view is only for frames without calibration, got {fov_deg!r}")
        val = load_prepared_folder(path, "val", step, size, lazy=True) if (path / "val.txt").is_file() else []
        return "prepared", load_prepared_folder(path, "train", step, size, lazy=True), val
    if not path.exists():
        raise FileNotFoundError(f"data: {path} not found (expected a prepared folder with train.txt, a folder of "
                                f"frames or a video file)")
    return ("folder" if path.is_dir() else "video"), [load_frames(path, step, size, fov_deg, lazy=True)], []


def check_data_options(step, fov_deg) -> None:
    """The frame step (an int ≥ 1) and field of view (degrees in (0, 180), or None) of ``data``."""
    if isinstance(step, bool) or not isinstance(step, int) or step < 1:
        raise ValueError(f"data_step: expected an int ≥ 1 (keep every step-th frame), got {step!r}")
    if fov_deg is not None and (isinstance(fov_deg, bool) or not isinstance(fov_deg, (int, float))
                                or not math.isfinite(fov_deg) or not 0 < fov_deg < 180):
        raise ValueError(f"data_fov: expected a horizontal field of view in degrees in (0, 180) or None, "
                         f"got {fov_deg!r}")


def _check(size, step, fov_deg, min_frames) -> None:
    if not (isinstance(size, (tuple, list)) and len(size) == 2 and all(isinstance(s, int) and s > 0 for s in size)):
        raise ValueError(f"size: expected (H, W) positive ints, got {size!r}")
    check_data_options(step, fov_deg)
    if not isinstance(min_frames, int) or min_frames < 3:
        raise ValueError(f"min_frames: expected an int ≥ 3 (one snippet), got {min_frames!r}")


def load_training_data(path, size, step: int = 1, fov_deg: "float | None" = None, min_frames: int = 3,
                       threshold: float = STATIC_THRESHOLD) -> TrainingData:
    """Read ``path`` (a prepared folder, a folder of frames or a video file) for training at
    ``size`` (H, W): every ``step``-th frame, K from the data (cam.txt) or from ``fov_deg``
    (horizontal, degrees; a 60° guess when neither, stated in ``note``), cut into moving runs
    of at least ``min_frames`` frames (2·offset + 1 for sources at t ± offset).

    Raises FileNotFoundError / ValueError naming the file for a missing path, a missing or
    malformed cam.txt, an unreadable frame, and when no moving run is left (a clip that never
    moves teaches no depth)."""
    _check(size, step, fov_deg, min_frames)
    path = Path(path)
    kind, train, val = _read(path, step, fov_deg, tuple(size))
    runs = [run for video in train for run in moving_runs(video, threshold, min_frames)]
    if not runs:
        frames = ", ".join(f"{v.name}: {len(v.images)}" for v in train)
        raise ValueError(f"data: {path} has no moving stretch of at least {min_frames} frames (frames kept with "
                         f"step {step}: {frames}); the camera must move for depth to be learned")
    val_runs = [run for video in val for run in moving_runs(video, threshold, min_frames)]
    kept = sum(len(r.images) for r in runs)
    lines = [f"{path} ({kind}): {len(train)} video(s), {sum(len(v.images) for v in train)} frames at "
             f"{size[0]}x{size[1]} (every {step}), {kept} in {len(runs)} moving run(s) of ≥ {min_frames} frames",
             "  K: from each scene's cam.txt" if kind == "prepared" else f"  {train[0].intrinsics_note}",
             f"  validation: {len(val_runs)} run(s) from val.txt" if val_runs else "  validation: none (no val.txt)"]
    return TrainingData(tuple(runs), tuple(val_runs), kind, "\n".join(lines))


def training_datasets(cfg, report=None) -> "tuple[SnippetDataset, object]":
    """The training snippets of a ``TrainConfig`` and what its validation runs on. Synthetic
    (``cfg.data`` None): layouts ``seed … seed + train_sequences − 1`` and the held-out
    sequence (seed + 1000, a layout never trained on). ``cfg.data``: its moving runs
    (:func:`load_training_data`; ``report``, e.g. print, is given its note) and the snippets
    of its val.txt scenes (not augmented; None when there are none)."""
    def snippets(videos, augmented):
        return SnippetDataset(list(videos), cfg.offset, augmented, cfg.loss.profile, cfg.seed, cfg.rectify)
    h, w = cfg.height, cfg.width
    if cfg.data is not None:
        found = load_training_data(cfg.data, (h, w), cfg.data_step, cfg.data_fov, 2 * cfg.offset + 1)
        if report is not None:
            report(found.note)
        return snippets(found.train, cfg.augment), (snippets(found.val, False) if found.val else None)
    n = cfg.train_frames // cfg.train_sequences
    videos = [render_for(cfg, n, cfg.seed + v) for v in range(cfg.train_sequences)]
    return snippets(videos, cfg.augment), render_for(cfg, cfg.val_frames, cfg.seed + 1000)


def render_for(cfg, frames: int, seed: int, scene: "str | None" = None, **options):
    """``frames`` frames of layout ``seed`` rendered as a ``TrainConfig`` renders its data: at
    ``cfg.height`` x ``cfg.width``, with ``cfg.num_moving`` moving objects and ``cfg.antialias``
    pixels (point-sampled when ``cfg`` has no such field); ``scene`` defaults to ``cfg.scene``,
    ``options`` go to ``render_sequence``."""
    return render_sequence(scene or cfg.scene, frames, cfg.height, cfg.width, seed=seed, num_moving=cfg.num_moving,
                           antialias=getattr(cfg, "antialias", False), **options)
