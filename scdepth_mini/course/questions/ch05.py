"""Chapter 05 — the two masks: the self-discovered mask M_s (Eq. 7), the auto-mask M_a
(Eq. 8) and the masked photometric loss L_P^M they enter (Eq. 9) (the library's
:mod:`scdepth_mini.masks` and :mod:`scdepth_mini.losses`)."""
from __future__ import annotations

import torch

from scdepth_mini import losses, masks
from scdepth_mini.course.questions.inputs import generator, size, uniform
from scdepth_mini.course.registry import question

TIE_EPS = 1e-5  # auto-mask: errors this close may compare either way after rounding


def _self_edge():
    return [{"diff_depth": torch.zeros(1, 1, 2, 3)}, {"diff_depth": torch.ones(2, 1, 3, 2, dtype=torch.float64)}]


@question("self_discovered_mask", chapter="05", points=1, reference=masks.self_discovered_mask,
          edge=_self_edge, rtol=1e-6, atol=1e-7, library=("pair_terms",),
          hint="M_s is a soft weight per pixel in [0, 1]: large where the two depth maps agree and "
               "small where they do not; read Eq. 7 again.")
def _self_cases(seed: int) -> dict:
    g = generator(seed)
    return {"diff_depth": uniform(g, (size(g, 1, 3), 1, size(g, 2, 6), size(g, 2, 7)))}


def _normalised(g: torch.Generator, shape) -> torch.Tensor:
    """Images in the release's normalised colours, (x − 0.45) / 0.225 with x in [0, 1]."""
    return (uniform(g, shape) - 0.45) / 0.225


def _errors(img_tgt, img_src, img_warped):
    warp_err = (img_tgt - img_warped).abs().clamp(0, 1).mean(1, keepdim=True)
    return warp_err, (img_tgt - img_src).abs().mean(1, keepdim=True)


def _auto_ignore(img_tgt, img_src, img_warped):
    """(B,1,H,W) True where the two errors nearly tie (rounding decides); exact ties count."""
    warp_err, identity_err = _errors(img_tgt, img_src, img_warped)
    gap = (warp_err - identity_err).abs()
    return (gap > 0) & (gap < TIE_EPS)


def _auto_edge():
    g = generator(51)
    tgt, other = _normalised(g, (1, 3, 3, 4)), _normalised(g, (1, 3, 3, 4))
    return [{"img_tgt": tgt, "img_src": tgt.clone(), "img_warped": other},  # a stopped camera: all 0
            {"img_tgt": tgt, "img_src": other, "img_warped": tgt.clone()},  # a perfect warp: all 1
            {"img_tgt": tgt, "img_src": tgt + 0.8, "img_warped": tgt + 1.5},  # only the clamp decides
            {"img_tgt": tgt, "img_src": tgt + 0.3, "img_warped": tgt + 0.3}]  # a tie is not a win: 0


@question("auto_mask", chapter="05", points=2, reference=masks.auto_mask, ignore=_auto_ignore, edge=_auto_edge,
          library=("pair_terms",),
          hint="compare two per-pixel errors averaged over the colour channels: the target against "
               "the warped source, and the target against the source not warped at all. Keep a "
               "pixel (1.0) only when warping wins strictly; the release clamps just one of the two "
               "errors to [0, 1].")
def _auto_cases(seed: int) -> dict:
    g = generator(seed)
    shape = (size(g, 1, 2), 3, size(g, 2, 6), size(g, 2, 7))
    tgt = _normalised(g, shape)
    src = tgt + uniform(g, shape, -1.5, 1.5)
    warped = tgt + uniform(g, shape, -1.5, 1.5)
    return {"img_tgt": tgt, "img_src": src, "img_warped": warped}


def _photo_loss(photo_map, diff_depth, valid, auto_mask):
    return losses.masked_mean(photo_map * masks.self_discovered_mask(diff_depth), auto_mask * valid)


def _photo_loss_edge():
    g = generator(53)
    case = _photo_loss_cases(53)
    b, _, h, w = case["photo_map"].shape
    empty = {**case, "valid": torch.zeros(b, 1, h, w)}
    agree = {**case, "diff_depth": torch.zeros(b, 1, h, w), "auto_mask": torch.ones(b, 1, h, w)}
    single = {"photo_map": uniform(g, (1, 1, 2, 2)), "diff_depth": uniform(g, (1, 1, 2, 2)),
              "valid": torch.ones(1, 1, 2, 2), "auto_mask": torch.tensor([[[[1.0, 0.0], [0.0, 0.0]]]])}
    return [empty, agree, single]


@question("masked_photometric_loss", chapter="05", points=2, reference=_photo_loss, edge=_photo_loss_edge,
          rtol=1e-5, atol=1e-7, library=("masked_mean", "grouped_masked_mean", "self_discovered_mask", "pair_terms"),
          hint="weight the photometric map by the self-discovered mask, then average it over the "
               "pixels both binary masks keep; the map has several channels and the masks one, so "
               "count the kept pixels once per channel. No kept pixel at all costs nothing.")
def _photo_loss_cases(seed: int) -> dict:
    g = generator(seed)
    b, c, h, w = size(g, 1, 2), size(g, 1, 3), size(g, 2, 6), size(g, 2, 7)
    return {"photo_map": uniform(g, (b, c, h, w)), "diff_depth": uniform(g, (b, 1, h, w)),
            "valid": (uniform(g, (b, 1, h, w)) < 0.8).float(),
            "auto_mask": (uniform(g, (b, 1, h, w)) < 0.6).float()}
