"""Training throughput and DepthNet inference speed (2 CPU threads).

Figures:
  steps_per_s_<preset>        optimiser steps per second (median over timed steps) of the
                              cpu-tiny and cpu-small presets
  depthnet_<enc>_fps_128x416  DepthNet inference frames/s at 128x416, batch 1 (eval mode)
Writes outputs/bench/train.json. The from-scratch accuracy runs are long_corridor.py and
long_ablation.py (``make bench-long``).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch
from figures import write_figures  # benchmarks/figures.py (the script's own folder)


ROOT = Path(__file__).resolve().parents[1]


def steps_per_second(preset: str, timed: int = 5) -> float:
    from scdepth_mini.data.snippets import collate
    from scdepth_mini.train import SnippetModel, TrainConfig, batch_indices, build_networks, train_step, training_datasets
    cfg = TrainConfig.preset(preset, train_frames=12, val_frames=2)
    device = torch.device("cpu")
    model = SnippetModel(*build_networks(cfg, device))
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    data, _ = training_datasets(cfg)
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


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.parse_args(argv)
    torch.set_num_threads(2)
    figures = {}
    for preset in ("cpu-tiny", "cpu-small"):
        figures[f"steps_per_s_{preset}"] = round(steps_per_second(preset), 2)
        print(f"{preset}: {figures[f'steps_per_s_{preset}']} steps/s", flush=True)
    for enc in ("tiny", "resnet18"):
        figures[f"depthnet_{enc}_fps_128x416"] = round(inference_fps(enc), 1)
        print(f"DepthNet {enc} 128x416: {figures[f'depthnet_{enc}_fps_128x416']} frames/s", flush=True)
    figures["_meta"] = {"title": "Training and inference speed, 2 CPU threads"}
    write_figures("train", figures)


if __name__ == "__main__":
    sys.exit(main())
