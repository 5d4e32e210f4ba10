"""``scdepth-mini slam``: Pseudo-RGBD SLAM (or the monocular baseline) on a rendered scene or your frames.

    scdepth-mini slam --scene corridor --depth gt|model|none --init motion|posenet --out DIR
    scdepth-mini slam --data clip.mp4 --fov 65 --checkpoint C --init posenet --out DIR   (no GT, no ATE)

writes both trajectory formats, metrics.json, frames.json, the map and two plots to DIR
(:func:`scdepth_mini.pseudo_rgbd.write_run`); ``scdepth-mini viz slam --run DIR`` shows it.
"""
from __future__ import annotations

import argparse
import os
import sys

from scdepth_mini.cli.args import non_negative_int, parse_size
from scdepth_mini.data import SCENES

FAST_FRAMES = 30  # SCDEPTH_FAST=1: a short video


def add(sub) -> None:
    """Register ``slam`` on the subparsers ``sub``."""
    p = sub.add_parser("slam", help="Pseudo-RGBD SLAM with GT, learned or no depth on a synthetic scene",
                       description="Track a held-out rendered video with ORB features + depth (SC-Depth §5) "
                                   "and write trajectories, metrics and plots to --out.")
    p.add_argument("--scene", choices=SCENES, default="corridor")
    p.add_argument("--data", metavar="PATH",
                   help="your frames instead of a rendered scene: a video file or a folder of frames "
                        "(K from a cam.txt in the folder, else --fov); no ground truth, so no ATE")
    p.add_argument("--fov", type=float, metavar="DEG", help="horizontal field of view of --data without a cam.txt")
    p.add_argument("--data-step", type=int, default=1, metavar="N", help="every N-th frame of --data")
    p.add_argument("--depth", choices=("gt", "model", "none"), default=None,
                   help="depth source: ground truth, the checkpoint's DepthNet, or none (monocular baseline); "
                        "default gt, or model with --data")
    p.add_argument("--init", choices=("motion", "posenet"), default="motion",
                   help="pose prior per frame: constant-velocity model or PoseNet's relative pose")
    p.add_argument("--checkpoint", default=None, help="default: the shipped <scene>_full checkpoint")
    p.add_argument("--frames", type=non_negative_int, default=None,
                   help=f"video length (default 300; {FAST_FRAMES} with SCDEPTH_FAST=1)")
    p.add_argument("--seed", type=non_negative_int, default=1000, help="scene seed (default 1000, held out)")
    p.add_argument("--size", type=parse_size, default=None, metavar="HxW",
                   help="default: the scene's size, or the size of the --data frames")
    p.add_argument("--features", type=int, default=2000, help="ORB features per frame (default 2000)")
    p.add_argument("--local-ba", action=argparse.BooleanOptionalAction, default=None,
                   help="windowed local bundle adjustment at keyframes (default: on for --depth model, off otherwise)")
    p.add_argument("--depth-edge-ratio", type=_edge_ratio, default=None, metavar="R",
                   help="keypoints whose 3x3 depth neighbourhood spans a ratio max/min above R get no depth "
                        "(default: 1.05 for --depth model, 0 otherwise; 0 keeps every depth, as ORB-SLAM2)")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=_slam)


def _edge_ratio(text: str) -> float:
    """0 (off) or a finite number > 1."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if value != 0 and not 1 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected 0 (off) or a number > 1, got {text!r}")
    return value


def _frames_run(args, depth: str, cfg):
    """run_frames on --data (a video file or a folder of frames), resized to --size if given."""
    from scdepth_mini.data import load_frames
    from scdepth_mini.demo_model import shipped_checkpoint
    from scdepth_mini.pseudo_rgbd import run_frames
    if depth == "gt":
        raise ValueError("--depth gt: your frames have no ground-truth depth; use --depth model or none")
    video = load_frames(args.data, args.data_step, args.size, args.fov)
    print(f"{video.name}: {len(video)} frames of {video.images.shape[1]}x{video.images.shape[2]}; "
          f"{video.intrinsics_note}")
    if args.checkpoint is None and (depth == "model" or args.init == "posenet"):
        print("networks: the shipped corridor_full checkpoint (trained on the synthetic corridor: zero-shot here)")
    return run_frames(video, args.checkpoint or shipped_checkpoint("corridor"), depth, args.init,
                      n_features=args.features, config=cfg, progress=True)


def _slam(args) -> int:
    from scdepth_mini.pseudo_rgbd import run_scene, tracker_config, write_run
    depth = args.depth or ("model" if args.data else "gt")
    fast = os.environ.get("SCDEPTH_FAST", "") not in ("", "0")
    frames = args.frames if args.frames is not None else (FAST_FRAMES if fast else 300)
    if frames < 3:
        print(f"scdepth-mini slam: error: argument --frames: expected at least 3, got {frames}", file=sys.stderr)
        return 2
    edges = {} if args.depth_edge_ratio is None else {"depth_edge_ratio": args.depth_edge_ratio or None}
    ba = {} if args.local_ba is None else {"local_ba": args.local_ba}
    cfg = tracker_config(depth, **edges, **ba)
    try:
        run = _frames_run(args, depth, cfg) if args.data else run_scene(
            args.scene, depth, args.init, frames=frames, seed=args.seed, size=args.size, checkpoint=args.checkpoint,
            n_features=args.features, config=cfg, progress=True)
    except (ValueError, FileNotFoundError) as e:
        print(f"scdepth-mini slam: error: {e}", file=sys.stderr)
        return 2
    paths = write_run(run, args.out)
    m, r = run.metrics, run.result
    print(f"{run.scene}, {len(r.T_w_c)} frames, depth {depth}, prior {args.init}: "
          f"tracked {100 * m['tracked_fraction']:.0f} % of frames, LOST {sum(s == 'LOST' for s in r.state)}, "
          f"initialised at frame {r.initialized_at}")
    if "ate_se3_m" in m:
        print(f"ATE se3 {m['ate_se3_m']:.3f} m ({m['ate_se3_pct']:.2f} % of {m['path_m']:.1f} m), "
              f"sim3 {m['ate_sim3_m']:.3f} m ({m['ate_sim3_pct']:.2f} %)")
    if r.initialized_at < 0 and depth != "none":
        print(f"never initialised: every frame had fewer than {cfg.min_init_points} ORB keypoints with depth "
              "(try a larger --size or more --features)")
    for note in run.notes:
        print(note)
    print(f"wrote {len(paths)} files to {args.out}")
    return 0
