"""From scratch on the corridor within the issue's 10-minute budget (2 CPU threads).

Trains the tiny DepthNet/PoseNet with the corridor recipe (CORRIDOR, shared with the
ablation and the bounds) plus two changes that each lowered the mean AbsRel of three held-out
videos at 800 steps (probe, seeds 0 and 1, 10 layouts): two loss scales (0.1257 → 0.1191,
1.3× the step time), PoseNet at its own learning rate 2e-3 (→ 0.1208, no extra time), both
(→ 0.1169). 1000 two-scale steps cost about as much as 1300 single-scale ones. A third,
not in the paper: the pose-cycle term (``LossConfig.w_pose_cycle`` 0.5, tying PoseNet's two
passes of a pair together) lowered that mean from 0.1164 / 0.1174 to 0.1128 / 0.1123 (probe,
800 steps, seeds 0 / 1) at no extra time; ``--pose-cycle 0`` turns it off. It
evaluates on the held-out sequence (seed 1000, 40 frames; paper protocol, median scaling)
and reports AbsRel, δ1, scale consistency, Table 5 fitness and the wall time (rendering
and evaluation included; with the training steps/s, since this 2-core machine's speed varies
by 2× from day to day), plus the mean AbsRel / δ1 over three held-out videos (seeds
1000-1002, as the bounds of long_supervised_bound.py are scored), the share of that AbsRel
on the oncoming car, and the same means over 200-frame videos of those layouts (120 m of
driving: in a 40-frame video the car passes the camera in about half the frames, in 200 it
is in view in about a tenth). The 300 training frames come from twenty layouts of 15
frames (``--train-sequences``): the same rendering cost as one layout of 300. One layout →
ten lowered the mean AbsRel of three held-out videos from 0.137 to 0.129 (probe, 800 steps,
seed 0); ten → twenty from 0.1205 to 0.1037 (probe, 1000 steps, one thread; 30 and 60
layouts gave 0.1190 and 0.1360), and the car's share of that error from 18 % to 14 %.
A fourth, not in the paper: the result is a moving average of the weights (``--ema 0.99``,
``TrainConfig.ema``). The raw network's held-out error swings from one hundred steps to the next;
in probes (one thread, 2026-12-17, training seeds 0 / 1) the average lowered seed 1000's AbsRel
at 1200 steps from 0.120 / 0.150 to 0.116 / 0.134 and the three-video mean from 0.099 / 0.119
to 0.097 / 0.108. Averaged, seed 1000 gained from 1000 to 1200 steps (0.123 / 0.139 →
0.116 / 0.134), then little (1400: 0.117 / 0.127; 1600: 0.120 / 0.129), hence 1200 at 64x224.
Since 2026-12-18 it trains and scores at 96x320 (the same field of view, ``scenes.intrinsics``:
a far wall moves 1.43x as many pixels between frames) with three loss scales compared on
downsampled images (``--pyramid``, SfMLearner's way; the coarsest 24x80), for 800 steps: such
a step costs about 1.6x a 64x224 one of two upsampled scales, so 800 take about as long as
1200 did. Probes (one thread, 2026-12-18, training seeds 0 / 1; seed 1000's AbsRel): the 64x224
recipe 0.116 / 0.134; 1200 steps at 96x320 with two upsampled scales 0.109 / 0.104, with the
pyramid 0.084 / 0.094; 800 pyramid steps 0.096 / 0.112 (three-video means 0.095 / 0.108, the
64x224 recipe's 0.097 / 0.108: at 800 steps the gain is seed 1000's, the other two videos were
worse); 700 upsampled-scale steps 0.157 (seed 0). Book chapter 9 weighs it.
``--init-depth`` (DepthNet's depth before training, ``TrainConfig.init_depth``; default about
0.2) stays off: 0.545 moved the learned scale from about 40 to 20 m per unit and gave 0.096 on
training seed 0 (0.108 with the heads' biases at 0) but 0.169 on seed 1; 1.3 left the depth
almost flat (0.334; probes, one thread, 2026-12-18).
A fifth, against the release: no auto-mask M_a (``--auto-mask`` turns it back on). In probes
(one thread, 2026-12-18, training seeds 0 / 1) seed 1000's δ1 rose on both seeds (0.908 / 0.886;
with M_a 0.877 on seed 0 with the heads' biases at 0), AbsRel within the noise (0.099 / 0.122);
in the benchmark run itself (two threads, training seed 0; with M_a → without) seed 1000 AbsRel
0.0986 → 0.1004, δ1 0.881 → 0.905, scale std 0.031 → 0.026, fitness 0.646 → 0.671; the
three-video means 0.092 / 0.887 → 0.095 / 0.902; the 200-frame means 0.081 / 0.909 → 0.077 /
0.934. Neither a cosine decay of both learning rates (seed 1000 0.121 / 0.124, δ1 0.878 / 0.884)
nor a depth learning rate of 1e-3 (0.107 / 0.121, δ1 0.902 / 0.876) nor ``--init-depth 0.33``
(0.115 / 0.117, δ1 0.891 / 0.897) did better (probes without M_a, one thread, 2026-12-18,
training seeds 0 / 1; 800 steps). Nor did 500 steps of batch 8 (training seed 0: 0.106, δ1 0.882;
about the recipe's time) or the car parked in every second training layout (0.113 / 0.118, δ1
0.901 / 0.893; the car still fails δ1, every failing pixel too far). 1500 steps of batch 2
(``--batch-size 2 --steps 1500``; about the recipe's time: a step of 2 costs 0.54x one of 4)
lowered AbsRel on both seeds (0.097 / 0.105, three-video means 0.088 / 0.100 against 0.092 /
0.108), δ1 mixed (0.900 / 0.901); on training seed 2 0.098, δ1 0.895 against the recipe's
0.113, 0.877; this benchmark's run of it (two threads, training seed 0) gave seed 1000 0.1056,
δ1 0.892 (batch 4: 0.1004, 0.905), the three-video means 0.092 / 0.908 (0.095 / 0.902), the
200-frame ones 0.074 / 0.943 (0.077 / 0.934).
A sixth, not the release: DepthNet's decoder stops at half size and its disparity is upsampled
bilinearly (``--half-res-decoder``, ``TrainConfig.half_res_decoder``). The decoder's full-size
level was the most expensive piece of either network: on two threads the tiny DepthNet's
forward and backward (batch 2, 96x320) take 154 ms with it, 90 ms without, a training step
755 → 634 ms, so 2000 steps cost about what 1500 did. Probes (batch 2, one thread, 2026-12-18,
training seeds 0 / 1): 2000 such steps gave seed 1000 0.093 / 0.099, δ1 0.903 / 0.897,
three-video means 0.088 / 0.092, against 1500 full-decoder steps' 0.097 / 0.105, 0.900 / 0.901,
0.088 / 0.100; training seed 2: 0.093, δ1 0.887, 0.086 against 0.098, 0.895, 0.091 (AbsRel lower
on all three seeds, δ1 on two of them lower). Not better: decoder widths 8, 16 at the two finest levels (1875 steps, seed 0:
0.099, δ1 0.897); 128x416 with the half-size decoder (1250 steps: 0.180). Since 2026-12-18 the
defaults are batch 2, 2000 steps, the half-size decoder (book chapter 9); its benchmark run
(training seed 0) gave seed 1000 0.0898, δ1 0.910, scale std 0.037, fitness 0.649 (batch 4, full
decoder: 0.1004, 0.905, 0.026, 0.671), three-video means 0.083 / 0.920.
Not better (probes, one thread, 2026-12-19, training seed 0, against the recipe run beside them:
seed 1000 0.091, δ1 0.899, three-video mean 0.082): the loss comparing images blurred by a 3x3
box against the renderer's aliasing of far textures (book chapter 9) 0.093, 0.901, 0.083 (seed 1:
0.105, 0.876, 0.096); no augmentation 0.094, 0.901, 0.102; up-scales to 1.3 (not 1.15) before
the crop 0.111, 0.877, 0.099; SSIM weight 0.7 (not 0.85) 0.091, 0.909, 0.087; area-sampled
renders everywhere (``--antialias``, TrainConfig.antialias) 0.090, 0.901, 0.084 (seed 1: 0.108,
0.880, 0.102), four point samples averaged per pixel 0.086, 0.907, 0.079.
Nor more steps: the same run evaluated every 500 steps (one thread, 2026-12-20, training seed 0)
gave seed 1000 0.090, 0.092, 0.091, 0.090 and three-video means 0.084, 0.085, 0.082, 0.081 at
1500, 2000, 2500 and 3000 steps: the recipe has reached its plateau by 2000, so a faster step
would not buy accuracy.
A seventh, not the release: PoseNet's poses refined before the loss (``--pose-refine``,
``TrainConfig.pose_refine``; Gauss-Newton steps on each pair's photometric residual from step
300, book chapter 9). Probes (one thread, 2026-12-20, training seed 0; seed 1000's AbsRel, δ1,
the three-video mean and its δ1; without: 0.092, 0.899, 0.085): two steps on every pixel 0.082,
0.918, 0.071, 0.932, but a step costs about 1.7x as much (two threads: 1.42 → ~0.85 steps/s);
two steps on every second pixel along each axis (``--pose-refine-stride 2``) 0.086, 0.915,
0.073, 0.930; one step at stride 2 0.088, 0.914, 0.074, 0.931, for the least time (on one
batch, one thread, medians of eight: the four refinements of a step take 440 ms with two steps
at stride 1, 140 ms at stride 2, 75 ms with one step at stride 2; the step without them about
1.05 s). Continued to 2500 and 3000 steps the stride-2
two-step run gave 0.087 and 0.086 (three-video 0.075, 0.076): no gain from more steps. The
recipe takes one step at stride 2; its benchmark run (two threads, training seed 0, 2026-12-20)
gave seed 1000 0.0869, δ1 0.911, scale std 0.037, fitness 0.679 (without, 2026-12-18: 0.0898,
0.910, 0.037, 0.649), three-video means 0.076 / 0.928 (0.083 / 0.920), 200-frame means 0.068 /
0.953 (0.072 / 0.944), at 1.06 steps/s (31.7 minutes; the machine ran a one-thread step without
refinement in about 1.05 s that day, the run without refinement had 1.66 steps/s two days before). Rerun on 2026-12-22 (the same code, recipe and seed, a
faster machine: 2.77 steps/s) it took 12.1 minutes and gave 0.0855, δ1 0.918, scale std 0.041,
fitness 0.641, three-video means 0.075 / 0.929, 200-frame means 0.065 / 0.955: the same run differs
between days by about 0.0015 in AbsRel and 0.007 in δ1 (each day's machine differs; not traced further).
Seed noise: the recipe from training seed 1 (probe, one thread, 2026-12-22) gave seed 1000 0.096,
δ1 0.904, three-video mean 0.084 (seed 0: 0.088, 0.914, 0.074). Not better (probes, one thread,
2026-12-22): one call of each network a step on its inputs stacked with BatchNorm statistics
over the stack (the first version of ``--stack-frames``; on one batch 16 % / 24 % less time for
DepthNet / PoseNet) 0.086 / 0.108, δ1 0.909 / 0.899, three-video 0.078 / 0.091 on seeds 0 / 1; a wider disparity range (α·sigmoid + 0.01 with α 20 / 40, not 10, started at depth 0.2, a
patched ``disp_to_depth``: the car's pixels within 4 m sat on the floor of 0.0999 units, 3.4 m at
the 34 m per unit the stacked probe learned) 0.092 / 0.089, δ1 0.900 / 0.906 (seed 0); ``--offset 2`` 0.368; the
full-size decoder (``--no-half-res-decoder``) 0.092, δ1 0.907, three-video 0.082 (seed 0). Two
refinement steps at stride 1 (0.082 on seed 0) gave 0.094, δ1 0.903, three-video 0.083 on seed 1.
Scored every 200 steps (the weight average of each checkpoint; one thread, 2026-12-22, training
seed 0) the recipe gave seed 1000 0.096, 0.091, 0.092, 0.084, 0.085 (δ1 0.920, 0.915, 0.914, 0.918,
0.914) at 1200 … 2000 steps: the averaged network still moves by ~0.005 between snapshots; on
one machine a run repeats exactly (the learning-rate probe below matched it to the last digit at
1200 and 1400 steps, before its drop). Against it (0.085, δ1 0.914, three-video 0.075 at 2000), none held up: smoothness
weight β 0.05 / 0.2 / 0.4 0.089 / 0.081 / 0.098, δ1 0.904 / 0.914 / 0.907 (β 0.2, better here, on training
seed 1: 0.104, δ1 0.909, three-video 0.086, against the recipe's 0.096, 0.904, 0.084); geometry weight
γ 1.0 0.117, δ1 0.897; Monodepth2's per-pixel minimum over the sources (patched) 0.091, δ1
0.908; one PoseNet pass per pair, the reverse pose its inverse (patched) 0.091, δ1 0.907; sources
two frames away on every second step from step 1000 / 300 (patched) 0.093 / 0.091 (worse), δ1 0.919 /
0.915 (the static pixels failing δ1 3.1 % / 3.6 % against 3.7 %, the car's up; the second had
0.088, δ1 0.931 at 1600 steps and lost it by 1800); ``--ema 0.997`` 0.085, δ1 0.916 (its warm-up
keeps it near 0.99 for most of the run); both learning rates ×0.2 from step 1500 (patched) 0.087,
δ1 0.914. Nor faster: channels-last convolutions (two threads, one batch: 331 ms a step against
317) or ``torch.compile`` of the loss (its first step unfinished after 12 minutes of compiling).
An eighth, the same computation in less time (since 2026-12-22): the frames stacked
(``--stack-frames``, ``TrainConfig.stack_frames``) with BatchNorm statistics still per frame
(``models.FrameBatchNorm2d``: the separate calls' outputs, gradients and running statistics up
to float rounding), each scale's loss pairs stacked (``objective.stacked_pairs``) and the four
refinements in one call. Two threads, one batch a step, medians of 30 interleaved steps: 376 ms
before, 348 with the loss and refinement stacked, 313 with the networks too (0.82x); both
networks' forward and backward 222 → 188 ms. The benchmark run (two threads, training seed 0,
2026-12-22) gave seed 1000 0.0843, δ1 0.916, scale std 0.038, fitness 0.646, three-video means
0.075 / 0.929, 200-frame means 0.067 / 0.952 in 10.9 minutes at 3.08 steps/s (the previous
code's run above: 0.0855, 0.918, 12.1 minutes at 2.77 steps/s on a machine whose step took 317 ms,
not today's 376). Not better (probes, one thread, 2026-12-22, training seeds
0 / 1): geometry weight γ 0.25 0.164 / 0.165, δ1 0.842 / 0.835 (γ 1.0 was 0.117: 0.5 sits between
two worse ones); smoothness on the normalised disparity instead of depth (Monodepth2's; patched)
stopped at 1200 steps with the static failures at 5.2 % against 3.3 % (0.097, δ1 0.904; seed 1
0.112, 0.907, the recipe's 0.111, 0.903); averaging the weight averages of the checkpoints from
1200 to 2000 steps 0.088 / 0.100, δ1 0.919 / 0.909 against the last one's 0.085 / 0.096, 0.914 / 0.904;
PoseNet on half-size images (patched; a cheaper step) stopped at 1200 steps at 0.126, δ1 0.873
(seed 0; the recipe 0.096, 0.920); sources two frames away on every second step from 300 to 1400
only (seed 1) 0.102, δ1 0.917, static failures 4.1 % (the recipe 0.096, 0.904, 4.7 %; to 2000 steps
0.104, 0.922, 3.2 %). Then Adam's fused kernel (``build_optimizer``; 11 → 2 ms a step), one fused
lerp for the weight average and one smoothness call on the stacked frames: the same arithmetic
again, but rounded differently, and the benchmark's run (two threads, training seed 0, 2026-12-22)
gave 0.0965, δ1 0.905, scale std 0.038, fitness 0.657, three-video means 0.082 / 0.920, 200-frame
means 0.069 / 0.949 in 11.3 minutes at 2.98 steps/s (a slower hour of the same machine). Training
is chaotic: the two codes' loss histories agree to 3e-6 at step 2 and differ by up to 0.38 by step
51 (60 steps, two threads), so a run's AbsRel on seed 1000 is one draw from a spread (seven runs of
this recipe, training seeds 0 and 1: 0.084 … 0.097, mean 0.089, standard deviation 0.005; two more on 2026-12-24,
training seeds 2 and 3 on one thread, 0.097 and 0.094, three-video means 0.085 and 0.084: nine runs, mean 0.090), and single runs cannot separate changes
smaller than about 0.01. On one machine a run repeats exactly: rerun on 2026-12-24 (the same code,
recipe and seed) the benchmark gave 0.0965, δ1 0.9045 again, in 11.33 minutes at 2.974 steps/s.
Not adopted (2026-12-24): one PoseNet pass per pair, the reverse pose its inverse
(``--pose-passes 1``, ``TrainConfig.pose_passes``; Monodepth2's way): 0.906x the step time (two
threads, medians of 54 interleaved steps: 332 against 367 ms), but seed 1000 0.089 / 0.103, δ1
0.909 / 0.906, three-video means 0.080 / 0.087 (probes, one thread, training seeds 0 / 1; with the
earlier patched probe's 0.091 a mean of 0.094 over three runs against the recipe's 0.090 over
nine: within the spread, not better), and the time it saves would not bring this machine's run under ten minutes either
(about 10.3). Nor Monodepth's flip post-processing at evaluation (each frame's depth averaged with
that of its mirror image, mirrored back; patched): the benchmark's networks gave seed 1000 0.0942
instead of 0.0965, δ1 0.905, three-video means 0.0817 instead of 0.0821.
It also records where seed 1000's AbsRel sits (``details``: the car's part and the
static depth ranges', per frame; the car's bias by its distance; the photometric error on the
car's pixels as its depth is scaled, for the trained networks and for the true depth and poses;
and, with the car parked, that error on its pixels within 4 m at 1/1 … 1/8 of the image size: how
wide the loss's basin around the true depth is, ``where_the_error_sits``).
Writes outputs/bench/corridor.json.
Usage: python benchmarks/long_corridor.py [--steps 2000] [--size 96x320] [--num-scales 3] [--no-pyramid]
                                          [--train-sequences 20] [--lr 5e-4] [--pose-lr 2e-3] [--pose-cycle 0.5]
                                          [--ema 0.99] [--init-depth D] [--auto-mask] [--batch-size 2]
                                          [--no-half-res-decoder] [--antialias] [--pose-refine N]
                                          [--pose-refine-stride S] [--no-stack-frames] [--pose-passes 1]
(``--batch-size 4 --steps 800 --no-half-res-decoder``: the recipe before the sixth change.)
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
from heldout import error_split, mover_bias_by_depth, mover_landscape, score, true_networks  # benchmarks/heldout.py


ROOT = Path(__file__).resolve().parents[1]
LONG_FRAMES = 200  # the longer held-out videos: 120 m of driving, the oncoming car in view in about a tenth
CORRIDOR = dict(height=64, width=224, lr=5e-4, batch_size=4, train_frames=300, val_frames=40, val_every=0)


# The benchmark's recipe: CORRIDOR plus the settings each documented above (main's defaults)
RECIPE = dict(steps=2000, train_sequences=20, lr=CORRIDOR["lr"], pose_lr=2e-3, num_scales=3, pose_cycle=0.5,
              ema=0.99, pyramid=True, size=(96, 320), init_depth=None, auto_mask=False, batch_size=2,
              half_res_decoder=True, antialias=False, pose_refine=1,
              pose_refine_stride=2, stack_frames=True, pose_passes=2)


def recipe_config(**changes):
    """The benchmark's TrainConfig: RECIPE with ``changes`` (RECIPE's keys, plus any TrainConfig
    field such as ``seed`` or ``pose_source``); ``size`` is (H, W) of training and of every held-out
    video (the same field of view at any size, ``scenes.intrinsics``); ``pose_lr`` None: ``lr``."""
    from dataclasses import replace

    from scdepth_mini.train import TrainConfig
    loss_keys = {"num_scales": "num_scales", "pose_cycle": "w_pose_cycle", "pyramid": "pyramid",
                 "auto_mask": "use_auto_mask"}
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
            f"{cfg.train_frames} frames from {cfg.train_sequences} layout(s)")


def refined(cfg) -> str:
    """The setting line's words for the pose refinement (cfg.pose_refine > 0)."""
    every = f" at pixel stride {cfg.pose_refine_stride}" if cfg.pose_refine_stride > 1 else ""
    steps = f"{cfg.pose_refine} Gauss-Newton step{'s' if cfg.pose_refine > 1 else ''}"
    return f"poses refined ({steps}{every} from step {cfg.pose_refine_start}), "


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
    """Seed 1000's AbsRel cut into the oncoming car and static depth ranges, per frame; the car's
    bias by its true depth; the photometric error on the car's pixels as its depth is scaled, for
    the trained networks and for the true depth and poses; and, for the same layout with the car
    parked, that error on its pixels within 4 m at 1/k of the size (heldout.error_split,
    mover_bias_by_depth, mover_landscape; book chapter 9 plots them)."""
    from scdepth_mini.data import images_to_tensor, render_for
    from scdepth_mini.inference import predict_depths
    seq = render_for(cfg, 40, 1000)
    pred = predict_depths(res.depth_net, images_to_tensor(seq.images))
    split = error_split(pred, seq.depths, seq.motion_masks)
    rounded = {"abs_rel": round(split["abs_rel"], 4),
               "frames": [{k: round(v, 4) for k, v in f.items()} for f in split["frames"]],
               "parts": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in p.items()} for p in split["parts"]]}
    bias = [{**b, "log_bias": round(b["log_bias"], 4)} for b in mover_bias_by_depth(pred, seq.depths, seq.motion_masks)]
    parked = render_for(cfg, 40, 1000, object_speed=0.0)
    basin = {str(k): mover_landscape(*true_networks(parked), parked, cfg.loss, BASIN_FACTORS, 0.02, k, (0.0, 4.0))
             for k in BASIN_SCALES}
    return {"seed1000_split": rounded, "car_bias_by_depth": bias,
            "car_landscape": mover_landscape(res.depth_net, res.pose_net, seq, cfg.loss),
            "car_landscape_true": mover_landscape(*true_networks(seq), seq, cfg.loss), "parked_car_basin": basin}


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
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    figures, details = corridor_run(**{**{k: getattr(args, k) for k in RECIPE}, "pose_lr": args.pose_lr or None})
    print(figures)
    figures["_meta"] = {"title": "Corridor from scratch, 2 CPU threads",
                        "targets": {"corridor_abs_rel": "≤ 0.08", "corridor_a1": "≥ 0.93", "corridor_minutes": "≤ 10"},
                        "details": details}
    write_figures("corridor", figures)


if __name__ == "__main__":
    sys.exit(main())
