"""From scratch on the corridor within the issue's 10-minute budget (2 CPU threads).

Trains the tiny DepthNet/PoseNet with the settings below, evaluates on the held-out
sequence (seed 1000, 40 frames; paper protocol, median scaling) and reports AbsRel, δ1,
scale consistency, Table 5 fitness and the wall time. Writes outputs/bench/corridor.json.
Usage: python benchmarks/long_corridor.py [--steps 1500]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch
from figures import write_figures  # benchmarks/figures.py (the script's own folder)


ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = dict(height=64, width=224, lr=5e-4, batch_size=4, train_frames=300, val_frames=40, val_every=0)


def corridor_run(steps: int) -> dict:
    from scdepth_mini.evaluate import evaluate_networks
    from scdepth_mini.train import TrainConfig, train
    cfg = TrainConfig.preset("cpu-small", **{**CORRIDOR, "steps": steps})
    t0 = time.perf_counter()
    res = train(cfg, progress=True)
    minutes = (time.perf_counter() - t0) / 60
    ev = evaluate_networks(res.depth_net, res.pose_net, cfg, frames=40, seed=1000)
    return {"corridor_abs_rel": round(ev.errors["abs_rel"], 4), "corridor_a1": round(ev.errors["a1"], 4),
            "corridor_scale_std": round(ev.scale_std, 4), "corridor_fitness": round(ev.consistency["fitness"], 4),
            "corridor_minutes": round(minutes, 2),
            "corridor_setting": f"{cfg.height}x{cfg.width}, tiny, {steps} steps, lr {cfg.lr}, batch {cfg.batch_size}"}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1500)
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    figures = corridor_run(args.steps)
    print(figures)
    figures["_meta"] = {"title": "Corridor from scratch, 2 CPU threads",
                        "targets": {"corridor_abs_rel": "≤ 0.08", "corridor_a1": "≥ 0.93", "corridor_minutes": "≤ 10"}}
    write_figures("corridor", figures)


if __name__ == "__main__":
    sys.exit(main())
