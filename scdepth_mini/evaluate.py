"""Evaluate a trained checkpoint on a held-out synthetic sequence (layer 3).

Depth errors with the paper protocol (median scaling per image, SC-Depth Table 1 style)
and the scale consistency of those per-image scales over the video.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from scdepth_mini.data import render_sequence
from scdepth_mini.metrics import depth_errors, scale_consistency
from scdepth_mini.train import load_checkpoint, predict_depths

ERROR_NAMES = ("abs_rel", "sq_rel", "rmse", "rmse_log", "log10", "a1", "a2", "a3")


@dataclass(frozen=True)
class Evaluation:
    """errors: mean depth errors; scale_median / scale_std: the per-frame median-scaling
    ratios' median and std(ratio / median) (0 = perfectly scale-consistent depth)."""
    scene: str
    frames: int
    seed: int
    errors: dict
    scale_median: float
    scale_std: float

    def to_dict(self) -> dict:
        return {"scene": self.scene, "frames": self.frames, "seed": self.seed, **self.errors,
                "scale_median": self.scale_median, "scale_std": self.scale_std}


def evaluate_checkpoint(path, scene: "str | None" = None, frames: int = 40, seed: int = 1000,
                        device: str = "cpu") -> Evaluation:
    """Render ``frames`` frames of ``scene`` (default: the training scene) with ``seed`` at the
    checkpoint's image size and evaluate its DepthNet (paper protocol)."""
    depth_net, _, cfg = load_checkpoint(path, device=device)
    scene = scene or cfg.scene
    seq = render_sequence(scene, frames, cfg.height, cfg.width, seed=seed, num_moving=cfg.num_moving)
    images = torch.from_numpy(seq.images).permute(0, 3, 1, 2).float() / 255
    pred = predict_depths(depth_net, images)
    gt = torch.from_numpy(seq.depths)[:, None]
    dataset = "kitti" if scene == "corridor" else "nyu"
    err = depth_errors(gt, pred, dataset=dataset, protocol="paper")
    sc = scale_consistency(gt, pred, dataset=dataset, protocol="paper")
    return Evaluation(scene, frames, seed, {k: float(getattr(err, k)) for k in ERROR_NAMES},
                      float(sc.median), float(sc.std_normalised))
