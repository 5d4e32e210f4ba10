"""What the corridor benchmark's DepthNet reaches when it is *given* the true depth or poses (bounds).

Self-supervised training can only approach what the same network, size, data and step budget
learn from ground-truth depth. This trains DepthNet alone with the scale-invariant log loss of
Eigen et al. (2014), d = log D̂ − log D over valid pixels, loss = mean(d²) − λ·mean(d)²
(λ = 0.85; the log-scale of D̂ stays free, as in median-scaled evaluation), on the benchmark
recipe's snippets (``long_corridor.recipe_config``: its size, network, batch, layouts, steps and
weight average; their augmented target frames and depths), then scores it exactly as
`long_corridor.py` does: paper protocol, median scaling, on held-out videos seeds 1000, 1001, …
Besides the mean it splits each video's AbsRel into the share from pixels on the moving
object and the rest (the mover is what self-supervision gets wrong; supervision does not).

Second bound: the full self-supervised objective with the *true* ego-motion
(``TrainConfig.pose_source="gt"``; PoseNet is not used), i.e. what the photometric signal
gives DepthNet when the pose is perfect. The gap between it and the PoseNet run is what pose
errors cost; the gap between it and the supervised row is what the photometric loss cost.
The third kind (``posenet``) is that PoseNet run itself, the benchmark's own recipe and budget,
so the three rows form a like-for-like ladder.

The supervised row trains DepthNet at Adam 1e-3 (SUPERVISED_LR), not the recipe's 5e-4: in
probes (2026-12-17; 64x224, 20 layouts, weight average 0.99, one thread) 1e-3 gave seed 1000 an
AbsRel of 0.071 at 1200 steps against 0.091 at 5e-4. Until 2026-12-20 the bounds used the
64x224 recipe of the ablation (1500 steps; its last record is the 2026-12-14 one).

Usage: python benchmarks/long_supervised_bound.py [--steps 2000] [--train-sequences 20] [--eval-videos 3]
           [--kinds supervised "gt poses" posenet]
A run of some kinds keeps the last record's rows of the other kinds when its title (steps,
size, videos) is the same.
Writes outputs/bench/supervised_bound.json. A diagnostic, not a method of the paper.
"""
from __future__ import annotations

import argparse
import sys
import time

import torch
from figures import previous_figures, previous_meta, write_figures  # benchmarks/figures.py (the script's own folder)
from heldout import score  # benchmarks/heldout.py: the held-out videos, scored as long_corridor.py scores them
from long_corridor import RECIPE, recipe_config, rounded_row  # the benchmark's recipe, one version
from surfaces import surface_split  # benchmarks/surfaces.py

LAMBDA = 0.85  # Eigen et al.'s scale-invariant weight
SUPERVISED_LR = 1e-3  # DepthNet's Adam rate for the supervised row (module docstring)


def scale_invariant_loss(pred: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """Eigen's scale-invariant log loss of depths (B,1,H,W) over pixels with 0 < gt < 80."""
    valid = (gt > 0) & (gt < 80)
    d = torch.log(pred[valid]) - torch.log(gt[valid])
    return (d ** 2).mean() - LAMBDA * d.mean() ** 2


def train_supervised(steps: int, train_sequences: int, seed: int = 0, **changes):
    """DepthNet of ``recipe_config(steps, train_sequences, seed, **changes)`` trained on GT depth
    (its full-size output; the weight average when the recipe keeps one); returns (net in eval
    mode, cfg, minutes)."""
    from scdepth_mini.averaging import WeightAverage
    from scdepth_mini.data import normalize
    from scdepth_mini.data.snippets import step_batches
    from scdepth_mini.data.sources import training_datasets
    from scdepth_mini.train import build_networks
    cfg = recipe_config(steps=steps, train_sequences=train_sequences, seed=seed, **changes)
    depth_net, _ = build_networks(cfg, torch.device("cpu"))
    optimizer = torch.optim.Adam(depth_net.parameters(), lr=SUPERVISED_LR, betas=(0.9, 0.999))
    average = WeightAverage({"depth_net": depth_net}, cfg.ema) if cfg.ema else None
    data, _ = training_datasets(cfg)
    t0 = time.perf_counter()
    depth_net.train()
    for batch in step_batches(data, cfg.batch_size, cfg.seed, range(steps)):  # the training loop's batches
        depth = depth_net(normalize(batch.img_tgt))
        loss = scale_invariant_loss(depth if isinstance(depth, torch.Tensor) else depth[0], batch.depth_tgt)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        if average is not None:
            average.update({"depth_net": depth_net})
    net = average.nets["depth_net"] if average is not None else depth_net.eval()
    return net, cfg, (time.perf_counter() - t0) / 60


def train_self_supervised(steps: int, train_sequences: int, seed: int = 0, pose_source: str = "gt", **changes):
    """The benchmark's recipe with the snippets' true poses ("gt") or PoseNet's ("net");
    (net, cfg, minutes)."""
    from scdepth_mini.train import train
    cfg = recipe_config(steps=steps, train_sequences=train_sequences, seed=seed, pose_source=pose_source, **changes)
    res = train(cfg, progress=False)
    return res.depth_net, cfg, res.seconds / 60


KINDS = {"supervised": train_supervised,
         "gt poses": lambda steps, n: train_self_supervised(steps, n, pose_source="gt"),
         "posenet": lambda steps, n: train_self_supervised(steps, n, pose_source="net")}


def seed1000_surfaces(depth_net, cfg) -> list:
    """Held-out seed 1000's AbsRel cut by surface (surfaces.surface_split), as long_corridor records it."""
    from scdepth_mini.data import images_to_tensor, render_for
    from scdepth_mini.inference import predict_depths
    seq = render_for(cfg, 40, 1000)
    return [rounded_row(r) for r in surface_split(predict_depths(depth_net, images_to_tensor(seq.images)), seq)]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=RECIPE["steps"])
    ap.add_argument("--train-sequences", type=int, nargs="+", default=[RECIPE["train_sequences"]])
    ap.add_argument("--eval-videos", type=int, default=3)
    ap.add_argument("--kinds", nargs="+", choices=list(KINDS), default=list(KINDS), help="which runs to make")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    h, w = RECIPE["size"]
    budget = f"{args.steps} steps at {h}x{w}, means over {args.eval_videos} held-out videos"
    same_budget = previous_meta("supervised_bound").get("title", "").endswith(budget)
    runs = [(kind, n) for kind in args.kinds for n in args.train_sequences]
    figures = {k: v for k, v in previous_figures("supervised_bound").items()
               if same_budget and not k.startswith(tuple(f"{kind} {n} layouts " for kind, n in runs))}
    details = previous_meta("supervised_bound").get("details", {}) if same_budget else {}
    for kind, n in runs:
        net, cfg, minutes = KINDS[kind](args.steps, n)
        row = {**score(net, cfg, args.eval_videos), "minutes": minutes}
        print(f"{kind}, {n} training layout(s): " + "  ".join(f"{k} {v:.4f}" for k, v in row.items()), flush=True)
        figures.update({f"{kind} {n} layouts {k}": round(v, 4) for k, v in row.items()})
        details[f"{kind} {n} layouts seed1000_surfaces"] = seed1000_surfaces(net, cfg)
    figures["_meta"] = {"title": "Bounds: corridor benchmark recipe's DepthNet on GT depth (supervised), with GT poses or "
                                 f"with PoseNet (self-supervised), {budget}", "details": details}
    write_figures("supervised_bound", figures)


if __name__ == "__main__":
    sys.exit(main())
