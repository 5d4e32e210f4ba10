"""The classic monocular VO baseline (slam/mono_vo.py) on the synthetic scenes.

Run from the repository root: ``python benchmarks/bench_mono_vo.py [--frames 300]``.
Per scene: the initialisation frame, re-initialisations, mean tracked keypoints, sim3 ATE
of the first map (metres and % of its GT path), scale drift (last / first 10-frame segment
scale, and max / min) and frames per second of ``track``. Writes outputs/bench/mono_vo.json.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scdepth_mini.data import DEFAULT_SIZES, render_sequence  # noqa: E402
from scdepth_mini.slam.mono_vo import run_mono_vo, scale_drift, tracked_ate  # noqa: E402
from figures import write_figures  # noqa: E402  benchmarks/figures.py


def measure(scene: str, frames: int, height: int, width: int) -> dict:
    """Figures of one run (seed 0, unit init baseline), keyed ``<scene>_<figure>``."""
    seq = render_sequence(scene, frames, height, width, seed=0)
    r = run_mono_vo(seq.images, seq.K)
    err, length = tracked_ate(seq.T_w_c, r, align="sim3", segment=0)
    first = r.segment == 0
    drift = scale_drift(np.where(first[:, None, None], seq.T_w_c, np.nan),
                        np.where(first[:, None, None], r.T_w_c, np.nan), step=10)
    out = {"init_frame": r.initialized_at, "reinits": len(r.inits) - 1,
           "tracked_frames_percent": round(100 * float(r.valid.mean()), 1),
           "mean_tracked": round(float(r.tracked[r.valid].mean()), 1),
           "first_map_frames": int(first.sum()),
           "sim3_ate_m": round(err, 3), "sim3_ate_percent": round(100 * err / length, 2),
           "scale_drift": round(drift.drift, 3), "scale_spread": round(drift.spread, 3),
           "fps": round(frames / float(r.seconds.sum()), 1)}
    print(f"{scene:9s} {height}x{width} x{frames}: " + ", ".join(f"{k} {v}" for k, v in out.items()))
    return {f"{scene}_{k}": v for k, v in out.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--out", type=Path, default=ROOT / "outputs" / "bench" / "mono_vo.json")
    args = parser.parse_args()
    results = {}
    for scene, (height, width) in [("corridor", (128, 416)), ("room", DEFAULT_SIZES["room"])]:
        results.update(measure(scene, args.frames, height, width))
    units = {k: u for k in results for s, u in (("_ate_m", "m"), ("_percent", "%"), ("_fps", "frames/s"))
             if k.endswith(s)}
    results["_meta"] = {"title": f"Monocular VO baseline (ORB + E + PnP, no BA), {args.frames} frames, seed 0",
                        "units": units}
    write_figures("mono_vo", results, args.out)


if __name__ == "__main__":
    main()
