"""The library's own subcommands: demo, train, eval, predict.

    demo   render a synthetic snippet, evaluate every SC-Depth loss term and mask with
           ground-truth depth and pose, write a figure and a metrics JSON to --out.
    train  train DepthNet + PoseNet on a synthetic scene (or --data: your frames) from a
           preset (with ablation switches); checkpoints and a history JSON go to --out.
    eval   evaluate a checkpoint's depth on a held-out sequence; prints a table, writes JSON.
    predict  a checkpoint's depth maps of a video file or a folder of frames (.npy + .png).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys

from scdepth_mini.cli.args import DEMO_TRAIN_STEPS, non_negative_int, parse_size
from scdepth_mini.data import DEFAULT_SIZES, SCENES
from scdepth_mini.geometry import PROFILES


def add(sub) -> None:
    """Register demo, train and eval on the subparsers ``sub``."""
    demo = sub.add_parser("demo", help="losses and masks of SC-Depth on a synthetic snippet, with GT",
                          description="Render a synthetic snippet, warp it with ground-truth depth and "
                                      "pose, compute every loss term and mask, and write "
                                      "demo_foundation.png and demo_metrics.json to --out.")
    demo.add_argument("--out", default="outputs", help="output folder (default: outputs)")
    demo.add_argument("--scene", choices=SCENES, default="corridor", help="synthetic scene (default: corridor)")
    demo.add_argument("--size", type=parse_size, default=None, metavar="HxW",
                      help="image size, e.g. 128x416 (default: the scene's size, "
                           + ", ".join(f"{s} {h}x{w}" for s, (h, w) in DEFAULT_SIZES.items()) + ")")
    demo.add_argument("--seed", type=non_negative_int, default=0, help="scene seed (default: 0)")
    demo.add_argument("--profile", choices=PROFILES, default="clean",
                      help="loss profile for the main and perturbed cases (default: clean)")
    demo.add_argument("--train-steps", type=non_negative_int, default=None,
                      help="train a fresh model for this many steps for the model demo (default: "
                           f"{DEMO_TRAIN_STEPS}; 0, or SCDEPTH_FAST=1, loads the shipped checkpoint instead)")
    demo.add_argument("--skip-model", action="store_true", help="only the losses-and-masks part")
    demo.set_defaults(func=_demo)
    _add_train(sub)
    _add_eval(sub)
    _add_predict(sub)


def _add_train(sub) -> None:
    from scdepth_mini.train import PRESETS
    p = sub.add_parser("train", help="train DepthNet and PoseNet on a synthetic scene or your frames",
                       description="Train from a preset; options override it. Checkpoints go to --out.")
    p.add_argument("--preset", choices=list(PRESETS), default="cpu-tiny")
    p.add_argument("--out", required=True, help="folder for checkpoints and history.json")
    p.add_argument("--resume", default=None, help="checkpoint to continue from")
    p.add_argument("--scene", choices=SCENES)
    p.add_argument("--data", metavar="PATH",
                   help="train on your frames instead of a synthetic scene: an SC-Depth prepared folder "
                        "(train.txt, val.txt, <scene>/cam.txt), a folder of frames or a video file")
    p.add_argument("--data-step", type=int, metavar="N",
                   help="keep every N-th frame of --data (a 30 fps clip with 3 moves like KITTI's 10 fps)")
    p.add_argument("--fov", type=float, metavar="DEG",
                   help="horizontal field of view of --data frames without a cam.txt (default: a 60° guess)")
    p.add_argument("--size", type=parse_size, metavar="HxW", help="multiples of 32, at least 64")
    p.add_argument("--steps", type=int)
    p.add_argument("--batch-size", type=int)
    p.add_argument("--lr", type=float)
    p.add_argument("--pose-lr", type=float, help="PoseNet's own learning rate (default: --lr)")
    p.add_argument("--encoder", choices=("tiny", "resnet18", "resnet50"))
    p.add_argument("--seed", type=non_negative_int)
    p.add_argument("--device", choices=("cpu", "cuda", "auto"))
    p.add_argument("--workers", type=int, metavar="N",
                   help="processes reading and augmenting snippets ahead of each step (default 0; same results)")
    p.add_argument("--profile", choices=PROFILES, help="loss and augmentation profile")
    p.add_argument("--no-geometry", action="store_true", help="ablation: w_geometry = 0 (no L_G)")
    p.add_argument("--no-self-mask", action="store_true", help="ablation: no M_s")
    p.add_argument("--no-auto-mask", action="store_true", help="ablation: no M_a")
    p.add_argument("--ncc", action="store_true", help="ablation: NCC instead of SSIM")
    p.add_argument("--num-scales", type=int, help="ablation: multi-scale loss (1-4)")
    p.add_argument("--pyramid", action="store_true",
                   help="coarser loss scales compared at their own size, images downsampled (not the release)")
    p.add_argument("--pose-cycle", type=float, metavar="W",
                   help="weight of the pose-cycle term (not in the paper; default 0 = off)")
    p.add_argument("--floating-mask", type=float, metavar="MARGIN",
                   help="drop pixels below the horizon nearer than the ground beneath them by more than MARGIN "
                        "in log depth, e.g. 0.15: oncoming cars (not in the paper; default off)")
    p.add_argument("--floating-start", type=int, metavar="STEP",
                   help="the first training step that drops floating pixels (default 500)")
    p.add_argument("--late-ssim-start", type=int, metavar="STEP",
                   help="from this training step on, SSIM's weight in Eq. 2 is --late-ssim-weight (not in the paper)")
    p.add_argument("--late-ssim-weight", type=float, metavar="W", help="that weight (default 0: L1 alone)")
    p.add_argument("--contact", type=float, metavar="W",
                   help="weight of the ground-contact term pulling floating pixels onto the ground beneath them "
                        "(needs --floating-mask, its margin; not in the paper; default 0 = off)")
    p.add_argument("--rectify", choices=("orb", "gt"), help="weak rectification of the sources (Table 4 WR)")
    p.add_argument("--train-sequences", type=int, help="training videos (scene layouts), frames split over them")
    p.add_argument("--offset", type=int, help="sources at t ± offset frames (more baseline for slow cameras)")
    p.add_argument("--ema", type=float, metavar="D",
                   help="decay of a moving average of the weights, e.g. 0.99 (not in the paper; default 0 = off)")
    p.add_argument("--init-depth", type=float, metavar="D",
                   help="DepthNet's depth at initialisation, in (0.0999, 100) (not the release; default: about 0.2)")
    p.add_argument("--half-res-decoder", action="store_true", default=None,
                   help="DepthNet's decoder stops at half size, its disparity upsampled (not the release; faster)")
    p.add_argument("--antialias", action="store_true", default=None,
                   help="render the scene's videos with area-sampled pixels, as a camera's (default: one ray per pixel)")
    p.add_argument("--pose-refine", type=int, metavar="N",
                   help="Gauss-Newton steps on each PoseNet pose before the loss (not the release; default 0 = off)")
    p.add_argument("--pose-refine-start", type=int, metavar="STEP",
                   help="the first training step that refines the poses (default 300)")
    p.add_argument("--pose-refine-stride", type=int, metavar="S",
                   help="the refinement fits every S-th pixel along each axis (default 1; 2 is about 3x cheaper)")
    p.add_argument("--stack-frames", action="store_true", default=None,
                   help="one call of each network per step on the frames stacked, BatchNorm statistics still per frame "
                        "(the separate calls' computation, faster on a CPU; book ch. 9)")
    p.add_argument("--pose-passes", type=int, choices=(1, 2),
                   help="PoseNet passes per pair: 2 both ways (default, the release), 1 one way and the reverse pose "
                        "its inverse (not the release; half PoseNet's work)")
    p.add_argument("--pose-source", choices=("net", "gt"),
                   help="poses of the warps: PoseNet (default) or the true ones (diagnostic: perfect ego-motion)")
    p.set_defaults(func=_train)


def _add_eval(sub) -> None:
    p = sub.add_parser("eval", help="depth errors and scale consistency of a checkpoint")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--scene", choices=SCENES,
                   help="default: the checkpoint's training scene (one trained on --data needs --scene, "
                        "or --data and --gt)")
    p.add_argument("--frames", type=int, default=40)
    p.add_argument("--seed", type=non_negative_int, default=1000, help="held-out sequence seed (default 1000)")
    p.add_argument("--data", metavar="DIR", help="your frames instead of a synthetic scene (needs --gt)")
    p.add_argument("--gt", metavar="DIR", help="NAME.npy depth in metres (0 = none) for every frame NAME in --data")
    p.add_argument("--dataset", choices=("kitti", "nyu"), default="kitti",
                   help="crop and depth cap for --data (default kitti: Garg crop, 80 m)")
    p.add_argument("--json", default=None, help="write the figures here too")
    p.set_defaults(func=_eval)


def _add_predict(sub) -> None:
    p = sub.add_parser("predict", help="depth maps of your frames from a checkpoint",
                       description="Run a checkpoint's DepthNet on a video file or a folder of frames, resized "
                                   "to the checkpoint's size, and write per frame depth/NNNNNN.npy (float32 "
                                   "H x W, the network's unit: consistent along a video, not metres) and "
                                   "vis/NNNNNN.png (inverse depth, magma colours, one range for the whole "
                                   "video), named by the frame's index in the original; frames.json says which. "
                                   "Frames are read and written 64 at a time.")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--data", required=True, metavar="PATH", help="a video file or a folder of frames")
    p.add_argument("--data-step", type=int, default=1, metavar="N", help="every N-th frame (default 1)")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=_predict)


PREDICT_CHUNK = 64  # frames per pass through DepthNet and to disk (a long clip is never held whole)


def _predict(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path
    import numpy as np
    from scdepth_mini.data import images_to_tensor, load_frames
    from scdepth_mini.inference import predict_depths
    from scdepth_mini.train import load_checkpoint
    try:
        depth_net, _, cfg = load_checkpoint(args.checkpoint)
        video = load_frames(args.data, args.data_step, (cfg.height, cfg.width), lazy=True)
    except (ValueError, FileNotFoundError) as e:
        print(f"scdepth-mini predict: error: {e}", file=sys.stderr)
        return 2
    n, out = len(video.images), Path(args.out)

    def depths(indices):
        return predict_depths(depth_net, images_to_tensor(np.stack([video.images[i] for i in indices])))[:, 0].numpy()

    # one colour range for the whole clip, from up to PREDICT_CHUNK evenly spaced frames (kept, not run twice)
    probe = np.unique(np.linspace(0, n - 1, min(n, PREDICT_CHUNK)).round().astype(int)).tolist()
    known = dict(zip(probe, depths(probe)))
    sample = np.stack(list(known.values()))
    lo, hi = np.percentile(1.0 / sample, [1, 99])
    for first in range(0, n, PREDICT_CHUNK):
        chunk = range(first, min(first + PREDICT_CHUNK, n))
        todo = [i for i in chunk if i not in known]
        known.update(zip(todo, depths(todo)) if todo else ())
        d = np.stack([known.pop(i) for i in chunk])
        _write_depths(out, d, [video.frame_indices[i] for i in chunk], lo, hi)
    (out / "frames.json").write_text(json.dumps({"checkpoint": str(args.checkpoint), "data": str(args.data),
                                                 "step": args.data_step, "height": cfg.height, "width": cfg.width,
                                                 "frame_indices": [int(i) for i in video.frame_indices]}))
    print(f"{n} frames of {video.name} at {cfg.height}x{cfg.width}: depth/ and vis/ in {args.out} "
          f"(median depth {float(np.median(sample)):.3f} in the network's unit, over {len(probe)} evenly "
          f"spaced frames)")
    return 0


def _write_depths(out, depths, frame_indices, lo: float, hi: float) -> None:
    """depth/NNNNNN.npy and vis/NNNNNN.png for depths (N,H,W); the colours map inverse depth
    ``lo`` … ``hi`` to dark … bright (magma)."""
    import cv2
    import numpy as np
    (out / "depth").mkdir(parents=True, exist_ok=True)
    (out / "vis").mkdir(exist_ok=True)
    for d, i in zip(depths, frame_indices):
        np.save(out / "depth" / f"{i:06d}.npy", d.astype(np.float32))
        grey = np.clip((1.0 / d - lo) / max(hi - lo, 1e-12) * 255, 0, 255).astype(np.uint8)
        cv2.imwrite(str(out / "vis" / f"{i:06d}.png"), cv2.applyColorMap(grey, cv2.COLORMAP_MAGMA))


def _train_config(args: argparse.Namespace):
    from scdepth_mini.train import TrainConfig
    over = {k: v for k, v in dict(scene=args.scene, steps=args.steps, batch_size=args.batch_size, lr=args.lr,
                                  pose_lr=args.pose_lr,
                                  encoder=args.encoder, seed=args.seed, device=args.device,
                                  rectify=args.rectify, train_sequences=args.train_sequences,
                                  offset=args.offset, pose_source=args.pose_source, ema=args.ema,
                                  init_depth=args.init_depth, half_res_decoder=args.half_res_decoder,
                                  antialias=args.antialias, pose_refine=args.pose_refine,
                                  pose_refine_start=args.pose_refine_start,
                                  pose_refine_stride=args.pose_refine_stride, stack_frames=args.stack_frames,
                                  pose_passes=args.pose_passes, floating_start=args.floating_start,
                                  late_ssim_start=args.late_ssim_start, late_ssim_weight=args.late_ssim_weight,
                                  data=args.data, data_step=args.data_step, data_fov=args.fov,
                                  workers=args.workers).items()
            if v is not None}
    if args.size:
        over["height"], over["width"] = args.size
    cfg = TrainConfig.preset(args.preset, **over)
    loss = {k: v for k, v in dict(profile=args.profile, num_scales=args.num_scales,
                                  w_pose_cycle=args.pose_cycle,
                                  floating_margin=args.floating_mask, w_contact=args.contact).items()
            if v is not None}
    loss.update({"w_geometry": 0.0} if args.no_geometry else {})
    loss.update({"use_self_mask": False} if args.no_self_mask else {})
    loss.update({"use_auto_mask": False} if args.no_auto_mask else {})
    loss.update({"structure": "ncc"} if args.ncc else {})
    loss.update({"pyramid": True} if args.pyramid else {})
    return dataclasses.replace(cfg, loss=cfg.loss.with_(**loss)) if loss else cfg


def _train(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path
    from scdepth_mini.train import train
    try:
        cfg = _train_config(args)
        result = train(cfg, out_dir=args.out, resume=args.resume)
    except (ValueError, FileNotFoundError) as e:
        print(f"scdepth-mini train: error: {e}", file=sys.stderr)
        return 2
    if not result.validation:  # a non-main torchrun rank: rank 0 reports and saves
        return 0
    out = Path(args.out)
    (out / "history.json").write_text(json.dumps({"config": cfg.to_dict(), "history": result.history,
                                                  "validation": result.validation, "seconds": result.seconds}))
    step, metrics = result.validation[-1]
    print(f"step {step}: " + (", ".join(f"{k} {v:.4f}" for k, v in metrics.items())
                              or "no validation (only a prepared folder's val.txt gives one)"))
    print(f"{result.seconds:.1f} s; checkpoint {result.checkpoint}")
    return 0


def _eval(args: argparse.Namespace) -> int:
    import json
    from scdepth_mini.evaluate import evaluate_checkpoint, evaluate_frames
    from scdepth_mini.train import load_checkpoint
    try:
        if (args.data is None) != (args.gt is None) or (args.data is not None and args.scene is not None):
            raise ValueError("--data and --gt: give both (your frames and their depth) or neither (a synthetic "
                             "scene, --scene)")
        if args.data is None:
            ev = evaluate_checkpoint(args.checkpoint, args.scene, args.frames, args.seed)
        else:
            ev = evaluate_frames(*load_checkpoint(args.checkpoint), args.data, args.gt, args.dataset)
    except (ValueError, FileNotFoundError) as e:
        print(f"scdepth-mini eval: error: {e}", file=sys.stderr)
        return 2
    where = f"seed {ev.seed}" if ev.seed is not None else f"against {args.gt}"
    print(f"{ev.scene}, {ev.frames} frames ({where}), paper protocol, median scaling")
    for k, v in ev.to_dict().items():
        if isinstance(v, float):
            print(f"  {k:<13}{v:8.4f}")
    if not ev.beats_flat:
        print(f"  warning: AbsRel {ev.errors['abs_rel']:.4f} is not below a constant depth map's "
              f"{ev.flat_abs_rel:.4f}: this model has not learned depth on {ev.scene}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(ev.to_dict(), f, indent=1)
    return 0


def _demo(args: argparse.Namespace) -> int:
    from scdepth_mini.demo import format_table, run_foundation_demo  # heavy imports only when used
    height, width = args.size or DEFAULT_SIZES[args.scene]
    result = run_foundation_demo(args.out, scene=args.scene, height=height, width=width,
                                 seed=args.seed, profile=args.profile)
    print(format_table(result.metrics))
    print(f"\nwrote {result.figure_path}\nwrote {result.metrics_path}")
    if args.skip_model:
        return 0
    from scdepth_mini.demo_model import run_model_demo
    fast = os.environ.get("SCDEPTH_FAST", "") not in ("", "0")
    steps = args.train_steps if args.train_steps is not None else (0 if fast else DEMO_TRAIN_STEPS)
    model = run_model_demo(args.out, scene=args.scene, train_steps=steps)
    m = model.metrics
    print(f"\nmodel ({m['source']}) on a held-out {m['scene']} sequence: AbsRel {m['abs_rel']:.4f}, "
          f"δ1 {m['a1']:.4f}, scale std {m['scale_std']:.4f}, Table-5 fitness {m['fitness']:.3f}")
    print(f"wrote {model.depth_figure}\nwrote {model.curves_figure}\nwrote {model.metrics_path}")
    return 0
