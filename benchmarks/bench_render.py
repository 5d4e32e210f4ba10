"""Rendering speed of the synthetic scenes (frames per second, median of several runs).

Point-sampled pixels (the default) and area-sampled ones (``antialias=True``: every texture
wave box-filtered over the pixel; ``raycast``'s docstring).

Run from the repository root: ``python benchmarks/bench_render.py [--frames 60] [--repeats 5]``.
Prints one line per scene and writes the figures to outputs/bench/render.json.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scdepth_mini.data import DEFAULT_SIZES, render_sequence  # noqa: E402
from figures import write_figures  # benchmarks/figures.py (the script's own folder)


def median_fps(scene: str, height: int, width: int, frames: int, repeats: int, antialias: bool = False) -> float:
    """Median over ``repeats`` renders of ``frames`` frames (seed 0, one moving object)."""
    fps = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        render_sequence(scene, frames, height, width, seed=0, num_moving=1, antialias=antialias)
        fps.append(frames / (time.perf_counter() - t0))
    return sorted(fps)[len(fps) // 2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=ROOT / "outputs" / "bench" / "render.json")
    args = parser.parse_args()
    results = {}
    for scene, (height, width) in [("corridor", (128, 416)), ("room", DEFAULT_SIZES["room"])]:
        for antialias, suffix in ((False, ""), (True, "_area_sampled")):
            fps = median_fps(scene, height, width, args.frames, args.repeats, antialias)
            results[f"{scene}_fps_{height}x{width}{suffix}"] = round(fps, 1)
            print(f"{scene:9s} {height}x{width}{suffix}: {fps:7.1f} frames/s "
                  f"(median of {args.repeats} x {args.frames} frames)")
    results["_meta"] = {"title": "Renderer, 1 moving object, 2 CPU threads",
                        "targets": {"corridor_fps_128x416": "≥ 30"}}
    write_figures("render", results, args.out)


if __name__ == "__main__":
    main()
