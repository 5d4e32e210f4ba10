"""SC-Depth's networks feeding the SLAM: a rendered video → depth source × pose prior → run.

``run_scene(scene, depth="gt"|"model"|"none", init="motion"|"posenet")`` renders a held-out
sequence, gets depth from GT or a checkpoint's DepthNet (run at its training size, upsampled
bilinearly to the SLAM's image size), optionally PoseNet's relative poses as the motion
prior, and runs :func:`scdepth_mini.slam.run_slam` (or the monocular baseline for
``depth="none"``). ``slam/`` itself never sees a network: this module is the bridge.

Poses are camera-to-world ``T_w_c`` (N,4,4); PoseNet(tgt=frame i, src=frame i−1) returns
T_{i−1}_i, the "pose_guess" the tracker takes. Network depth has the network's own scale;
with GT depth and a PoseNet prior the PoseNet translation is rescaled by the median ratio of
GT to predicted depth on frame 0 (stated in the run's ``notes``).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import torch
import torch.nn.functional as F

from scdepth_mini.data import DEFAULT_SIZES, render_sequence
from scdepth_mini.data.tensors import images_to_tensor
from scdepth_mini.geometry import scale_intrinsics
from scdepth_mini.inference import inference_rotations, predict_depths, predict_relative_poses
from scdepth_mini.metrics.trajectory import apply_alignment, ate, umeyama_alignment
from scdepth_mini.slam import run_mono_vo, run_slam
from scdepth_mini.slam.tracking import TrackerConfig
from scdepth_mini.train import load_checkpoint

DEPTH_SOURCES = ("gt", "model", "none")
INITS = ("motion", "posenet")
# Network depth is upsampled from the network's size and smooth across occlusion boundaries,
# where ORB corners concentrate: keypoints whose 3×3 depth neighbourhood spans more than 5 %
# get no depth (2-dof edges). bench_slam measures the tracker with and without it.
MODEL_DEPTH_EDGE_RATIO = 1.05
# Network depth also gets the windowed local BA at every keyframe (ORB-SLAM2 always runs it):
# a point made from one frame's predicted depth is refined by every keyframe that sees it.
# Ground-truth depth does without: its points are already right and the BA's weak depth row
# (the virtual baseline) lets them drift a little (bench_slam measures both ways).
MODEL_LOCAL_BA = True


def tracker_config(depth: str, **overrides) -> TrackerConfig:
    """The tracker's settings for a depth source: TrackerConfig's defaults (ORB-SLAM2's), plus
    ``depth_edge_ratio = MODEL_DEPTH_EDGE_RATIO`` and ``local_ba = MODEL_LOCAL_BA`` for network
    depth; ``overrides`` win."""
    if depth not in DEPTH_SOURCES:
        raise ValueError(f"depth: expected one of {DEPTH_SOURCES}, got {depth!r}")
    model = {"depth_edge_ratio": MODEL_DEPTH_EDGE_RATIO, "local_ba": MODEL_LOCAL_BA} if depth == "model" else {}
    return replace(TrackerConfig(), **{**model, **overrides})


@dataclass(frozen=True)
class NetworkVideo:
    """depths (N,H,W) at the video's size; rel_poses (N,4,4), entry i = T_{i−1}_i (entry 0 = I);
    T_w_c (N,4,4) chained PoseNet trajectory (frame 0 = world)."""
    depths: np.ndarray
    rel_poses: np.ndarray
    T_w_c: np.ndarray


@torch.no_grad()
def network_video(depth_net, pose_net, images: np.ndarray, net_size: "tuple[int, int]",
                  batch_size: int = 16, rotations=None, K=None) -> NetworkVideo:
    """Run DepthNet on every frame and PoseNet on consecutive pairs of (N,H,W,3) uint8 images
    (``batch_size`` pairs per call); the networks see the frames resized to ``net_size`` (H, W).

    rotations: None, or for a model trained with weak rectification the pairs' R_{i−1}_i
    (N,3,3) at the images' size (``inference.inference_rotations(cfg, images, K)``), with K (3,3)
    of ``images``. See ``inference.predict_relative_poses``.
    """
    x = images_to_tensor(images)
    h, w = x.shape[-2:]
    small = F.interpolate(x, size=net_size, mode="bilinear", align_corners=False)
    depth = predict_depths(depth_net, small)
    depth = F.interpolate(depth, size=(h, w), mode="bilinear", align_corners=False)[:, 0].double().numpy()
    K_small = None
    if rotations is not None:
        if K is None:
            raise ValueError("K: network_video(rotations=...) needs the (3,3) intrinsics of images")
        K_small = scale_intrinsics(torch.as_tensor(np.asarray(K, np.float64)), net_size[1] / w, net_size[0] / h).numpy()
    rel = predict_relative_poses(pose_net, small, rotations, K_small, batch_size)
    return NetworkVideo(depth, rel, chain(rel))


def chain(rel_poses: np.ndarray) -> np.ndarray:
    """T_w_c (N,4,4) from relative poses T_{i−1}_i (entry 0 ignored): T_w_i = T_w_{i−1} T_{i−1}_i."""
    out = np.tile(np.eye(4), (len(rel_poses), 1, 1))
    for i in range(1, len(rel_poses)):
        out[i] = out[i - 1] @ rel_poses[i]
    return out


@dataclass(frozen=True)
class SceneRun:
    """One run: the rendered sequence, what fed the tracker, its result and metrics."""
    scene: str
    depth: str
    init: str
    seq: object
    result: object
    metrics: dict
    posenet_T_w_c: "np.ndarray | None" = None
    depths: "np.ndarray | None" = None
    notes: tuple = field(default_factory=tuple)
    config: "TrackerConfig | None" = None  # the tracker's settings (None: the monocular baseline)


def trajectory_metrics(gt: np.ndarray, est: np.ndarray) -> dict:
    """ATE (se3, sim3; metres and % of the GT path) over the tracked (finite) frames."""
    ok = np.isfinite(est).all(axis=(1, 2))
    out = {"tracked_fraction": float(ok.mean())}
    if ok.sum() < 3:
        return out
    path = float(np.linalg.norm(np.diff(gt[ok][:, :3, 3], axis=0), axis=1).sum())
    out["path_m"] = path
    for align in ("se3", "sim3"):
        e = ate(gt[ok], est[ok], align)
        out[f"ate_{align}_m"], out[f"ate_{align}_pct"] = e, 100 * e / path if path > 0 else float("nan")
    return out


def run_scene(scene: str = "corridor", depth: str = "gt", init: str = "motion", *, frames: int = 300,
              seed: int = 1000, size: "tuple[int, int] | None" = None, checkpoint=None,
              n_features: int = 2000, config: "TrackerConfig | None" = None, progress: bool = False,
              seq=None) -> SceneRun:
    """Render ``scene`` and track it; see the module docstring. ``checkpoint``: a path (default
    the shipped ``<scene>_full``) used for depth="model" and/or init="posenet"; ``seq``: an
    already rendered Sequence of ``scene`` to use instead of rendering (frames/seed/size unused);
    ``config``: the tracker's settings, default :func:`tracker_config` ``(depth)``."""
    if depth not in DEPTH_SOURCES:
        raise ValueError(f"depth: expected one of {DEPTH_SOURCES}, got {depth!r}")
    config = config if config is not None else tracker_config(depth)
    if init not in INITS:
        raise ValueError(f"init: expected one of {INITS}, got {init!r}")
    h, w = size or DEFAULT_SIZES[scene]
    seq = seq if seq is not None else render_sequence(scene, frames, h, w, seed=seed, progress=progress)
    gt = np.linalg.inv(seq.T_w_c[0]) @ seq.T_w_c  # frame 0 = world, as the tracker's
    net = _networks_for(scene, seq, checkpoint) if depth == "model" or init == "posenet" else None
    depths = {"gt": seq.depths, "model": net.depths if net else None, "none": None}[depth]
    guesses, notes = (net.rel_poses.copy() if init == "posenet" else None), []
    if init == "posenet" and depth == "gt":
        s = _gt_over_pred(seq.depths[0], net.depths[0])
        guesses[:, :3, 3] *= s
        notes.append(f"PoseNet translations scaled by {s:.4g} (median GT/predicted depth, frame 0)")
    run = _track(scene, seq, depth, init, net, depths, guesses, notes, n_features=n_features, config=config,
                 progress=progress)
    return replace(run, metrics=trajectory_metrics(gt, run.result.T_w_c))


def run_frames(video, checkpoint, depth: str = "model", init: str = "posenet", *, n_features: int = 2000,
               config: "TrackerConfig | None" = None, progress: bool = False) -> SceneRun:
    """Track your own frames, e.g. a :class:`~scdepth_mini.data.VideoFrames` (``images``
    (N,H,W,3) uint8, ``K`` (3,3) at their size, ``name``): depth="model" is the paper's
    pseudo-RGBD SLAM on a self-captured video (the checkpoint's DepthNet depth, PoseNet's
    relative pose as the prior for init="posenet"), depth="none" the monocular baseline.
    Without ground truth the metrics hold the tracked fraction only; the trajectory has the
    network's (or the first pair's) scale."""
    if depth not in ("model", "none"):
        raise ValueError(f"depth: expected 'model' or 'none' for frames without ground truth, got {depth!r}")
    if init not in INITS:
        raise ValueError(f"init: expected one of {INITS}, got {init!r}")
    images, K = np.asarray(video.images), np.asarray(video.K, dtype=np.float64)
    net = _networks(checkpoint, images, K) if depth == "model" or init == "posenet" else None
    return _track(getattr(video, "name", "frames"), video, depth, init, net, net.depths if net else None,
                  net.rel_poses.copy() if init == "posenet" else None,
                  ["no ground truth: the trajectory is in the depth network's unit"],
                  n_features=n_features, config=config if config is not None else tracker_config("model"),
                  progress=progress)


def _track(name: str, seq, depth: str, init: str, net, depths, guesses, notes: list, *, n_features: int,
           config: TrackerConfig, progress: bool) -> SceneRun:
    """Track ``seq``'s frames (``images`` (N,H,W,3) uint8, ``K`` (3,3)): the monocular baseline
    for depth "none", else run_slam with ``depths`` (N,H,W) and the ``guesses`` T_{i−1}_i (or
    None: the motion model). Metrics: the tracked fraction (run_scene adds the ATE)."""
    images, K = np.asarray(seq.images), np.asarray(seq.K, dtype=np.float64)
    if depth == "none":
        result = run_mono_vo(images, K, n_features=n_features, progress=progress)
        depths, config, notes = None, None, ["monocular baseline: scale 1 from the first pair"]
    else:
        result = run_slam(images, depths, K, guesses, n_features=n_features, config=config, progress=progress)
    tracked = float(np.isfinite(result.T_w_c).all(axis=(1, 2)).mean())
    return SceneRun(name, depth, init, seq, result, {"tracked_fraction": tracked}, net.T_w_c if net else None,
                    depths, tuple(notes), config)


def _networks_for(scene: str, seq, checkpoint) -> NetworkVideo:
    from scdepth_mini.demo_model import shipped_checkpoint
    return _networks(checkpoint or shipped_checkpoint(scene), seq.images, seq.K)


def _networks(checkpoint, images: np.ndarray, K: np.ndarray) -> NetworkVideo:
    """The checkpoint's depth and PoseNet poses of ``images`` (N,H,W,3) uint8 with K (3,3)."""
    depth_net, pose_net, cfg = load_checkpoint(checkpoint)
    return network_video(depth_net, pose_net, images, (cfg.height, cfg.width),
                         rotations=inference_rotations(cfg, images, K), K=K)


def _gt_over_pred(gt: np.ndarray, pred: np.ndarray) -> float:
    valid = gt > 0
    return float(np.median(gt[valid]) / np.median(pred[valid]))


def write_run(run: SceneRun, out_dir) -> dict:
    """Write a run to ``out_dir``: est/gt trajectories in TUM and KITTI formats (estimate: the
    tracked frames only; TUM timestamps = frame numbers; no gt files for frames without it), metrics.json, frames.json,
    map_points.npy, keyframes.json, trajectory.png (top view) and tracking.png (tracked
    keypoints per frame, the paper's Fig. 9 in miniature). Returns {name: path}."""
    import dataclasses
    import json
    from pathlib import Path

    from scdepth_mini.metrics.trajectory_io import write_trajectory
    from scdepth_mini.viz.plots import save_figure, trajectory_top_view, tracked_keypoints

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res, T_w_c = run.result, getattr(run.seq, "T_w_c", None)  # frames of your own have no ground truth
    gt = None if T_w_c is None else np.linalg.inv(T_w_c[0]) @ T_w_c
    ok = np.flatnonzero(np.isfinite(res.T_w_c).all(axis=(1, 2)))
    paths = {n: out / n for n in ("est_tum.txt", "est_kitti.txt", "gt_tum.txt", "gt_kitti.txt", "metrics.json",
                                  "frames.json", "map_points.npy", "keyframes.json", "trajectory.png", "tracking.png")}
    if len(ok):
        write_trajectory(paths["est_tum.txt"], res.T_w_c[ok], "tum", timestamps=ok.astype(float))
        write_trajectory(paths["est_kitti.txt"], res.T_w_c[ok], "kitti")
    if gt is not None:
        write_trajectory(paths["gt_tum.txt"], gt, "tum")
        write_trajectory(paths["gt_kitti.txt"], gt, "kitti")
    frames, n = _frame_rows(res), len(res.T_w_c)
    meta = dict(scene=run.scene, depth=run.depth, init=run.init, frames=n, tracked_frames=ok.tolist()
                if len(ok) < n else "all", notes=list(run.notes), **run.metrics)
    if run.config is not None:
        meta["tracker"] = dataclasses.asdict(run.config)
    paths["metrics.json"].write_text(json.dumps(meta, indent=1))
    paths["frames.json"].write_text(json.dumps(frames))
    np.save(paths["map_points.npy"], getattr(res, "map_points", np.zeros((0, 3))))
    paths["keyframes.json"].write_text(json.dumps([int(k) for k in getattr(res, "keyframes", ())]))
    save_figure(trajectory_top_view(gt, _for_plot(run, gt, res.T_w_c, ok), labels=("GT", _label(run, gt is not None))),
                paths["trajectory.png"])
    save_figure(tracked_keypoints(frames), paths["tracking.png"])
    return {k: v for k, v in paths.items() if v.exists()}


def _label(run: SceneRun, aligned: bool = True) -> str:
    name = "monocular VO" if run.depth == "none" else f"{run.depth} depth, {run.init} prior"
    return name if run.depth == "gt" or not aligned else name + " (Sim(3)-aligned)"


def _for_plot(run: SceneRun, gt: np.ndarray, est: np.ndarray, ok: np.ndarray) -> "np.ndarray | None":
    """The tracked poses to draw: as they are with GT depth (metres, frame 0 = world); with
    network or no depth their scale is arbitrary, so they are Sim(3)-aligned onto GT first."""
    if len(ok) < 3 or gt is None:
        return est[ok] if len(ok) else None
    if run.depth == "gt":
        return est[ok]
    R, t, s = umeyama_alignment(est[ok, :3, 3], gt[ok, :3, 3], with_scale=True)
    return apply_alignment(est[ok], R, t, s)


def _frame_rows(res) -> list:
    """Per-frame dicts for frames.json (both SlamResult and MonoVOResult)."""
    if hasattr(res, "frames"):
        return res.frames()
    return [dict(frame=i, state=s, tracked=int(res.tracked[i]), inliers=int(res.inliers[i]),
                 keyframe=False, seconds=float(res.seconds[i])) for i, s in enumerate(res.state)]
