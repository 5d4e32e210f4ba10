"""Chapter 03 — the photometric loss: SSIM map, the L1 + SSIM photometric map and the
edge-aware smoothness (the library's :mod:`scdepth_mini.losses`)."""
from __future__ import annotations

import torch

from scdepth_mini import losses
from scdepth_mini.course.questions.inputs import generator, size, uniform
from scdepth_mini.course.registry import question


def _pair_edge():
    g = generator(21)
    x = uniform(g, (1, 3, 4, 5))
    flat = torch.full((1, 3, 4, 5), 0.5)
    return [{"x": x, "y": x.clone()}, {"x": flat, "y": flat.clone()}, {"x": flat, "y": x}]


def _pair_cases(seed: int, names=("x", "y")) -> dict:
    g = generator(seed)
    b, c, h, w = size(g, 1, 2), size(g, 1, 3), size(g, 3, 7), size(g, 3, 8)
    x = uniform(g, (b, c, h, w))
    y = (x + uniform(g, (b, c, h, w), -0.3, 0.3)).clamp(0, 1)
    return dict(zip(names, (x, y)))


@question("ssim_loss_map", chapter="03", points=2, reference=losses.ssim_loss_map, edge=_pair_edge,
          rtol=1e-4, atol=2e-5, library=("_local_stats", "box3", "photometric_map", "ncc_loss_map"),
          hint="pad both images by one pixel with reflection, take 3×3 means with stride 1 "
               "(means of x, y, x², y², xy), form SSIM with C1 = 0.01² and C2 = 0.03², and "
               "return clamp((1 - SSIM) / 2, 0, 1).")
def _ssim_cases(seed: int) -> dict:
    return _pair_cases(seed)


def _photo(img_tgt, img_warped):
    return losses.photometric_map(img_tgt, img_warped)


def _photo_edge():
    return [{"img_tgt": c["x"], "img_warped": c["y"]} for c in _pair_edge()]


@question("photometric_map", chapter="03", points=1, reference=_photo, edge=_photo_edge,
          rtol=1e-4, atol=2e-5, library=("_local_stats", "box3", "ssim_loss_map"),
          hint="0.15 × the absolute difference clamped to [0, 1], plus 0.85 × your SSIM loss map.")
def _photo_cases(seed: int) -> dict:
    return _pair_cases(seed, ("img_tgt", "img_warped"))


def _smooth_edge():
    g = generator(31)
    img = uniform(g, (1, 3, 4, 5))
    return [{"depth": torch.full((1, 1, 4, 5), 3.0), "img": img},  # flat depth: 0
            {"depth": uniform(g, (2, 1, 2, 2), 1.0, 2.0), "img": uniform(g, (2, 3, 2, 2))}]


@question("smoothness_loss", chapter="03", points=2, reference=losses.smoothness_loss, edge=_smooth_edge,
          rtol=1e-4, atol=1e-6,
          hint="divide the depth by its per-image mean first; then weight |∂x depth| by "
               "exp(-|∂x image| averaged over colour channels), take the mean, and add the same in y.")
def _smooth_cases(seed: int) -> dict:
    g = generator(seed)
    b, h, w = size(g, 1, 3), size(g, 3, 8), size(g, 3, 9)
    return {"depth": uniform(g, (b, 1, h, w), 0.5, 5.0), "img": uniform(g, (b, 3, h, w))}
