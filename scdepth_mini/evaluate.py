"""Evaluate a trained checkpoint on a held-out synthetic sequence (layer 3).

Depth errors with the paper protocol (median scaling per image, SC-Depth Table 1 style),
the scale consistency of those per-image scales over the video, and the depth consistency
of the paper's Table 5: for every adjacent pair, predicted depth + PoseNet's relative pose,
one point cloud registered onto the other (Open3D's evaluate_registration semantics).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from scdepth_mini.data import METRIC_DATASET, SCENES, images_to_tensor, render_for
from scdepth_mini.metrics import DepthErrorSum, ScaleConsistency, depth_consistency
from scdepth_mini.metrics.trajectory import inverse_poses
from scdepth_mini.inference import inference_rotations, predict_depths, predict_relative_poses
from scdepth_mini.train import gt_pose_unit, load_checkpoint

ERROR_NAMES = ("abs_rel", "sq_rel", "rmse", "rmse_log", "log10", "a1", "a2", "a3")


@dataclass(frozen=True)
class Evaluation:
    """errors: mean depth errors; scale_median / scale_std: the per-frame median-scaling
    ratios' median and std(ratio / median) (0 = perfectly scale-consistent depth);
    flat_abs_rel: the AbsRel a constant depth map scores under the same protocol (median
    scaling turns it into each frame's GT median) — a model that learned depth beats it."""
    scene: str               # the synthetic scene, or the folder of frames (evaluate_frames)
    frames: int
    seed: "int | None"       # the held-out sequence's seed (None for a folder)
    errors: dict
    scale_median: float
    scale_std: float
    consistency: dict
    flat_abs_rel: float = float("nan")

    @property
    def beats_flat(self) -> bool:
        """True when the depth errors are below those of a constant depth map."""
        return self.errors["abs_rel"] < self.flat_abs_rel

    def to_dict(self) -> dict:
        return {"scene": self.scene, "frames": self.frames, "seed": self.seed, **self.errors,
                "scale_median": self.scale_median, "scale_std": self.scale_std, **self.consistency,
                "flat_abs_rel": self.flat_abs_rel}


@torch.no_grad()
def video_consistency(pred: torch.Tensor, pose_net, images: torch.Tensor, K: torch.Tensor,
                      rel_threshold: float = 0.02, stride: int = 2, rotations=None, rel=None) -> dict:
    """Mean registration fitness / inlier RMSE / #correspondences over adjacent pairs.

    pred (N,1,H,W) predicted depth, images (N,3,H,W) in [0,1], K (3,3). Frame j = i+1 is
    mapped into frame i with PoseNet's T_i_j = PoseNet(img_j, img_i) (target j, source i;
    for a model trained on rectified pairs, ``rotations`` R_i_j (N,3,3) as in
    ``inference.predict_relative_poses``); the inlier threshold is ``rel_threshold`` × the pair's
    median predicted depth, so the figure does not depend on the network's arbitrary depth
    scale (the RMSE is reported relative to that median too). ``rel`` (N,4,4) T_{i−1}_i, in
    the depth's unit, replaces PoseNet's poses (then ``pose_net`` is not used).
    """
    K_np = K.double().numpy() if torch.is_tensor(K) else K
    if rel is None:
        rel = predict_relative_poses(pose_net, images, rotations, K_np, batch_size=8)
    fit, rmse, corr = [], [], []
    for i in range(len(pred) - 1):
        med = float(pred[i:i + 2].median())
        r = depth_consistency(pred[i, 0], pred[i + 1, 0], K, torch.from_numpy(rel[i + 1]), rel_threshold * med, stride)
        fit.append(r.fitness), rmse.append(r.inlier_rmse / med), corr.append(r.num_correspondences)
    n = max(len(fit), 1)
    return {"fitness": sum(fit) / n, "inlier_rmse_rel": sum(rmse) / n, "num_correspondences": sum(corr) / n}


def evaluate_checkpoint(path, scene: "str | None" = None, frames: int = 40, seed: int = 1000,
                        device: str = "cpu") -> Evaluation:
    """Render ``frames`` frames of ``scene`` (default: the training scene) with ``seed`` at the
    checkpoint's image size and evaluate its networks (see :func:`evaluate_networks`)."""
    depth_net, pose_net, cfg = load_checkpoint(path, device=device)
    return evaluate_networks(depth_net, pose_net, cfg, scene, frames, seed)


def evaluate_networks(depth_net, pose_net, cfg, scene: "str | None" = None, frames: int = 40,
                      seed: int = 1000) -> Evaluation:
    """Depth errors (paper protocol), scale consistency and Table 5 depth consistency of trained
    networks on a held-out rendered sequence at the training size ``cfg.height × cfg.width``
    (for a ``pose_source="gt"`` run, Table 5 uses the true poses: its PoseNet is untrained)."""
    if scene is None and getattr(cfg, "data", None) is not None:
        raise ValueError(f"scene: these networks were trained on data={cfg.data!r}, which holds no ground truth "
                         f"to evaluate on; name a synthetic scene ({', '.join(SCENES)}) to test them there")
    scene = scene or cfg.scene
    seq = render_for(cfg, frames, seed, scene)
    rel = None
    if getattr(cfg, "pose_source", "net") == "gt":  # PoseNet never trained: the poses the run warped with
        rel = np.concatenate([np.eye(4)[None], inverse_poses(seq.T_w_c[:-1]) @ seq.T_w_c[1:]])
        rel[:, :3, 3] /= gt_pose_unit(scene)
    return _evaluate(depth_net, pose_net, cfg, seq.images, [seq.depths], seq.K, METRIC_DATASET[scene], rel,
                     (scene, frames, seed))


def evaluate_frames(depth_net, pose_net, cfg, data, gt, dataset: str = "kitti", step: int = 1) -> Evaluation:
    """The same figures on your frames with ground truth: ``data`` a folder of frames (K from a
    cam.txt in it, else a 60° guess; Table 5 uses it), ``gt`` a folder holding NAME.npy, the
    depth in metres (0 = no measurement, any size), for every frame NAME.png / NAME.jpg kept
    with ``step``; ``dataset`` "kitti" or "nyu" sets the crop and depth cap. Frames are resized
    to the training size (and held, at that size); the errors are computed at the GT's size
    (``depth_errors``), the GT maps read GT_BATCH at a time, never all at once."""
    from pathlib import Path
    from scdepth_mini.data import load_frames
    if not Path(data).is_dir():
        raise ValueError(f"data: expected a folder of frames (their depth files are matched by name), got {data}")
    video = load_frames(data, step, (cfg.height, cfg.width), lazy=True)
    paths = [Path(gt) / f"{frame.stem}.npy" for frame in video.images.paths]
    for path in paths:
        if not path.is_file():
            raise FileNotFoundError(f"gt: {path} missing (one NAME.npy of depth in metres per frame NAME of {data})")
    return _evaluate(depth_net, pose_net, cfg, np.asarray(video.images), _gt_batches(paths), video.K, dataset, None,
                     (str(data), len(paths), None))


GT_BATCH = 64  # ground-truth maps read at a time by evaluate_frames (a KITTI map is 1.9 MB as float32)


def _gt_batches(paths):
    """The depth maps (n,H,W) float32 of ``paths``, GT_BATCH at a time; each must be 2-D and of the
    first one's shape."""
    shape = None
    for first in range(0, len(paths), GT_BATCH):
        batch = []
        for path in paths[first:first + GT_BATCH]:
            depth = np.load(path).astype(np.float32)
            shape = depth.shape if shape is None else shape
            if depth.shape != shape or depth.ndim != 2:
                raise ValueError(f"gt: {path} holds an array of shape {depth.shape}; expected (H, W) like the first, "
                                 f"{shape}")
            batch.append(depth)
        yield np.stack(batch)


def _evaluate(depth_net, pose_net, cfg, images_u8, gt_batches, K, dataset, rel, where) -> Evaluation:
    """Evaluation of the networks on frames (N,H,W,3) uint8 at the training size with GT depth
    in metres given as consecutive batches (n,Hg,Wg) that cover the N frames, and K (3,3);
    ``where`` = (scene or folder, frames, seed or None)."""
    images = images_to_tensor(images_u8)
    pred = predict_depths(depth_net, images)
    errors, flat_errors, done = DepthErrorSum(dataset, "paper"), DepthErrorSum(dataset, "paper"), 0
    for gt in gt_batches:
        p, done = pred[done:done + len(gt)], done + len(gt)
        errors.add(gt, p)
        flat_errors.add(gt, torch.ones_like(p))
    if done != len(pred):
        raise ValueError(f"gt: depth maps for {done} frames, expected {len(pred)}")
    err, flat = errors.result(), flat_errors.result()
    sc = ScaleConsistency.of(err.scale)
    rotations = inference_rotations(cfg, images_u8, K)
    consistency = video_consistency(pred, pose_net, images, torch.from_numpy(K), rotations=rotations, rel=rel)
    return Evaluation(*where, {k: float(getattr(err, k)) for k in ERROR_NAMES},
                      float(sc.median), float(sc.std_normalised), consistency, float(flat.abs_rel))
