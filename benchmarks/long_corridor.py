"""From scratch on the corridor within the issue's 10-minute budget (2 CPU threads).

Trains the tiny DepthNet/PoseNet with the benchmark's recipe (``RECIPE``: CORRIDOR's data and
learning rate plus the settings below; main's defaults) and evaluates on the held-out sequence
(seed 1000, 40 frames; paper protocol, median scaling): AbsRel, δ1, scale consistency, Table 5
fitness and the wall time (rendering and evaluation included; with the training steps/s, since
this 2-core machine's speed varies from day to day), plus the mean AbsRel / δ1 over three
held-out videos (seeds 1000-1002, as long_supervised_bound.py scores its bounds), the share of
that AbsRel on the oncoming car, and the same means over 200-frame videos of those layouts (120
m of driving: in 40 frames the car passes the camera in about half the frames, in 200 it is in
view in about a tenth).
The recipe's settings, none of them the release's: 96x320 with three loss scales compared on
downsampled images (``--pyramid``, SfMLearner's way), PoseNet at its own learning rate 2e-3, the
pose-cycle term 0.5, 300 training frames from twenty layouts of 15, a moving average of the
weights (0.99), no auto-mask M_a, batch 2 for 2000 steps, DepthNet's decoder stopping at half
size, one Gauss-Newton step on each PoseNet pose at pixel stride 2 from step 300, the frames
stacked through each network (the same computation in less time), and from step 500 the floating
mask (pixels below the horizon nearer than the ground beneath them leave the loss: the oncoming car
the loss puts at c/(c+v) of its depth; ``masks.floating_mask``, margin 0.05) with the ground-contact
term pulling those pixels out onto the ground at their foot (``losses.ground_contact_loss``, weight
2), and for the last 300 steps (from step 1700, ``TrainConfig.late_ssim_start``) Eq. 2's SSIM weight
0.5 instead of 0.85 (``late_ssim_weight``): more of the L1 part, whose gradient reaches the car. Why each, the dated probes
behind them (seeds and figures), the changes that did not help and the run-to-run spread (eleven
runs of the recipe before the floating mask: seed 1000 0.084 … 0.097, mean 0.090, sd about 0.005):
benchmarks/corridor_recipe.md, and book chapter 9.
It also records where seed 1000's AbsRel sits (``details``: the car's part and the
static depth ranges', per frame; the parts of each surface, road, walls, buildings, parked cars
and the car (``surfaces.py``), and the share of the car's pixels at DepthNet's least depth; the
car's bias by its distance; the photometric error on the
car's pixels as its depth is scaled, for the trained networks and for the true depth and poses;
and, with the car parked, that error on its pixels within 4 m at 1/1 … 1/8 of the image size: how
wide the loss's basin around the true depth is, ``where_the_error_sits``).
Writes outputs/bench/corridor.json.
Usage: python benchmarks/long_corridor.py [--steps 2000] [--size 96x320] [--num-scales 3] [--no-pyramid]
                                          [--train-sequences 20] [--lr 5e-4] [--pose-lr 2e-3] [--pose-cycle 0.5]
                                          [--ema 0.99] [--init-depth D] [--auto-mask] [--batch-size 2]
                                          [--no-half-res-decoder] [--antialias] [--pose-refine N]
                                          [--pose-refine-stride S] [--no-stack-frames] [--pose-passes 1]
                                          [--floating-mask 0.05] [--floating-start 500] [--contact 2]
                                          [--late-ssim-start 1700] [--late-ssim-weight 0.5]
(``--batch-size 4 --steps 800 --no-half-res-decoder``: the recipe before the half-size decoder, 2026-12-18.)
(``--size 64x224 --num-scales 2 --no-pyramid --steps 1200``: the recipe before 2026-12-18.)
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch
from scdepth_mini.cli.args import parse_size
from figures import write_figures  # benchmarks/figures.py (the script's own folder)
from heldout import error_split, mover_bias_by_depth, mover_depth_by_frame, mover_landscape, score, true_networks  # benchmarks/heldout.py
from surfaces import depth_floor_share, surface_split  # benchmarks/surfaces.py


ROOT = Path(__file__).resolve().parents[1]
LONG_FRAMES = 200  # the longer held-out videos: 120 m of driving, the oncoming car in view in about a tenth
CORRIDOR = dict(height=64, width=224, lr=5e-4, batch_size=4, train_frames=300, val_frames=40, val_every=0)


# The benchmark's recipe: CORRIDOR plus the settings each documented above (main's defaults)
RECIPE = dict(steps=2000, train_sequences=20, lr=CORRIDOR["lr"], pose_lr=2e-3, num_scales=3, pose_cycle=0.5,
              ema=0.99, pyramid=True, size=(96, 320), init_depth=None, auto_mask=False, batch_size=2,
              half_res_decoder=True, antialias=False, pose_refine=1,
              pose_refine_stride=2, stack_frames=True, pose_passes=2, floating_margin=0.05, floating_start=500,
              contact=2.0, late_ssim_start=1700, late_ssim_weight=0.5)


def recipe_config(**changes):
    """The benchmark's TrainConfig: RECIPE with ``changes`` (RECIPE's keys, plus any TrainConfig
    field such as ``seed`` or ``pose_source``); ``size`` is (H, W) of training and of every held-out
    video (the same field of view at any size, ``scenes.intrinsics``); ``pose_lr`` None: ``lr``."""
    from dataclasses import replace

    from scdepth_mini.train import TrainConfig
    loss_keys = {"num_scales": "num_scales", "pose_cycle": "w_pose_cycle", "pyramid": "pyramid",
                 "auto_mask": "use_auto_mask", "floating_margin": "floating_margin", "contact": "w_contact"}
    r = {**RECIPE, **changes}
    h, w = r.pop("size")
    loss = {loss_keys[k]: r.pop(k) for k in loss_keys}
    cfg = TrainConfig.preset("cpu-small", **{**CORRIDOR, "height": h, "width": w, **r})
    return replace(cfg, loss=replace(cfg.loss, **loss))


def setting(cfg) -> str:
    """One line naming a recipe config's settings (printed with its figures)."""
    loss = cfg.loss
    return (f"{cfg.height}x{cfg.width}, {cfg.encoder}, {cfg.steps} steps, lr {cfg.lr}, "
            f"PoseNet lr {cfg.pose_lr or cfg.lr}, {loss.num_scales} loss scale(s){' (pyramid)' if loss.pyramid else ''}, "
            f"pose cycle {loss.w_pose_cycle}, weight average {cfg.ema or 'off'}, "
            f"initial depth {'default' if cfg.init_depth is None else cfg.init_depth}, "
            f"{'' if loss.use_auto_mask else 'no auto-mask, '}batch {cfg.batch_size}, "
            f"{'half-size decoder, ' if cfg.half_res_decoder else ''}"
            f"{'area-sampled pixels, ' if cfg.antialias else ''}"
            f"{refined(cfg) if cfg.pose_refine else ''}"
            f"{'frames stacked, ' if cfg.stack_frames else ''}"
            f"{'one PoseNet pass per pair, ' if cfg.pose_passes == 1 else ''}"
            f"{floating(cfg) if loss.floating_margin is not None else ''}"
            f"{'' if cfg.late_ssim_start is None else f'SSIM weight {cfg.late_ssim_weight} from step {cfg.late_ssim_start}, '}"
            f"{cfg.train_frames} frames from {cfg.train_sequences} layout(s)")


def refined(cfg) -> str:
    """The setting line's words for the pose refinement (cfg.pose_refine > 0)."""
    every = f" at pixel stride {cfg.pose_refine_stride}" if cfg.pose_refine_stride > 1 else ""
    steps = f"{cfg.pose_refine} Gauss-Newton step{'s' if cfg.pose_refine > 1 else ''}"
    return f"poses refined ({steps}{every} from step {cfg.pose_refine_start}), "


def floating(cfg) -> str:
    """The setting line's words for the floating mask (cfg.loss.floating_margin set) and the
    ground-contact term (cfg.loss.w_contact)."""
    m, start, w = cfg.loss.floating_margin, cfg.floating_start, cfg.loss.w_contact
    if w:
        return f"floating pixels dropped and pulled onto the ground (margin {m}, weight {w}, from step {start}), "
    return f"floating pixels dropped (margin {m} from step {start}), "


def corridor_run(**options) -> "tuple[dict, dict]":
    """Train the recipe (``recipe_config(**options)``), score it; returns (figures, details):
    details hold where seed 1000's AbsRel sits (``where_the_error_sits``)."""
    from scdepth_mini.evaluate import evaluate_networks
    from scdepth_mini.train import train
    cfg = recipe_config(**options)
    t0 = time.perf_counter()
    res = train(cfg, progress=True)
    ev = evaluate_networks(res.depth_net, res.pose_net, cfg, frames=40, seed=1000)
    minutes = (time.perf_counter() - t0) / 60  # the budget covers the run and its evaluation
    short, long = score(res.depth_net, cfg, 3), score(res.depth_net, cfg, 3, frames=LONG_FRAMES)
    return {"corridor_abs_rel": round(ev.errors["abs_rel"], 4), "corridor_a1": round(ev.errors["a1"], 4),
            "corridor_scale_std": round(ev.scale_std, 4), "corridor_fitness": round(ev.consistency["fitness"], 4),
            "corridor_minutes": round(minutes, 2), "corridor_steps_per_s": round(cfg.steps / res.seconds, 3),
            "corridor_abs_rel_3_videos": round(short["abs_rel"], 4), "corridor_a1_3_videos": round(short["a1"], 4),
            "corridor_mover_share_3_videos": round(short["mover_share"], 4),
            f"corridor_abs_rel_3_videos_{LONG_FRAMES}_frames": round(long["abs_rel"], 4),
            f"corridor_a1_3_videos_{LONG_FRAMES}_frames": round(long["a1"], 4),
            "corridor_setting": setting(cfg)}, where_the_error_sits(res, cfg)


BASIN_FACTORS = (0.5, 0.7, 0.85, 1.0, 1.2, 1.5, 2.0, 2.5, 3.0)
BASIN_SCALES = (1, 2, 4, 8)  # image sizes 1/k of the training size


def where_the_error_sits(res, cfg) -> dict:
    """Seed 1000's AbsRel cut into the oncoming car and static depth ranges, per frame, and by
    surface (road, walls, buildings, parked cars, the car; surfaces.surface_split), with the share
    of the car's pixels at DepthNet's least depth; the car's bias by its true depth, and its median
    true and predicted depth per frame; the photometric error on the car's pixels as its depth is
    scaled, for the trained networks and for the true depth and poses; and, for the same layout with
    the car parked, that error on its pixels within 4 m at 1/k of the size (heldout.error_split,
    mover_bias_by_depth, mover_depth_by_frame, mover_landscape; book chapter 9 plots them)."""
    from scdepth_mini.data import images_to_tensor, render_for
    from scdepth_mini.inference import predict_depths
    seq = render_for(cfg, 40, 1000)
    pred = predict_depths(res.depth_net, images_to_tensor(seq.images))
    split = error_split(pred, seq.depths, seq.motion_masks)
    rounded = {"abs_rel": round(split["abs_rel"], 4),
               "frames": [{k: round(v, 4) for k, v in f.items()} for f in split["frames"]],
               "parts": [rounded_row(p) for p in split["parts"]]}
    bias = [{**b, "log_bias": round(b["log_bias"], 4)} for b in mover_bias_by_depth(pred, seq.depths, seq.motion_masks)]
    by_frame = [rounded_row(r) for r in mover_depth_by_frame(pred, seq.depths, seq.motion_masks)]
    parked = render_for(cfg, 40, 1000, object_speed=0.0)
    basin = {str(k): mover_landscape(*true_networks(parked), parked, cfg.loss, BASIN_FACTORS, 0.02, k, (0.0, 4.0))
             for k in BASIN_SCALES}
    return {"seed1000_split": rounded, "seed1000_surfaces": [rounded_row(r) for r in surface_split(pred, seq)],
            "car_at_depth_floor": round(depth_floor_share(pred, seq.motion_masks), 4), "car_bias_by_depth": bias,
            "car_depth_by_frame": by_frame,
            "car_landscape": mover_landscape(res.depth_net, res.pose_net, seq, cfg.loss),
            "car_landscape_true": mover_landscape(*true_networks(seq), seq, cfg.loss), "parked_car_basin": basin}


def rounded_row(row: dict) -> dict:
    """A record row with its floats rounded to 4 digits (other values as they are)."""
    return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=RECIPE["steps"])
    ap.add_argument("--train-sequences", type=int, default=RECIPE["train_sequences"],
                    help="training layouts (frames split over them)")
    ap.add_argument("--lr", type=float, default=RECIPE["lr"], help="Adam learning rate")
    ap.add_argument("--pose-lr", type=float, default=RECIPE["pose_lr"], help="PoseNet's learning rate (0: the same as --lr)")
    ap.add_argument("--num-scales", type=int, default=RECIPE["num_scales"], help="loss scales (1: the release's single scale)")
    ap.add_argument("--pose-cycle", type=float, default=RECIPE["pose_cycle"],
                    help="weight of the pose-cycle term (not in the paper; 0: off)")
    ap.add_argument("--ema", type=float, default=RECIPE["ema"],
                    help="decay of the moving average of the weights (not in the paper; 0: off)")
    ap.add_argument("--pyramid", action=argparse.BooleanOptionalAction, default=RECIPE["pyramid"],
                    help="coarser loss scales at their own size, images downsampled (LossConfig.pyramid; not the "
                         "release, which upsamples them: --no-pyramid)")
    ap.add_argument("--size", type=parse_size, metavar="HxW", default=RECIPE["size"],
                    help="HxW of training and evaluation, multiples of 32 (the ablation: 64x224)")
    ap.add_argument("--init-depth", type=float, default=RECIPE["init_depth"],
                    help="DepthNet's depth at initialisation (TrainConfig.init_depth; not the release; default: about 0.2)")
    ap.add_argument("--auto-mask", action=argparse.BooleanOptionalAction, default=RECIPE["auto_mask"],
                    help="the auto-mask M_a (Eq. 8; off by default, against the release: book chapter 9)")
    ap.add_argument("--batch-size", type=int, default=RECIPE["batch_size"], help="snippets per step (the ablation: 4)")
    ap.add_argument("--half-res-decoder", action=argparse.BooleanOptionalAction, default=RECIPE["half_res_decoder"],
                    help="DepthNet's decoder stops at half size (TrainConfig.half_res_decoder; not the release)")
    ap.add_argument("--antialias", action="store_true",
                    help="area-sampled pixels in every render, training and held-out (TrainConfig.antialias)")
    ap.add_argument("--pose-refine", type=int, default=RECIPE["pose_refine"],
                    help="Gauss-Newton steps on each PoseNet pose before the loss (TrainConfig.pose_refine; 0: off)")
    ap.add_argument("--pose-refine-stride", type=int, default=RECIPE["pose_refine_stride"],
                    help="the refinement fits every S-th pixel along each axis (TrainConfig.pose_refine_stride)")
    ap.add_argument("--stack-frames", action=argparse.BooleanOptionalAction, default=RECIPE["stack_frames"],
                    help="one call of each network a step on the frames stacked, BatchNorm per frame (TrainConfig.stack_frames; "
                         "the separate calls' computation, faster; --no-stack-frames: the release's separate calls)")
    ap.add_argument("--pose-passes", type=int, choices=(1, 2), default=RECIPE["pose_passes"],
                    help="PoseNet passes per pair (TrainConfig.pose_passes): 2 both ways (the release), 1 one way and "
                         "the reverse pose its inverse (not the release; probed, not adopted)")
    ap.add_argument("--floating-mask", dest="floating_margin", type=float, default=RECIPE["floating_margin"],
                    metavar="MARGIN", help="drop the pixels that float above the ground beneath them by more than MARGIN "
                                           "in log depth (LossConfig.floating_margin; not in the paper; 0: off)")
    ap.add_argument("--floating-start", type=int, default=RECIPE["floating_start"],
                    help="the first step that drops floating pixels (TrainConfig.floating_start)")
    ap.add_argument("--late-ssim-start", type=int, default=RECIPE["late_ssim_start"], metavar="STEP",
                    help="from this step on SSIM's weight in Eq. 2 is --late-ssim-weight (TrainConfig.late_ssim_start; "
                         "not in the paper; -1: never)")
    ap.add_argument("--late-ssim-weight", type=float, default=RECIPE["late_ssim_weight"], metavar="W",
                    help="that weight (TrainConfig.late_ssim_weight; 0: L1 alone)")
    ap.add_argument("--contact", type=float, default=RECIPE["contact"], metavar="W",
                    help="weight of the ground-contact term pulling floating pixels onto the ground beneath them "
                         "(LossConfig.w_contact; not in the paper; 0: off, and off with --floating-mask 0)")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    figures, details = corridor_run(**{**{k: getattr(args, k) for k in RECIPE}, "pose_lr": args.pose_lr or None,
                                       "floating_margin": args.floating_margin or None,
                                       "contact": args.contact if args.floating_margin else 0.0,
                                       "late_ssim_start": None if args.late_ssim_start < 0 else args.late_ssim_start})
    print(figures)
    figures["_meta"] = {"title": "Corridor from scratch, 2 CPU threads",
                        "targets": {"corridor_abs_rel": "≤ 0.08", "corridor_a1": "≥ 0.93", "corridor_minutes": "≤ 10"},
                        "details": details}
    write_figures("corridor", figures)


if __name__ == "__main__":
    sys.exit(main())
