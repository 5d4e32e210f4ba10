"""The model demo: trained DepthNet + PoseNet on a held-out sequence (layer 3).

Loads a shipped checkpoint (``scdepth_mini/assets``; the default and what fast mode uses)
or trains a short run first, then evaluates it (depth errors, scale consistency, Table 5
depth consistency) and draws: predicted vs GT depth and its error for a few frames, the
masks computed with the PREDICTED depth and pose (what training actually sees), and the
training curves recorded in the checkpoint.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

import scdepth_mini.checkpoint as ckpt
from scdepth_mini.data import images_to_tensor, normalize, render_for
from scdepth_mini.evaluate import evaluate_networks
from scdepth_mini.objective import pair_terms
from scdepth_mini.inference import inference_rotations, predict_depths, predict_relative_poses
from scdepth_mini.train import TrainConfig, load_checkpoint, train
from scdepth_mini.viz import image_grid, save_figure, training_curves

ASSETS = Path(__file__).parent / "assets"
EVAL_SEED, EVAL_FRAMES = 1000, 40


@dataclass(frozen=True)
class ModelDemoResult:
    """Where the figures and metrics went, and the evaluation figures themselves."""
    depth_figure: Path
    curves_figure: Path
    metrics_path: Path
    metrics: dict


def shipped_checkpoint(scene: str, variant: str = "full") -> Path:
    """Path of a shipped checkpoint, e.g. ``shipped_checkpoint("corridor")``; clear error if absent."""
    path = ASSETS / f"{scene}_{variant}.pt"
    if not path.is_file():
        known = sorted(p.stem for p in ASSETS.glob("*.pt"))
        raise FileNotFoundError(f"checkpoint: no shipped checkpoint {path.name}; shipped: {known}")
    return path


def _networks(scene: str, train_steps: int, out_dir: Path, progress: bool):
    """(depth_net, pose_net, cfg, history, validation): a shipped checkpoint or a short run."""
    if train_steps > 0:
        cfg = TrainConfig.preset("cpu-small", scene=scene, steps=train_steps, lr=5e-4,
                                 val_every=max(train_steps // 4, 1),
                                 **({"height": 64, "width": 224} if scene == "corridor" else {"height": 128, "width": 160}))
        res = train(cfg, out_dir=out_dir / "demo_run", progress=progress)
        return res.depth_net, res.pose_net, cfg, res.history, res.validation
    path = shipped_checkpoint(scene)
    depth_net, pose_net, cfg = load_checkpoint(path)
    state = ckpt.read(path)
    return depth_net, pose_net, cfg, state["history"], state["validation"]


def _depth_panels(depth_net, pose_net, cfg, seq, frames=(5, 20, 35)) -> list:
    """Per frame: image, GT depth, median-scaled prediction, |error|/GT; then the pair masks
    (PoseNet's pose of the pair, derotated as at inference when ``cfg.rectify`` is set)."""
    imgs = images_to_tensor(seq.images)
    pred = predict_depths(depth_net, imgs)
    panels = []
    for i in frames:
        gt, p = seq.depths[i], pred[i, 0].numpy()
        p = p * np.median(gt) / np.median(p)
        near, far = float(gt.min()), float(gt.max())
        panels += [(f"frame {i}", seq.images[i], "rgb"), ("GT depth", gt, "depth", {"vmin": near, "vmax": far}),
                   ("predicted (median-scaled)", p, "depth", {"vmin": near, "vmax": far}),
                   ("|pred − GT| / GT", np.abs(p - gt) / gt, "error", {"vmax": 0.5})]
    t, s = frames[1], frames[1] - 1
    rotations = inference_rotations(cfg, seq.images[[s, t]], seq.K)
    pose = torch.from_numpy(predict_relative_poses(pose_net, imgs[[s, t]], rotations, seq.K)[1:]).float()  # T_s_t
    with torch.no_grad():
        terms = pair_terms(normalize(imgs[t:t + 1]), normalize(imgs[s:s + 1]), pred[t:t + 1], pred[s:s + 1],
                           pose, torch.from_numpy(seq.K).float())
    panels += [("valid (predicted pose)", terms.warp.valid[0, 0], "mask"),
               ("auto-mask M_a", terms.auto_mask[0, 0], "mask"),
               ("self-discovered mask M_s", terms.self_mask[0, 0], "mask"),
               ("GT moving objects", seq.motion_masks[t].astype(np.float32), "mask")]
    return panels


def run_model_demo(out_dir, scene: str = "corridor", train_steps: int = 0,
                   progress: bool = True) -> ModelDemoResult:
    """Evaluate a trained model and write demo_depth.png, demo_training.png, demo_depth_metrics.json."""
    out = Path(out_dir)
    depth_net, pose_net, cfg, history, validation = _networks(scene, train_steps, out, progress)
    ev = evaluate_networks(depth_net, pose_net, cfg, scene, EVAL_FRAMES, EVAL_SEED)
    seq = render_for(cfg, EVAL_FRAMES, EVAL_SEED, scene)
    title = (f"{scene} {cfg.height}×{cfg.width}, {cfg.steps} steps — held-out AbsRel {ev.errors['abs_rel']:.3f}, "
             f"δ1 {ev.errors['a1']:.3f}")
    depth_fig = save_figure(image_grid(_depth_panels(depth_net, pose_net, cfg, seq), ncols=4, title=title),
                            out / "demo_depth.png")
    curves_fig = save_figure(training_curves(history, validation), out / "demo_training.png")
    metrics = {"source": "trained now" if train_steps else f"shipped {scene}_full.pt", "config": cfg.to_dict(),
               **ev.to_dict()}
    metrics_path = out / "demo_depth_metrics.json"
    metrics_path.write_text(json.dumps(metrics, indent=1))
    return ModelDemoResult(depth_fig, curves_fig, metrics_path, metrics)
