"""Argument types shared by the subcommands (argparse turns their errors into messages naming the option)."""
from __future__ import annotations

import argparse
import re

SIZE_RE = re.compile(r"^\s*(\d+)\s*[xX×]\s*(\d+)\s*$")
MIN_SIZE = 16  # the 3×3 SSIM windows and the renderer need a few pixels
DEMO_TRAIN_STEPS = 300  # the model demo's short run (about 2-3 minutes on 2 cores)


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
