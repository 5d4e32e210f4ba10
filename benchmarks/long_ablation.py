"""The paper's Table 2 (loss and mask ablation) and Table 5 (depth consistency) in miniature.

Every variant trains from scratch on the corridor with the same budget (steps, size, lr) for
each seed, then is evaluated on the same held-out sequence: AbsRel and δ1 (paper protocol,
median scaling), the per-frame scale ratios' std(ratio / median), Table 5's registration
fitness, and the wall time. One held-out video is a noisy judge (a layout whose oncoming
mover comes close costs AbsRel by itself), so every run is scored on several held-out videos
(seeds 1000, 1001, …) and averaged. Prints a table of means over seeds (and the spread), writes
outputs/bench/ablation.json with the means and every run's figures. This is long: 7 variants ×
seeds × the budget (default 2 seeds × 800 steps at 64×224 ≈ 90 minutes on 2 cores; `make bench-long`).

The JSON is rewritten after every run; `--resume LOG` reuses the runs a stopped run printed, and
a subset of `--variants` keeps the last record's other variants (same settings only).

Usage: python benchmarks/long_ablation.py [--seeds 2] [--steps 800] [--eval-videos 3] [--variants full baseline ...]
       [--resume LOG]
"""
from __future__ import annotations

import argparse
import re
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import torch
from scdepth_mini.cli.args import parse_size
from scdepth_mini.objective import TABLE2_VARIANTS
from figures import previous_details, write_figures  # benchmarks/figures.py (the script's own folder)
from long_corridor import CORRIDOR  # the corridor recipe (size, lr, batch, frames), one version


VARIANTS = TABLE2_VARIANTS  # scdepth_mini.objective: Table 2's rows, then NCC and multi-scale


RUN_LINE = re.compile(r"^  (?P<variant>.+) seed (?P<seed>\d+): (?P<figures>.+)$")  # what run_line() prints


def run_line(variant: str, seed: int, figures: dict) -> str:
    """The log line of one finished run (read back by read_log)."""
    return f"  {variant} seed {seed}: " + "  ".join(f"{k} {v:.4f}" for k, v in figures.items())


def run(variant: str, seed: int, steps: int, size: tuple[int, int], eval_videos: int) -> dict:
    """Train one variant with one seed; its figures averaged over ``eval_videos`` held-out videos."""
    from scdepth_mini.evaluate import evaluate_networks
    from scdepth_mini.train import TrainConfig, train
    base = TrainConfig.preset("cpu-small", **{**CORRIDOR, "height": size[0], "width": size[1], "steps": steps,
                                              "seed": seed})
    cfg = replace(base, loss=base.loss.with_(**VARIANTS[variant]))
    t0 = time.perf_counter()
    res = train(cfg, progress=False)
    minutes = (time.perf_counter() - t0) / 60
    evs = [evaluate_networks(res.depth_net, res.pose_net, cfg, frames=40, seed=1000 + k) for k in range(eval_videos)]
    out = {"abs_rel": statistics.mean(ev.errors["abs_rel"] for ev in evs),
           "a1": statistics.mean(ev.errors["a1"] for ev in evs),
           "scale_std": statistics.mean(ev.scale_std for ev in evs),
           "fitness": statistics.mean(ev.consistency["fitness"] for ev in evs), "minutes": minutes}
    print(run_line(variant, seed, out), flush=True)
    return out


def read_log(path: Path, header: str) -> dict:
    """Runs already measured, from a log this script printed: {(variant, seed): figures}.
    A log whose settings line differs from ``header`` is refused (its runs would not compare)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    settings = [ln for ln in lines if ln.startswith("long_ablation settings:")]
    if settings and settings[0] != header:
        raise SystemExit(f"--resume {path}: its runs used {settings[0]!r}, not {header!r}")
    if not settings:
        print(f"--resume {path}: no settings line; assuming its runs used {header!r}", flush=True)
    done = {}
    for line in lines:
        m = RUN_LINE.match(line)
        if m and m["variant"] in VARIANTS:
            values = m["figures"].split()
            done[(m["variant"], int(m["seed"]))] = {k: float(v) for k, v in zip(values[::2], values[1::2])}
    return done


def summary(per_run: dict, seeds: int, title: str, header: str) -> dict:
    """Figures (means over seeds) of the variants with every seed done, plus every run under details."""
    figures = {}
    for variant, runs in per_run.items():
        if len(runs) == seeds:
            for k in ("abs_rel", "a1", "scale_std", "fitness", "minutes"):
                figures[f"{variant} {k}"] = round(statistics.mean(r[k] for r in runs), 4)
    figures["_meta"] = {"title": title, "details": {"settings": header, "runs": per_run}}
    return figures


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--steps", type=int, default=800)
    ap.add_argument("--size", type=parse_size, default=(CORRIDOR["height"], CORRIDOR["width"]), metavar="HxW")
    ap.add_argument("--eval-videos", type=int, default=3, help="held-out videos (seeds 1000, 1001, …) per run")
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--resume", type=Path, default=None,
                    help="a log of an earlier run of this script: its finished runs are reused, not retrained")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    size = args.size
    header = f"long_ablation settings: steps={args.steps} size={size[0]}x{size[1]} eval_videos={args.eval_videos}"
    print(header, flush=True)
    done = read_log(args.resume, header) if args.resume else {}
    title = (f"Ablation (Table 2 / 5 in miniature), corridor {size[0]}x{size[1]}, {args.steps} steps, {args.seeds} seeds, "
             f"means over seeds of {args.eval_videos} held-out videos each")
    previous = previous_details("ablation")  # a subset of variants keeps the other variants' runs
    per_run: dict = {v: r for v, r in previous.get("runs", {}).items()
                     if previous.get("settings") == header and v not in args.variants}
    for variant in args.variants:
        for seed in range(args.seeds):
            r = done.get((variant, seed))
            if r is None:
                r = {k: round(v, 4) for k, v in run(variant, seed, args.steps, size, args.eval_videos).items()}
            else:
                print(run_line(variant, seed, r), flush=True)  # the new log is complete too
            per_run.setdefault(variant, []).append(r)
            write_figures("ablation", summary(per_run, args.seeds, title, header))  # after every run: nothing is lost
        runs = per_run[variant]
        mean = {k: statistics.mean(r[k] for r in runs) for k in runs[0]}
        half = (max(r["abs_rel"] for r in runs) - min(r["abs_rel"] for r in runs)) / 2
        print(f"{variant:<18} AbsRel {mean['abs_rel']:.4f} ±{half:.4f}  δ1 {mean['a1']:.4f}  "
              f"scale std {mean['scale_std']:.4f}  fitness {mean['fitness']:.3f}  {mean['minutes']:.1f} min/run",
              flush=True)


if __name__ == "__main__":
    sys.exit(main())
