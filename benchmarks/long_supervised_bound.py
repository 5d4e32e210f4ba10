"""What the corridor recipe's DepthNet reaches when it is *given* the true depth or poses (bounds).

Self-supervised training can only approach what the same network, size, data and step budget
learn from ground-truth depth. This trains DepthNet alone with the scale-invariant log loss of
Eigen et al. (2014), d = log D̂ − log D over valid pixels, loss = mean(d²) − λ·mean(d)²
(λ = 0.85; the log-scale of D̂ stays free, as in median-scaled evaluation), on the corridor
recipe's snippets (their augmented target frames and depths), then scores it exactly as
`long_corridor.py` does: paper protocol, median scaling, on held-out videos seeds 1000, 1001, …
Besides the mean it splits each video's AbsRel into the share from pixels on the moving
object and the rest (the mover is what self-supervision gets wrong; supervision does not).

Second bound: the full self-supervised objective with the *true* ego-motion
(``TrainConfig.pose_source="gt"``; PoseNet is not used), i.e. what the photometric signal
gives DepthNet when the pose is perfect. The gap between it and the PoseNet run is what pose
errors cost; the gap between it and the supervised row is what the photometric loss cost.
The third kind (``posenet``) is that PoseNet run itself, the same recipe and budget, so the
three rows form a like-for-like ladder (long_corridor.py's run may use its own extra settings).

The supervised row trains at the recipe's learning rate (5e-4), which is not the best one for
supervised training: in probes (2026-12-17; 20 layouts, weight average 0.99, one thread) 1e-3
gave seed 1000 an AbsRel of 0.071 at 1200 steps against 0.091 at 5e-4, so this bound is loose.

Usage: python benchmarks/long_supervised_bound.py [--steps 1500] [--train-sequences 1 10] [--eval-videos 3]
           [--kinds supervised "gt poses" posenet]
A run of some kinds keeps the last record's rows of the other kinds when its title (steps,
videos) is the same.
Writes outputs/bench/supervised_bound.json. A diagnostic, not a method of the paper.
"""
from __future__ import annotations

import argparse
import sys
import time

import torch
from figures import previous_figures, previous_meta, write_figures  # benchmarks/figures.py (the script's own folder)
from heldout import score  # benchmarks/heldout.py: the held-out videos, scored as long_corridor.py scores them
from long_corridor import CORRIDOR  # the corridor recipe (size, lr, batch, frames), one version

LAMBDA = 0.85  # Eigen et al.'s scale-invariant weight


def scale_invariant_loss(pred: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """Eigen's scale-invariant log loss of depths (B,1,H,W) over pixels with 0 < gt < 80."""
    valid = (gt > 0) & (gt < 80)
    d = torch.log(pred[valid]) - torch.log(gt[valid])
    return (d ** 2).mean() - LAMBDA * d.mean() ** 2


def train_supervised(steps: int, train_sequences: int, seed: int = 0):
    """DepthNet trained on GT depth with the corridor recipe; returns (net in eval mode, cfg, minutes)."""
    from scdepth_mini.data import normalize
    from scdepth_mini.data.snippets import collate
    from scdepth_mini.train import TrainConfig, batch_indices, build_networks, datasets
    cfg = TrainConfig.preset("cpu-small", **{**CORRIDOR, "steps": steps, "seed": seed,
                                             "train_sequences": train_sequences})
    depth_net, _ = build_networks(cfg, torch.device("cpu"))
    optimizer = torch.optim.Adam(depth_net.parameters(), lr=cfg.lr, betas=(0.9, 0.999))
    data, _ = datasets(cfg)
    t0 = time.perf_counter()
    depth_net.train()
    for step in range(steps):
        data.epoch = step // max(len(data) // cfg.batch_size, 1)
        batch = collate([data[i] for i in batch_indices(len(data), cfg.batch_size, cfg.seed, step)])
        loss = scale_invariant_loss(depth_net(normalize(batch.img_tgt)), batch.depth_tgt)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
    return depth_net.eval(), cfg, (time.perf_counter() - t0) / 60


def train_self_supervised(steps: int, train_sequences: int, seed: int = 0, pose_source: str = "gt"):
    """The full objective (corridor recipe) with the snippets' true poses ("gt") or PoseNet's
    ("net"); (net, cfg, minutes)."""
    from scdepth_mini.train import TrainConfig, train
    cfg = TrainConfig.preset("cpu-small", **{**CORRIDOR, "steps": steps, "seed": seed,
                                             "train_sequences": train_sequences, "pose_source": pose_source})
    res = train(cfg, progress=False)
    return res.depth_net, cfg, res.seconds / 60


KINDS = {"supervised": train_supervised,
         "gt poses": lambda steps, n: train_self_supervised(steps, n, pose_source="gt"),
         "posenet": lambda steps, n: train_self_supervised(steps, n, pose_source="net")}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--train-sequences", type=int, nargs="+", default=[1, 10])
    ap.add_argument("--eval-videos", type=int, default=3)
    ap.add_argument("--kinds", nargs="+", choices=list(KINDS), default=list(KINDS), help="which runs to make")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    budget = f"{args.steps} steps, means over {args.eval_videos} held-out videos"
    same_budget = previous_meta("supervised_bound").get("title", "").endswith(budget)
    runs = [(kind, n) for kind in args.kinds for n in args.train_sequences]
    figures = {k: v for k, v in previous_figures("supervised_bound").items()
               if same_budget and not k.startswith(tuple(f"{kind} {n} layouts " for kind, n in runs))}
    for kind, n in runs:
        net, cfg, minutes = KINDS[kind](args.steps, n)
        row = {**score(net, cfg, args.eval_videos), "minutes": minutes}
        print(f"{kind}, {n} training layout(s): " + "  ".join(f"{k} {v:.4f}" for k, v in row.items()), flush=True)
        figures.update({f"{kind} {n} layouts {k}": round(v, 4) for k, v in row.items()})
    figures["_meta"] = {"title": "Bounds: corridor recipe's DepthNet on GT depth (supervised), with GT poses or "
                                 f"with PoseNet (self-supervised), {budget}"}
    write_figures("supervised_bound", figures)


if __name__ == "__main__":
    sys.exit(main())
