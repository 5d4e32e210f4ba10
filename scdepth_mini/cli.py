"""Command-line front end (layer 4): ``scdepth-mini SUBCOMMAND ...`` or ``python -m scdepth_mini``.

Subcommands:
    demo   render a synthetic snippet, evaluate every SC-Depth loss term and mask with
           ground-truth depth and pose, write a figure and a metrics JSON to --out.
"""
from __future__ import annotations

import argparse
import re
import sys

from scdepth_mini.data import DEFAULT_SIZES, SCENES
from scdepth_mini.geometry import PROFILES

SIZE_RE = re.compile(r"^\s*(\d+)\s*[xX×]\s*(\d+)\s*$")
MIN_SIZE = 16  # the 3×3 SSIM windows and the renderer need a few pixels


def parse_size(text: str) -> tuple[int, int]:
    """'128x416' -> (128, 416); argparse turns the error into 'argument --size: ...'."""
    match = SIZE_RE.match(text)
    if not match:
        raise argparse.ArgumentTypeError(f"expected HxW like 128x416, got {text!r}")
    h, w = int(match[1]), int(match[2])
    if h < MIN_SIZE or w < MIN_SIZE:
        raise argparse.ArgumentTypeError(f"expected HxW with both sides >= {MIN_SIZE} like 128x416, got {text!r}")
    return h, w


def non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="scdepth-mini", description="SC-Depth (IJCV 2021) rebuilt small: demos and tools.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    demo = sub.add_parser("demo", help="losses and masks of SC-Depth on a synthetic snippet, with GT",
                          description="Render a synthetic snippet, warp it with ground-truth depth and "
                                      "pose, compute every loss term and mask, and write "
                                      "demo_foundation.png and demo_metrics.json to --out.")
    demo.add_argument("--out", default="outputs", help="output folder (default: outputs)")
    demo.add_argument("--scene", choices=SCENES, default="corridor", help="synthetic scene (default: corridor)")
    demo.add_argument("--size", type=parse_size, default=None, metavar="HxW",
                      help="image size, e.g. 128x416 (default: the scene's size, "
                           + ", ".join(f"{s} {h}x{w}" for s, (h, w) in DEFAULT_SIZES.items()) + ")")
    demo.add_argument("--seed", type=non_negative_int, default=0, help="scene seed (default: 0)")
    demo.add_argument("--profile", choices=PROFILES, default="clean",
                      help="loss profile for the main and perturbed cases (default: clean)")
    demo.set_defaults(func=_demo)
    return parser


def _demo(args: argparse.Namespace) -> int:
    from scdepth_mini.demo import format_table, run_foundation_demo  # heavy imports only when used
    height, width = args.size or DEFAULT_SIZES[args.scene]
    result = run_foundation_demo(args.out, scene=args.scene, height=height, width=width,
                                 seed=args.seed, profile=args.profile)
    print(format_table(result.metrics))
    print(f"\nwrote {result.figure_path}\nwrote {result.metrics_path}")
    return 0


def main(argv: "list[str] | None" = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and run the subcommand; returns the exit code.

    Bad arguments exit with code 2 and an argparse message naming the option.
    """
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
