"""Time one SC-Depth loss step (forward + backward) at batch 4, as medians over repeats.

Implementations:
  release  tests/reference_release.py: the authors' released step, op by op (the baseline)
  official scdepth_mini.snippet_loss with LossConfig.official() (must give the same numbers)
  clean    scdepth_mini.snippet_loss with the default LossConfig()
  kornia   the same step assembled from kornia's functions (dev-only dependency)

Each (implementation, size) runs in its own process so its peak-memory figure (growth of the
resident set during the step, ru_maxrss) is its own. Prints a table; writes
outputs/bench/loss.json. Usage: python benchmarks/bench_loss.py [--repeats 5] [--quick]
"""
from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

from figures import write_figures  # benchmarks/figures.py (the script's own folder)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
SIZES = ((128, 416), (256, 832))
IMPLS = ("release", "official", "clean", "kornia")


def make_inputs(h, w, b=4, seed=0):
    """Smooth normalised images, positive depths that require grad, small pose vectors."""
    import torch
    import torch.nn.functional as F
    g = torch.Generator().manual_seed(seed)
    imgs = [(F.avg_pool2d(torch.rand(b, 3, h, w, generator=g), 5, 1, 2) - 0.45) / 0.225 for _ in range(3)]
    depths = [(1 + 10 * torch.rand(b, 1, h, w, generator=g)).requires_grad_() for _ in range(3)]
    poses = [(0.01 * torch.randn(b, 6, generator=g)).requires_grad_() for _ in range(4)]
    K = torch.tensor([[0.58 * w, 0, (w - 1) / 2], [0, 1.92 * h, (h - 1) / 2], [0, 0, 1]]).expand(b, 3, 3)
    return imgs, depths, poses, K.contiguous()


def step_fn(impl):
    """A function (imgs, depths, poses, K) -> (total, photo, geometry, smooth)."""
    if impl == "release":
        import reference_release as release
        return lambda i, d, p, K: release.loss_step(i[1], [i[0], i[2]], d[1], [d[0], d[2]], p[:2], p[2:], K)
    if impl == "kornia":
        from kornia_step import loss_step
        return loss_step
    from scdepth_mini import LossConfig, snippet_loss
    cfg = LossConfig.official() if impl == "official" else LossConfig()
    def run(i, d, p, K):
        t = snippet_loss(i[1], [i[0], i[2]], d[1], [d[0], d[2]], p[:2], p[2:], K, cfg)
        return t.total, t.photo, t.geometry, t.smooth
    return run


def child(impl, h, w, repeats):
    """Run in a subprocess: print a JSON line with the median time and the peak-RSS growth."""
    import torch
    torch.set_num_threads(2)
    sys.path.insert(0, str(ROOT / "benchmarks"))
    inputs = make_inputs(h, w)
    fn = step_fn(impl)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    times = []
    for r in range(repeats + 1):  # the first run warms up and is dropped
        t0 = time.perf_counter()
        fn(*inputs)[0].backward()
        times.append(time.perf_counter() - t0)
        if r == 0:
            peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
    print(json.dumps({"ms": 1000 * statistics.median(times[1:]), "peak_mb": peak / 1024}))


def agreement(h, w):
    """Forward values bitwise equal? Largest gradient difference relative to the gradient's max."""
    import torch
    inputs = make_inputs(h, w, seed=1)
    leaves = inputs[1] + inputs[2]
    outs = {}
    for impl in ("release", "official"):
        values = step_fn(impl)(*inputs)
        outs[impl] = (values, torch.autograd.grad(values[0], leaves))
    (v_ref, g_ref), (v_off, g_off) = outs["release"], outs["official"]
    equal = all(torch.equal(a, b) for a, b in zip(v_ref, v_off))
    rel = max(float((a - b).abs().max() / b.abs().max()) for a, b in zip(g_off, g_ref))
    return equal, rel


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="only 128x416, 3 repeats")
    ap.add_argument("--child", nargs=3, metavar=("IMPL", "H", "W"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child(args.child[0], int(args.child[1]), int(args.child[2]), args.repeats)
    sizes, repeats = (SIZES[:1], 3) if args.quick else (SIZES, args.repeats)
    figures = {}
    for h, w in sizes:
        for impl in IMPLS:
            out = subprocess.run([sys.executable, __file__, "--child", impl, str(h), str(w), "--repeats", str(repeats)],
                                 check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1]
            res = json.loads(out)
            figures[f"{impl}_{h}x{w}_ms"] = round(res["ms"], 1)
            figures[f"{impl}_{h}x{w}_peak_mb"] = round(res["peak_mb"], 1)
            print(f"{impl:>8} {h}x{w}: {res['ms']:8.1f} ms (median of {repeats}), peak +{res['peak_mb']:.0f} MB", flush=True)
        for impl in ("official", "clean", "kornia"):
            figures[f"speedup_{impl}_vs_release_{h}x{w}"] = round(figures[f"release_{h}x{w}_ms"] / figures[f"{impl}_{h}x{w}_ms"], 2)
    equal, rel = agreement(*sizes[0])
    figures["official_equals_release_forward"] = "bitwise" if equal else "DIFFERS"
    figures["official_vs_release_grad_max_rel_diff"] = float(f"{rel:.2g}")
    big = f"{sizes[-1][0]}x{sizes[-1][1]}"
    figures["_meta"] = {"title": "Loss step, B=4, forward+backward, 2 CPU threads",
                        "targets": {f"official_{big}_ms": "≤ 600", f"speedup_official_vs_release_{big}": "≥ 1.35",
                                    "official_equals_release_forward": "bitwise"}}
    for k, v in figures.items():
        if k.startswith("speedup") or k.startswith("official_"):
            print(f"{k}: {v}")
    write_figures("loss", figures)


if __name__ == "__main__":
    main()
