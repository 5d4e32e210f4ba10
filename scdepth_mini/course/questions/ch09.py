"""Chapter 09 — evaluation: median-scaled depth errors (abs_rel, rmse, δ1) and the per-frame
scale ratios of a video with their normalised spread (the library's
:mod:`scdepth_mini.metrics.depth`, paper protocol, no crop)."""
from __future__ import annotations

import numpy as np
import torch

from scdepth_mini.course.questions.inputs import generator, size, uniform
from scdepth_mini.course.registry import question
from scdepth_mini.metrics import depth as depth_metrics

PROTOCOL = "paper"  # np.median, scale THEN clamp to [1e-3, max_depth]
ABS_REL, RMSE, A1 = (depth_metrics.ERROR_NAMES.index(n) for n in ("abs_rel", "rmse", "a1"))


def _valid_pixels(gt, pred, max_depth):
    """Per image: (g, p) of its valid pixels (N,), or None when it has none."""
    for g, p in zip(gt.double().numpy(), pred.double().numpy()):
        valid = (g > depth_metrics.MIN_GT[PROTOCOL]) & (g < max_depth)
        yield (g[valid], p[valid]) if valid.any() else None


def _errors(gt, pred, max_depth):
    """(abs_rel, rmse, a1) averaged over the images with a valid pixel (library definitions)."""
    rows = []
    for pair in filter(None, _valid_pixels(gt, pred, max_depth)):
        p_scaled, _ = depth_metrics._scaled(*pair, PROTOCOL, max_depth, True)
        rows.append(depth_metrics.image_errors(pair[0], p_scaled))
    means = np.mean(rows, axis=0)
    return float(means[ABS_REL]), float(means[RMSE]), float(means[A1])


def _video(g: torch.Generator, n: int, h: int, w: int, max_depth: float, outliers: float = 0.1):
    """gt (n,h,w) with holes (0) and far pixels (> max_depth); pred = gt at a per-frame scale,
    with noise and a fraction of gross outliers."""
    gt = uniform(g, (n, h, w), 0.5, 1.2 * max_depth, torch.float64)
    gt = torch.where(uniform(g, (n, h, w), 0, 1, torch.float64) < 0.15, torch.zeros_like(gt), gt)
    scale = uniform(g, (n, 1, 1), 0.2, 5.0, torch.float64)
    noise = uniform(g, (n, h, w), 0.8, 1.25, torch.float64)
    wild = uniform(g, (n, h, w), 0, 1, torch.float64) < outliers
    pred = gt.clamp(min=0.3) * noise * torch.where(wild, torch.full_like(gt, 6.0), torch.ones_like(gt))
    return gt, pred / scale


def _errors_edge():
    g = generator(91)
    gt, pred = _video(g, 2, 4, 5, 10.0)
    empty = gt.clone()
    empty[1] = 0.0  # the second image has no valid pixel: it is left out of the means
    zeros = pred.clone()
    zeros[0, :2] = 0.0  # predictions of 0 are clamped up to 1e-3 after scaling
    even = torch.tensor([[[2.0, 4.0, 6.0, 8.0]]], dtype=torch.float64)  # even count: np.median
    low = torch.tensor([[[1.0, 1.5, 4.0, 5.0]]], dtype=torch.float64)  # its lower median differs
    return [{"gt": empty, "pred": pred, "max_depth": 10.0},
            {"gt": gt, "pred": zeros, "max_depth": 10.0},
            {"gt": even, "pred": low, "max_depth": 80.0}]


@question("median_scaled_errors", chapter="09", points=3, reference=_errors, edge=_errors_edge,
          rtol=1e-6, atol=1e-9, library=("depth_errors", "image_errors", "_scaled", "_lower_median"),
          hint="work one image at a time and only on its valid pixels; compute the scale from "
               "those pixels alone, and do the clamping after scaling, not before. An even "
               "number of values has a median between the two middle ones.")
def _errors_cases(seed: int) -> dict:
    g = generator(seed)
    max_depth = float(uniform(g, (1,), 5.0, 80.0, torch.float64))
    gt, pred = _video(g, size(g, 1, 3), size(g, 3, 6), size(g, 3, 7), max_depth)
    return {"gt": gt, "pred": pred, "max_depth": max_depth}


def _ratios(gt, pred, max_depth):
    """``scale_consistency``'s (ratios, std_normalised) without the paper protocol's
    inverse-depth resize, which at equal size only perturbs each ratio by ~1e-6·depth."""
    ratios = np.array([depth_metrics._scaled(*pair, PROTOCOL, max_depth, True)[1]
                       for pair in filter(None, _valid_pixels(gt, pred, max_depth))])
    return ratios, float(np.std(ratios / np.median(ratios)))


def _ratios_edge():
    g = generator(92)
    gt, pred = _video(g, 4, 5, 6, 10.0)
    consistent = gt / 3.0  # one scale for the whole video: spread 0
    empty = gt.clone()
    empty[2] = 0.0  # a frame without valid pixels has no ratio
    return [{"gt": gt, "pred": consistent, "max_depth": 10.0},
            {"gt": empty, "pred": pred, "max_depth": 10.0}]


@question("scale_ratios", chapter="09", points=2, reference=_ratios, edge=_ratios_edge,
          rtol=1e-6, atol=1e-9, library=("scale_consistency", "depth_errors", "_scaled"),
          hint="one ratio per frame, from that frame's valid pixels only; divide the ratios "
               "by their own median before measuring how much they spread (the population "
               "standard deviation).")
def _ratios_cases(seed: int) -> dict:
    g = generator(seed)
    max_depth = float(uniform(g, (1,), 5.0, 80.0, torch.float64))
    gt, pred = _video(g, size(g, 3, 6), size(g, 3, 6), size(g, 3, 7), max_depth)
    return {"gt": gt, "pred": pred, "max_depth": max_depth}
