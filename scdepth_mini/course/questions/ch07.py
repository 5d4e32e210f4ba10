"""Chapter 07 — data: intrinsics under resizing and flipping (clean profile), the
flip → resize → crop augmentation of the release, and the colour normalisation (the
library's :mod:`scdepth_mini.geometry` and :mod:`scdepth_mini.data.tensors`)."""
from __future__ import annotations

import torch

from scdepth_mini import geometry
from scdepth_mini.course.questions.inputs import generator, intrinsics, size, uniform
from scdepth_mini.course.registry import question
from scdepth_mini.data import tensors

INTRINSICS_NAMES = ("scale_intrinsics", "crop_intrinsics", "flip_intrinsics", "augment")


def _K(g: torch.Generator, height: int, width: int, dtype=torch.float32) -> torch.Tensor:
    """(B,3,3) intrinsics, or (one time in four) a single (3,3) one."""
    batch = size(g, 0, 3)
    K = intrinsics(g, max(batch, 1), height, width, dtype)
    return K[0] if batch == 0 else K


def _scale(K, sx, sy):
    return geometry.scale_intrinsics(K, sx, sy, "clean")


def _scale_edge():
    K = intrinsics(generator(71), 2, 6, 8, torch.float64)
    return [{"K": K, "sx": 1.0, "sy": 1.0}, {"K": K[0], "sx": 0.5, "sy": 0.25}, {"K": K, "sx": 2.0, "sy": 3.0}]


@question("scale_intrinsics", chapter="07", points=2, reference=_scale, edge=_scale_edge,
          rtol=1e-6, atol=1e-5, library=INTRINSICS_NAMES,
          hint="focal lengths scale with the image; for the principal point remember that pixel "
               "centres sit at integers, so a pixel's left edge is at u = −0.5 and it is the edges "
               "that the resize stretches. Check a 2× upsampling of a 1-pixel image by hand.")
def _scale_cases(seed: int) -> dict:
    g = generator(seed)
    return {"K": _K(g, 48, 64), "sx": float(uniform(g, (1,), 0.3, 2.5)), "sy": float(uniform(g, (1,), 0.3, 2.5))}


def _flip(K, width):
    return geometry.flip_intrinsics(K, width, "clean")


def _flip_edge():
    K = intrinsics(generator(73), 2, 5, 7, torch.float64)
    return [{"K": K, "width": 7}, {"K": K[1], "width": 1}]


@question("flip_intrinsics", chapter="07", points=1, reference=_flip, edge=_flip_edge,
          rtol=1e-6, atol=1e-5, library=INTRINSICS_NAMES,
          hint="a horizontal flip sends column u to another column; find where the principal point "
               "goes with the same rule (pixel centres at integers). Nothing else in K changes.")
def _flip_cases(seed: int) -> dict:
    g = generator(seed)
    width = size(g, 8, 640)
    return {"K": _K(g, max(width // 2, 2), width), "width": width}


def _augment(K, width, flipped, sx, sy, left, top):
    if flipped:
        K = geometry.flip_intrinsics(K, width, "clean")
    return geometry.crop_intrinsics(geometry.scale_intrinsics(K, sx, sy, "clean"), left, top)


def _augment_edge():
    K = intrinsics(generator(75), 1, 40, 60, torch.float64)[0]
    return [{"K": K, "width": 60, "flipped": False, "sx": 1.0, "sy": 1.0, "left": 0, "top": 0},
            {"K": K, "width": 60, "flipped": True, "sx": 1.1, "sy": 1.05, "left": 6, "top": 2}]


@question("augment_intrinsics", chapter="07", points=2, reference=_augment, edge=_augment_edge,
          rtol=1e-6, atol=1e-5, library=INTRINSICS_NAMES,
          hint="apply the three changes in the order the data loader does them to the image: the "
               "flip (of the original width), then the resize, then the crop; a crop only moves "
               "the principal point.")
def _augment_cases(seed: int) -> dict:
    g = generator(seed)
    height, width = size(g, 16, 128), size(g, 16, 160)
    sx, sy = float(uniform(g, (1,), 1.0, 1.15)), float(uniform(g, (1,), 1.0, 1.15))
    left, top = size(g, 0, int(width * (sx - 1))), size(g, 0, int(height * (sy - 1)))
    return {"K": _K(g, height, width), "width": width, "flipped": bool(size(g, 0, 1)),
            "sx": sx, "sy": sy, "left": left, "top": top}


def _normalize_edge():
    return [{"img": torch.tensor([0.0, 0.45, 1.0]).reshape(1, 3, 1, 1).expand(1, 3, 2, 2).clone()},
            {"img": uniform(generator(77), (3, 4, 5), dtype=torch.float64)}]  # no batch dimension


@question("normalize", chapter="07", points=1, reference=tensors.normalize, edge=_normalize_edge,
          rtol=1e-6, atol=1e-6, library=("denormalize", "images_to_tensor", "sequence_tensors"),
          hint="the release shifts and scales every colour channel by the same two constants (a "
               "mean and a standard deviation of natural images); the docstring names them.")
def _normalize_cases(seed: int) -> dict:
    g = generator(seed)
    return {"img": uniform(g, (size(g, 1, 3), 3, size(g, 2, 6), size(g, 2, 7)))}
