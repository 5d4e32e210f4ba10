"""Command-line front end (layer 4): ``scdepth-mini SUBCOMMAND ...`` or ``python -m scdepth_mini``.

Each module named in SUBCOMMAND_MODULES has ``add(sub)``, which registers its subcommands on
the argparse subparsers with ``set_defaults(func=...)``; ``func(args)`` returns the exit code.
    core    demo, train, eval, predict
    slam    slam (Pseudo-RGBD SLAM and the monocular baseline on a synthetic scene)
    course  release, grade (the course's instructor tools)
    viz     viz scene | train | slam (rerun recordings)
"""
from __future__ import annotations

import argparse
import importlib
import sys

from scdepth_mini.cli.args import non_negative_int, parse_size  # noqa: F401  (re-exported)

SUBCOMMAND_MODULES = ("core", "course", "viz", "slam")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="scdepth-mini", description="SC-Depth (IJCV 2021) rebuilt small: demos and tools.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(f"scdepth_mini.cli.{name}").add(sub)
    return parser


def main(argv: "list[str] | None" = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and run the subcommand; returns the exit code.

    Bad arguments exit with code 2 and an argparse message naming the option.
    """
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
