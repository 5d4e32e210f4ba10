"""Scoring a corridor-recipe DepthNet on held-out videos (shared by the long benchmarks).

``score`` renders the held-out layouts seed 1000, 1001, … (never trained on), predicts depth
and computes the paper-protocol errors with per-frame median scaling, as ``scdepth-mini eval``
does, plus the share of the AbsRel that sits on the moving object (``mover_share``).
"""
from __future__ import annotations

import statistics

import numpy as np
import torch


def score(depth_net, cfg, eval_videos: int, frames: int = 40) -> dict:
    """Mean AbsRel / δ1 over ``eval_videos`` held-out videos of ``frames`` frames at the
    training size, seed 1000's AbsRel, and the mover's mean share of AbsRel."""
    from scdepth_mini.data import METRIC_DATASET, images_to_tensor, render_sequence
    from scdepth_mini.inference import predict_depths
    from scdepth_mini.metrics import depth_errors
    rows = []
    for k in range(eval_videos):
        seq = render_sequence(cfg.scene, frames, cfg.height, cfg.width, seed=1000 + k, num_moving=cfg.num_moving)
        pred = predict_depths(depth_net, images_to_tensor(seq.images))  # once, for both figures
        err = depth_errors(torch.from_numpy(seq.depths)[:, None], pred, dataset=METRIC_DATASET[cfg.scene],
                           protocol="paper")
        rows.append((float(err.abs_rel), float(err.a1), mover_share(pred[:, 0].numpy(), seq.depths, seq.motion_masks)))
    return {"abs_rel": statistics.mean(r[0] for r in rows), "a1": statistics.mean(r[1] for r in rows),
            "abs_rel_seed1000": rows[0][0], "mover_share": statistics.mean(r[2] for r in rows)}


def mover_share(pred: np.ndarray, gt: np.ndarray, motion: np.ndarray) -> float:
    """Fraction of the per-pixel |D̂·s − D|/D sum (s = per-frame median ratio, 0 < D < 80, no crop)
    that falls on moving-object pixels; pred, gt, motion (N,H,W)."""
    on, total = 0.0, 0.0
    for p, g, m in zip(pred, gt, motion):
        v = (g > 1e-3) & (g < 80)
        rel = np.abs(np.clip(p * np.median(g[v]) / np.median(p[v]), 1e-3, 80) - g)[v] / g[v]
        on, total = on + rel[m[v].astype(bool)].sum(), total + rel.sum()
    return float(on / total)
