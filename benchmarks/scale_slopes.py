"""How each loss term pulls on the network's unit: its slope along a global scale of depth and translation.

Monocular training fixes depth only up to scale: multiply every depth and every translation by f
and the paper's terms (photometric, geometry, smoothness) keep their value, so nothing in Eq. 1
prefers one unit (metres per depth unit) over another. A term that is not blind to that scale
steers the unit the networks drift to. This script loads a checkpoint, puts s = log f on the
outputs of both networks (depths × e^s, translations × e^s) and prints, for each weighted term of
the corridor benchmark's loss, dL/ds at s = 0 by autograd — the slope training's gradient sees —
averaged over training batches, with PoseNet's poses and with the refined ones (the correction D
held fixed, in the network's unit, as training holds it). dL/ds > 0: the term pulls the depths
nearer (a larger unit in metres), < 0: further. Book chapter 9 ("What sets the unit") reads
the figures.

Usage: python benchmarks/scale_slopes.py [--checkpoint PATH] [--batches 12]
(default: the shipped corridor checkpoint, with the benchmark recipe's loss switches).
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))


class Scaled(torch.nn.Module):
    """A SnippetModel whose depths and translations are multiplied by exp(s), s a 0-d tensor."""

    def __init__(self, model, s: torch.Tensor):
        super().__init__()
        self.model, self.s = model, s

    def forward(self, img_tgt, imgs_src):
        depth_tgt, depths_src, poses, poses_inv = self.model(img_tgt, imgs_src)
        f = self.s.exp()

        def depth(d):
            return [x * f for x in d] if isinstance(d, list) else d * f

        def pose(P):
            return torch.cat([P[:, :3] * f, P[:, 3:]], 1)

        return depth(depth_tgt), [depth(d) for d in depths_src], [pose(P) for P in poses], [pose(P) for P in poses_inv]


def recipe_loss(cfg):
    """cfg with the corridor benchmark's loss switches that are not blind to scale (long_corridor.RECIPE)."""
    from long_corridor import RECIPE
    loss = replace(cfg.loss, w_pose_cycle=RECIPE["pose_cycle"], floating_margin=RECIPE["floating_margin"],
                   w_contact=RECIPE["contact"], use_auto_mask=RECIPE["auto_mask"])
    return replace(cfg, loss=loss, pose_refine=RECIPE["pose_refine"], pose_refine_stride=RECIPE["pose_refine_stride"])


def slopes(depth_net, pose_net, cfg, data, batches: int, refine: bool) -> dict:
    """{term: (mean, standard error) of d(weight·term)/ds over ``batches`` batches of ``data``
    (cfg's training SnippetDataset, ``data.sources.training_datasets``)}."""
    from scdepth_mini.data.snippets import step_batches
    from scdepth_mini.train import SnippetModel, snippet_terms
    s = torch.zeros((), requires_grad=True)
    model = Scaled(SnippetModel(depth_net, pose_net, cfg.stack_frames, cfg.pose_passes).train(), s)
    weights = cfg.loss.term_weights()
    got = {k: [] for k in weights}
    for _, batch in zip(range(batches), step_batches(data, cfg.batch_size, cfg.seed, range(batches), lambda x: x, 0)):
        terms = snippet_terms(model, batch, cfg, "cpu", refine=refine, floating=True)
        for k, w in weights.items():
            g = torch.autograd.grad(w * getattr(terms, k), s, retain_graph=True, allow_unused=True)[0]
            got[k].append(0.0 if g is None else float(g))
    out = {}
    for k, v in got.items():
        t = torch.tensor(v, dtype=torch.float64)
        out[k] = (float(t.mean()), float(t.std() / len(t) ** 0.5) if len(t) > 1 else 0.0)
    return out


def main(argv=None) -> dict:
    from scdepth_mini.data.sources import training_datasets
    from scdepth_mini.demo_model import shipped_checkpoint
    from scdepth_mini.train import load_checkpoint
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", default=None, help="a training checkpoint (default: the shipped corridor one)")
    ap.add_argument("--batches", type=int, default=12)
    args = ap.parse_args(argv)
    if args.batches < 2:
        raise SystemExit(f"--batches: expected at least 2, got {args.batches}")
    path = args.checkpoint or shipped_checkpoint("corridor")
    depth_net, pose_net, cfg = load_checkpoint(path)
    cfg = recipe_loss(cfg)
    print(f"{path}: {cfg.height}x{cfg.width}, {cfg.loss.num_scales} scale(s); d(weight·term)/ds, mean ± standard error")
    data, _ = training_datasets(cfg)  # rendered once, for both modes
    result = {}
    for refine in (False, True):
        result["refined" if refine else "plain"] = got = slopes(depth_net, pose_net, cfg, data, args.batches, refine)
        print("the refined poses (the correction D held fixed, in the network's unit)" if refine else "PoseNet's poses")
        for k, (m, se) in got.items():
            print(f"  {k:10s} {m:+.3e} ± {se:.1e}")
    out = Path("outputs") / "scale_slopes.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"checkpoint": str(path), **result}, indent=1))
    return result


if __name__ == "__main__":
    main()
