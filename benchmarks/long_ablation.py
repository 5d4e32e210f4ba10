"""The paper's Table 2 (loss and mask ablation) and Table 5 (depth consistency) in miniature.

Every variant trains from scratch on the corridor with the same budget (steps, size, lr) for
each seed, then is evaluated on the same held-out sequence: AbsRel and δ1 (paper protocol,
median scaling), the per-frame scale ratios' std(ratio / median), Table 5's registration
fitness, and the wall time. Prints a table of means over seeds (and the spread), writes
outputs/bench/ablation.json. This is long: 7 variants × seeds × the budget
(default 2 seeds × 800 steps at 64×224 ≈ 70 minutes on 2 cores; `make bench-long`).

Usage: python benchmarks/long_ablation.py [--seeds 2] [--steps 800] [--variants full baseline ...]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import torch
from figures import write_figures  # benchmarks/figures.py (the script's own folder)


ROOT = Path(__file__).resolve().parents[1]
# Table 2's rows (baseline = photometric + smoothness), then the two other ablations
VARIANTS = {
    "baseline": dict(w_geometry=0.0, use_self_mask=False, use_auto_mask=False),
    "+L_G": dict(use_self_mask=False, use_auto_mask=False),
    "+L_G+M_s": dict(use_auto_mask=False),
    "+L_G+M_a": dict(use_self_mask=False),
    "full": dict(),
    "full, NCC": dict(structure="ncc"),
    "full, multi-scale": dict(num_scales=4),
}


def run(variant: str, seed: int, steps: int, size: tuple[int, int]) -> dict:
    from scdepth_mini.evaluate import evaluate_networks
    from scdepth_mini.train import TrainConfig, train
    base = TrainConfig.preset("cpu-small", height=size[0], width=size[1], steps=steps, lr=5e-4, seed=seed,
                              val_every=0)
    cfg = replace(base, loss=base.loss.with_(**VARIANTS[variant]))
    t0 = time.perf_counter()
    res = train(cfg, progress=False)
    minutes = (time.perf_counter() - t0) / 60
    ev = evaluate_networks(res.depth_net, res.pose_net, cfg, frames=40, seed=1000)
    return {"abs_rel": ev.errors["abs_rel"], "a1": ev.errors["a1"], "scale_std": ev.scale_std,
            "fitness": ev.consistency["fitness"], "minutes": minutes}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--steps", type=int, default=800)
    ap.add_argument("--size", default="64x224")
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    size = tuple(int(v) for v in args.size.split("x"))
    figures, rows = {}, []
    for variant in args.variants:
        runs = [run(variant, seed, args.steps, size) for seed in range(args.seeds)]
        mean = {k: statistics.mean(r[k] for r in runs) for k in runs[0]}
        spread = {k: (max(r[k] for r in runs) - min(r[k] for r in runs)) / 2 for k in runs[0]}
        rows.append((variant, mean, spread))
        for k in ("abs_rel", "a1", "scale_std", "fitness", "minutes"):
            figures[f"{variant} {k}"] = round(mean[k], 4)
        print(f"{variant:<18} AbsRel {mean['abs_rel']:.4f} ±{spread['abs_rel']:.4f}  δ1 {mean['a1']:.4f}  "
              f"scale std {mean['scale_std']:.4f}  fitness {mean['fitness']:.3f}  {mean['minutes']:.1f} min/run",
              flush=True)
    figures["_meta"] = {"title": f"Ablation (Table 2 / 5 in miniature), corridor {args.size}, "
                                 f"{args.steps} steps, {args.seeds} seeds, means"}
    write_figures("ablation", figures)


if __name__ == "__main__":
    sys.exit(main())
