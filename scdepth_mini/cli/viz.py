"""``scdepth-mini viz scene | train | slam``: rerun recordings of a scene, a trained model, a SLAM run.

    viz scene  a rendered synthetic sequence: images, GT depth, moving-object masks, the
               camera, coloured points, the masks of each pair (i ← i−1), the trajectory
    viz train  a checkpoint: its loss curves and validations, and predicted vs GT depth on
               a short held-out sequence (one median scale for the whole video)
    viz slam   a folder written by ``scdepth-mini slam --out DIR``: trajectories, map
               points, keyframes, tracking statistics

Each writes ``--rrd FILE`` and/or opens the native viewer (``--spawn``) or hosts a web
viewer on 127.0.0.1 (``--serve``, runs until Ctrl-C).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from scdepth_mini.cli.args import non_negative_int, parse_size
from scdepth_mini.data import SCENES

ALIGN = ("none", "se3", "sim3")


def _outputs(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rrd", default=None, metavar="FILE", help="write the recording to this .rrd file")
    p.add_argument("--spawn", action="store_true", help="open the native rerun viewer")
    p.add_argument("--serve", action="store_true", help="host a web viewer on 127.0.0.1 (until Ctrl-C)")


def add(sub) -> None:
    """Register ``viz`` with its three subcommands on the subparsers ``sub``."""
    viz = sub.add_parser("viz", help="rerun recordings of a scene, a checkpoint or a SLAM run",
                         description=__doc__.split("\n\n")[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    kinds = viz.add_subparsers(dest="viz_command", metavar="KIND", required=True)
    scene = kinds.add_parser("scene", help="a rendered synthetic sequence with its ground truth")
    scene.add_argument("--scene", choices=SCENES, default="corridor")
    scene.add_argument("--frames", type=int, default=20, help="frames to render (default 20)")
    scene.add_argument("--size", type=parse_size, default=None, metavar="HxW", help="default: the scene's size")
    scene.add_argument("--seed", type=non_negative_int, default=0)
    scene.add_argument("--num-moving", type=non_negative_int, default=None, help="moving objects (default 1)")
    scene.add_argument("--every", type=int, default=1, help="log every N-th frame")
    scene.add_argument("--points-stride", type=non_negative_int, default=4, help="point cloud pixel stride (0: none)")
    _outputs(scene)
    scene.set_defaults(func=_scene)
    train = kinds.add_parser("train", help="loss curves and predicted vs GT depth of a checkpoint")
    train.add_argument("--checkpoint", required=True)
    train.add_argument("--frames", type=int, default=12, help="held-out frames to predict (default 12)")
    train.add_argument("--seed", type=non_negative_int, default=1000, help="held-out sequence seed (default 1000)")
    _outputs(train)
    train.set_defaults(func=_train)
    slam = kinds.add_parser("slam", help="a folder written by `scdepth-mini slam --out DIR`")
    slam.add_argument("--run", required=True, metavar="DIR")
    slam.add_argument("--align", choices=ALIGN, default="none", help="align the estimate onto GT first")
    _outputs(slam)
    slam.set_defaults(func=_slam)


def _error(args, message: str) -> int:
    print(f"scdepth-mini viz {args.viz_command}: error: {message}", file=sys.stderr)
    return 2


def _recording(args, blueprint):
    from scdepth_mini.viz.rerun_log import new_recording
    return new_recording(f"scdepth_mini_{args.viz_command}", path=args.rrd, spawn=args.spawn,
                         serve=args.serve, blueprint=blueprint)


def _finish(args, rec) -> int:
    from scdepth_mini.viz.rerun_log import close
    rec.flush()
    if args.rrd:
        print(f"wrote {args.rrd}")
    if args.serve:
        print("serving; press Ctrl-C to stop")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    close(rec)
    return 0


def _run(args, body) -> int:
    """Call ``body()`` (which returns the recording), turning bad input into exit code 2."""
    if not (args.rrd or args.spawn or args.serve):
        return _error(args, "expected at least one of --rrd FILE, --spawn, --serve")
    try:
        rec = body()
    except (ValueError, FileNotFoundError) as e:
        return _error(args, str(e))
    return _finish(args, rec)


def _scene(args) -> int:
    def body():
        from scdepth_mini.data import DEFAULT_SIZES, render_sequence
        from scdepth_mini.viz.rerun_log import default_blueprint, log_sequence
        if args.frames < 1 or args.every < 1:
            raise ValueError(f"--frames and --every: expected integers >= 1, got {args.frames} and {args.every}")
        h, w = args.size or DEFAULT_SIZES[args.scene]
        seq = render_sequence(args.scene, args.frames, h, w, args.seed, num_moving=args.num_moving)
        rec = _recording(args, default_blueprint())
        log_sequence(rec, seq, every=args.every, points_stride=args.points_stride)
        return rec
    return _run(args, body)


def scaled_prediction(pred, gt):
    """pred · s with ONE scale s for the whole video: the median over frames of
    median(gt)/median(pred) (a scale-consistent model then matches GT in every frame).
    pred, gt: (N,H,W) arrays. Returns (pred · s, s)."""
    import numpy as np
    ratios = np.median(gt.reshape(len(gt), -1), 1) / np.median(pred.reshape(len(pred), -1), 1)
    s = float(np.median(ratios))
    return pred * s, s


def _train(args) -> int:
    def body():
        from scdepth_mini import checkpoint
        from scdepth_mini.data import images_to_tensor, render_for
        from scdepth_mini.inference import predict_depths
        from scdepth_mini.train import load_checkpoint
        from scdepth_mini.viz.rerun_log import default_blueprint, log_sequence, log_training
        if args.frames < 2:
            raise ValueError(f"--frames: expected an integer >= 2, got {args.frames}")
        state = checkpoint.read(args.checkpoint)
        depth_net, _, cfg = load_checkpoint(args.checkpoint)
        if cfg.data is not None:
            raise ValueError(f"--checkpoint: trained on data={cfg.data!r}, which has no ground truth to draw beside "
                             f"its depth; `scdepth-mini predict --checkpoint {args.checkpoint} --data ...` "
                             "writes its depth maps")
        seq = render_for(cfg, args.frames, args.seed)
        pred = predict_depths(depth_net, images_to_tensor(seq.images))[:, 0].numpy()
        pred, s = scaled_prediction(pred, seq.depths)
        rec = _recording(args, default_blueprint(pred=True, curves=True))
        log_training(rec, state)
        log_sequence(rec, seq, pred_depths=pred)
        print(f"{cfg.scene} {cfg.height}x{cfg.width}, {args.frames} held-out frames (seed {args.seed}); "
              f"predicted depth x {s:.3f} (one median scale)")
        return rec
    return _run(args, body)


def read_slam_run(folder) -> dict:
    """The run dict of ``viz.rerun_log.log_slam`` from a ``scdepth-mini slam --out`` folder.

    Reads gt_tum.txt and est_tum.txt (TUM rows ``t x y z qx qy qz qw``), metrics.json,
    frames.json (per-frame dicts) and, when present, map_points.npy (M,3) and keyframes.json.
    """
    import numpy as np
    from scdepth_mini.metrics.trajectory_io import read_trajectory
    d = Path(folder)
    missing = [n for n in ("est_tum.txt", "frames.json") if not (d / n).is_file()]
    if missing:
        raise FileNotFoundError(f"--run: {d} is not a slam output folder (missing {', '.join(missing)})")
    run = {"T_w_c_est": read_trajectory(d / "est_tum.txt", "tum").T_w_c,
           "frames": json.loads((d / "frames.json").read_text())}
    if (d / "gt_tum.txt").is_file():
        run["T_w_c_gt"] = read_trajectory(d / "gt_tum.txt", "tum").T_w_c
    if (d / "metrics.json").is_file():
        run["metrics"] = json.loads((d / "metrics.json").read_text())
    if (d / "map_points.npy").is_file():
        run["map_points"] = np.load(d / "map_points.npy")
    if (d / "keyframes.json").is_file():
        run["keyframes"] = json.loads((d / "keyframes.json").read_text())
    return run


def _slam(args) -> int:
    def body():
        from scdepth_mini.viz.rerun_log import default_blueprint, log_slam
        run = read_slam_run(args.run)
        rec = _recording(args, default_blueprint(images=False, masks=False, slam=True))
        log_slam(rec, run, align=args.align)
        print(f"{len(run['T_w_c_est'])} frames, {len(run.get('map_points', ()))} map points")
        return rec
    return _run(args, body)
