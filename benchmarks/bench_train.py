"""Training throughput, DepthNet inference speed, and a from-scratch corridor run.

Figures (2 CPU threads):
  steps_per_s_<preset>        optimiser steps per second (median over timed steps) of the
                              cpu-tiny and cpu-small presets
  depthnet_<enc>_fps_128x416  DepthNet inference frames/s at 128x416, batch 1 (eval mode)
  corridor_*                  a from-scratch run on the corridor scene (the issue's "at most
                              10 minutes" target): AbsRel and δ1 (paper protocol, median
                              scaling) on a held-out sequence, and the wall time
Writes outputs/bench/train.json. ``--quick`` skips the corridor run.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = dict(height=64, width=224, steps=1500, lr=5e-4, batch_size=4, train_frames=300, val_frames=40,
                val_every=0)


def steps_per_second(preset: str, timed: int = 5) -> float:
    from scdepth_mini.data.snippets import collate
    from scdepth_mini.train import SnippetModel, TrainConfig, batch_indices, build_networks, datasets, train_step
    cfg = TrainConfig.preset(preset, train_frames=12, val_frames=2)
    device = torch.device("cpu")
    model = SnippetModel(*build_networks(cfg, device))
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    data, _ = datasets(cfg)
    times = []
    for step in range(timed + 1):
        batch = collate([data[i] for i in batch_indices(len(data), cfg.batch_size, 0, step)])
        t0 = time.perf_counter()
        train_step(model, batch, cfg, opt, device)
        times.append(time.perf_counter() - t0)
    return 1 / statistics.median(times[1:])


@torch.no_grad()
def inference_fps(encoder: str, frames: int = 10) -> float:
    from scdepth_mini.models import DepthNet
    net = DepthNet(encoder).eval()
    x = torch.randn(1, 3, 128, 416)
    net(x)
    t0 = time.perf_counter()
    for _ in range(frames):
        net(x)
    return frames / (time.perf_counter() - t0)


def corridor_run(steps: int) -> dict:
    from scdepth_mini.train import TrainConfig, train
    cfg = TrainConfig.preset("cpu-small", **{**CORRIDOR, "steps": steps})
    t0 = time.perf_counter()
    res = train(cfg, progress=True)
    metrics = res.validation[-1][1]
    return {"corridor_abs_rel": round(metrics["abs_rel"], 4), "corridor_a1": round(metrics["a1"], 4),
            "corridor_minutes": round((time.perf_counter() - t0) / 60, 2),
            "corridor_setting": f"{cfg.height}x{cfg.width}, tiny, {steps} steps, lr {cfg.lr}, batch {cfg.batch_size}"}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the from-scratch corridor run")
    ap.add_argument("--steps", type=int, default=CORRIDOR["steps"])
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    figures = {}
    for preset in ("cpu-tiny", "cpu-small"):
        figures[f"steps_per_s_{preset}"] = round(steps_per_second(preset), 2)
        print(f"{preset}: {figures[f'steps_per_s_{preset}']} steps/s", flush=True)
    for enc in ("tiny", "resnet18"):
        figures[f"depthnet_{enc}_fps_128x416"] = round(inference_fps(enc), 1)
        print(f"DepthNet {enc} 128x416: {figures[f'depthnet_{enc}_fps_128x416']} frames/s", flush=True)
    if not args.quick:
        figures.update(corridor_run(args.steps))
        print({k: v for k, v in figures.items() if k.startswith("corridor")})
    figures["_meta"] = {"title": "Training and inference, 2 CPU threads",
                        "targets": {"corridor_abs_rel": "≤ 0.08", "corridor_a1": "≥ 0.93", "corridor_minutes": "≤ 10"}}
    out = ROOT / "outputs" / "bench" / "train.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
