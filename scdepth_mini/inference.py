"""Inference with trained networks (layer 2): full-size depth maps, a video's relative poses.

Both run the networks in eval mode on [0,1] images, normalised as in training, batch by
batch, and restore the networks' previous mode. ``predict_relative_poses`` also serves
models trained on weakly rectified pairs (``TrainConfig.rectify``): it derotates each source
with a given rotation and puts the rotation back. No training code is needed to use them.
"""
from __future__ import annotations

import numpy as np
import torch

from scdepth_mini.data import normalize
from scdepth_mini.data.rectify import derotate, video_rotations
from scdepth_mini.geometry import pose_vec_to_mat
from scdepth_mini.models import DepthNet, PoseNet


@torch.no_grad()
def predict_depths(depth_net: DepthNet, images: torch.Tensor, batch_size: int = 8) -> torch.Tensor:
    """Full-size depth (N,1,H,W) for [0,1] images (N,3,H,W); the network sees the release's
    normalised colours. Runs in eval mode and restores the previous mode."""
    was_training, device = depth_net.training, next(depth_net.parameters()).device
    depth_net.eval()
    out = []
    for i in range(0, len(images), batch_size):
        d = depth_net(normalize(images[i:i + batch_size].to(device)))
        out.append((d[0] if isinstance(d, list) else d).cpu())
    depth_net.train(was_training)
    return torch.cat(out)


@torch.no_grad()
def predict_relative_poses(pose_net: PoseNet, images: torch.Tensor, rotations=None, K=None,
                           batch_size: int = 16) -> np.ndarray:
    """T_{i−1}_i (N,4,4) float64 (entry 0 = I) of [0,1] images (N,3,H,W): PoseNet(tgt i, src i − 1).

    A model trained on weakly rectified pairs (``TrainConfig.rectify``) only ever saw sources
    derotated to the target's orientation: give it ``rotations`` R_{i−1}_i (N,3,3), e.g. from
    ``data.video_rotations``, and K (3,3) at the images' size; each source is derotated with
    its R before PoseNet and the rotation is put back, ``T = [R | 0] · PoseNet(tgt, src')``.
    """
    was_training, device = pose_net.training, next(pose_net.parameters()).device
    pose_net.eval()
    src = images[:-1]
    if rotations is not None:
        hwc = src.permute(0, 2, 3, 1).numpy()
        src = torch.from_numpy(np.stack([derotate(img, K, R) for img, R in zip(hwc, rotations[1:])]))
        src = src.permute(0, 3, 1, 2).to(images.dtype)
    vecs = [pose_net(normalize(images[i + 1:i + 1 + batch_size].to(device)), normalize(src[i:i + batch_size].to(device)))
            for i in range(0, len(src), batch_size)]
    pose_net.train(was_training)
    rel = np.tile(np.eye(4), (len(images), 1, 1))
    if vecs:
        rel[1:] = pose_vec_to_mat(torch.cat(vecs).double().cpu()).numpy()  # float64: chains stay rigid
    if rotations is not None:
        rel[1:, :3, :] = np.asarray(rotations, np.float64)[1:] @ rel[1:, :3, :]
    return rel


INFERENCE_ROTATION = "orb"  # where a WR-trained model's rotations come from at inference: never GT


def inference_rotations(cfg, images: np.ndarray, K) -> "np.ndarray | None":
    """The rotations ``predict_relative_poses`` needs for a model trained with ``cfg`` (a
    ``TrainConfig``; only ``cfg.rectify`` is read): R_{i−1}_i (N,3,3) of (N,H,W,3) uint8
    images with intrinsics K (3,3), from ORB when ``cfg.rectify`` is set (even if it trained on
    GT rotations), else None."""
    return video_rotations(images, K, INFERENCE_ROTATION) if cfg.rectify else None
