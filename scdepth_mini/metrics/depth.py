"""Single-image depth metrics of SC-Depth (Eigen et al. errors, median scaling, crops).

Two protocols of the authors' release (REFERENCE_FACTS §6), chosen by ``protocol``:

* ``"paper"`` (the release's ``eval_depth.py``, the published tables): the prediction is
  resized to the GT size through inverse depth, ``1/(p+1e-6)`` → bilinear
  (``F.interpolate(..., align_corners=False)``, the half-pixel-centre mapping of the
  release's ``cv2.resize``) → ``1/(x+1e-6)``, always, even at equal size; valid pixels
  ``1e-3 < gt < max``; KITTI Garg crop, no NYU crop; scale by ``median(g)/median(p)``
  (``np.median``) THEN clamp to [1e-3, max].
* ``"train"`` (the release's ``compute_errors``, validation during training): nearest
  upsampling; valid ``0.1 < gt < max`` inside the crop (KITTI Garg, NYU
  rows 0.09375h:0.98125h, cols 0.0640625w:0.9390625w); clamp to [1e-3, max] THEN scale.
  The median is ``torch.median``'s, the LOWER middle value for an even count.

Errors are computed per image on its valid pixels, then averaged over images. Everything
is computed in float64 on the CPU (the release uses float32), so values agree with it
to float32 rounding.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from scdepth_mini import validate
from scdepth_mini.metrics.arrays import as_float64

MAX_DEPTH = {"kitti": 80.0, "nyu": 10.0}  # metres, per dataset
PROTOCOLS = ("paper", "train")
MIN_GT = {"paper": 1e-3, "train": 0.1}  # gt must be strictly above this to count
MIN_PRED = 1e-3  # predictions are clamped to [MIN_PRED, max_depth]
INV_EPS = 1e-6  # the release's epsilon of the inverse-depth resize
# (top, bottom, left, right) as fractions of (h, h, w, w); the indices are int() of the products
GARG_CROP = (0.40810811, 0.99189189, 0.03594771, 0.96405229)
NYU_TRAIN_CROP = (0.09375, 0.98125, 0.0640625, 0.9390625)
ERROR_NAMES = ("abs_diff", "abs_rel", "sq_rel", "log10", "rmse", "rmse_log", "a1", "a2", "a3")


@dataclass(frozen=True)
class DepthErrors:
    """Depth errors averaged over the evaluated images (each a float)."""

    abs_diff: float  # mean |g - p|, metres
    abs_rel: float  # mean |g - p| / g
    sq_rel: float  # mean (g - p)² / g
    log10: float  # mean |log10 g - log10 p|
    rmse: float  # sqrt(mean (g - p)²), metres
    rmse_log: float  # sqrt(mean (ln g - ln p)²)
    a1: float  # fraction with max(g/p, p/g) < 1.25
    a2: float  # ... < 1.25²
    a3: float  # ... < 1.25³
    scale: np.ndarray  # (B,) per-image ratio median(g)/median(p); 1 without scaling, NaN if skipped
    num_images: int  # images that entered the means
    skipped: int = 0  # images without a single valid pixel (left out of the means)


@dataclass(frozen=True)
class ScaleConsistency:
    """Per-frame median ratios over a video and their spread (the release's only figure)."""

    ratios: np.ndarray  # (N,) median(g)/median(p) of the frames with valid pixels
    median: float  # median of ``ratios``
    std_normalised: float  # np.std(ratios / median) (population std, ddof=0)

    @classmethod
    def of(cls, scale: np.ndarray) -> "ScaleConsistency":
        """From :class:`DepthErrors`' per-image ``scale`` (N,) (NaN for skipped images)."""
        ratios = np.asarray(scale, dtype=np.float64)
        ratios = ratios[np.isfinite(ratios)]
        median = float(np.median(ratios))
        return cls(ratios=ratios, median=median, std_normalised=float(np.std(ratios / median)))


def crop_box(height: int, width: int, dataset: str = "kitti",
             protocol: str = "paper") -> "tuple[int, int, int, int] | None":
    """The evaluation crop ``(top, bottom, left, right)`` (slice bounds) or None (no crop).

    >>> crop_box(375, 1242, "kitti")
    (153, 371, 44, 1197)
    """
    validate.choice("dataset", dataset, tuple(MAX_DEPTH))
    validate.choice("protocol", protocol, PROTOCOLS)
    if dataset == "kitti":
        fracs = GARG_CROP
    elif protocol == "train":
        fracs = NYU_TRAIN_CROP
    else:
        return None
    top, bottom, left, right = fracs
    return int(top * height), int(bottom * height), int(left * width), int(right * width)


def valid_mask(gt: torch.Tensor, dataset: str = "kitti", protocol: str = "paper",
               max_depth: "float | None" = None) -> torch.Tensor:
    """Pixels that are evaluated: ``min < gt < max`` inside the crop. gt (B,1,H,W) → bool (B,1,H,W)."""
    validate.choice("protocol", protocol, PROTOCOLS)
    max_depth = _max_depth(dataset, max_depth)
    valid = (gt > MIN_GT[protocol]) & (gt < max_depth)
    box = crop_box(gt.shape[-2], gt.shape[-1], dataset, protocol)
    if box is not None:
        top, bottom, left, right = box
        crop = torch.zeros_like(valid)
        crop[..., top:bottom, left:right] = True
        valid &= crop
    return valid


def resize_pred(pred: torch.Tensor, size: "tuple[int, int]", protocol: str = "paper") -> torch.Tensor:
    """Resize predicted depth (B,1,h,w) to ``size`` = (H, W) as the protocol says → (B,1,H,W).

    paper: through inverse depth and bilinear (align_corners=False), always applied;
    train: nearest, and only when the size differs.
    """
    validate.choice("protocol", protocol, PROTOCOLS)
    if protocol == "paper":
        inv = F.interpolate(1.0 / (pred + INV_EPS), size=size, mode="bilinear", align_corners=False)
        return 1.0 / (inv + INV_EPS)
    if tuple(pred.shape[-2:]) == tuple(size):
        return pred
    return F.interpolate(pred, size=size, mode="nearest")


def depth_errors(gt, pred, dataset: str = "kitti", protocol: str = "paper",
                 max_depth: "float | None" = None, median_scaling: bool = True) -> DepthErrors:
    """Eigen depth errors of ``pred`` against ``gt`` under the release's protocol.

    Args:
        gt: (B,1,H,W) or (B,H,W) GT depth in metres, 0 = no measurement; tensor or array.
        pred: (B,1,h,w) or (B,h,w) predicted depth ≥ 0 at any resolution (resized to gt).
        dataset: "kitti" (max 80 m, Garg crop) or "nyu" (max 10 m).
        protocol: "paper" or "train" (module docstring).
        max_depth: overrides the dataset's maximum depth (metres).
        median_scaling: rescale each image by median(g)/median(p) (monocular evaluation).
    Returns: DepthErrors; an image with no valid pixel is skipped and counted in ``skipped``.
    Raises: ValueError when no image has a valid pixel, or for bad arguments.
    """
    errors = DepthErrorSum(dataset, protocol, max_depth, median_scaling)
    errors.add(gt, pred)
    return errors.result()


class DepthErrorSum:
    """:func:`depth_errors` of images given a batch at a time: ``add(gt, pred)`` (as
    depth_errors takes them) for each batch, then ``result()`` — the same DepthErrors as one
    call on all of them (the means are over images), without holding every GT map at once."""

    def __init__(self, dataset: str = "kitti", protocol: str = "paper", max_depth: "float | None" = None,
                 median_scaling: bool = True):
        validate.choice("dataset", dataset, tuple(MAX_DEPTH))
        validate.choice("protocol", protocol, PROTOCOLS)
        self.dataset, self.protocol, self.median_scaling = dataset, protocol, median_scaling
        self.max_depth = _max_depth(dataset, max_depth)
        self._rows: list = []
        self._scales: list = []

    def add(self, gt, pred) -> None:
        """One batch: gt (B,1,H,W) / (B,H,W) metres, pred (B,1,h,w) / (B,h,w) ≥ 0."""
        gt, pred = _as_depth("gt", gt), _as_depth("pred", pred)
        validate.same_size("pred", pred.shape[0], gt.shape[0], "batch size", "gt")
        pred = resize_pred(pred, tuple(gt.shape[-2:]), self.protocol)
        valid = valid_mask(gt, self.dataset, self.protocol, self.max_depth)
        for g, p, m in zip(gt.numpy(), pred.numpy(), valid.numpy()):
            if not m.any():
                self._scales.append(np.nan)
                continue
            p, scale = _scaled(g[m], p[m], self.protocol, self.max_depth, self.median_scaling)
            self._rows.append(image_errors(g[m], p))
            self._scales.append(scale)

    def result(self) -> DepthErrors:
        """The errors of every image added so far; ValueError when none had a valid pixel."""
        if not self._rows:
            raise ValueError(f"gt: no valid pixels ({MIN_GT[self.protocol]:g} < gt < {self.max_depth:g} m inside "
                             f"the {self.dataset}/{self.protocol} crop) in any of the {len(self._scales)} images")
        means = np.mean(self._rows, axis=0)
        return DepthErrors(**{k: float(v) for k, v in zip(ERROR_NAMES, means)}, scale=np.array(self._scales),
                           num_images=len(self._rows), skipped=len(self._scales) - len(self._rows))


def image_errors(g: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The nine errors (order of ``ERROR_NAMES``) of one image's valid pixels g, p (N,) > 0."""
    thresh = np.maximum(g / p, p / g)
    return np.array([
        np.mean(np.abs(g - p)),
        np.mean(np.abs(g - p) / g),
        np.mean((g - p) ** 2 / g),
        np.mean(np.abs(np.log10(g) - np.log10(p))),
        np.sqrt(np.mean((g - p) ** 2)),
        np.sqrt(np.mean((np.log(g) - np.log(p)) ** 2)),
        *[np.mean(thresh < 1.25 ** k) for k in (1, 2, 3)],
    ])


def scale_consistency(gt, pred, dataset: str = "kitti", protocol: str = "paper",
                      max_depth: "float | None" = None) -> ScaleConsistency:
    """Spread of the per-frame median-scaling ratios over a video.

    Args: gt, pred: (N,1,H,W) or (N,H,W), the N frames of one video (as :func:`depth_errors`);
        dataset, protocol, max_depth: as :func:`depth_errors`.
    Returns: ScaleConsistency(ratios (N',), median, std_normalised); a scale-consistent
        predictor has std_normalised ≈ 0. Frames without valid pixels are left out.
    """
    return ScaleConsistency.of(depth_errors(gt, pred, dataset, protocol, max_depth, median_scaling=True).scale)


def _scaled(g: np.ndarray, p: np.ndarray, protocol: str, max_depth: float,
            median_scaling: bool) -> "tuple[np.ndarray, float]":
    """Valid predictions (N,) after the protocol's scale and clamp, and the scale used."""
    if protocol == "train":
        p = np.clip(p, MIN_PRED, max_depth)
        scale = _lower_median(g) / _lower_median(p) if median_scaling else 1.0
        return p * scale, float(scale)
    scale = np.median(g) / np.median(p) if median_scaling else 1.0
    return np.clip(p * scale, MIN_PRED, max_depth), float(scale)


def _lower_median(x: np.ndarray) -> float:
    """torch.median's median: the lower of the two middle values for an even count."""
    k = (x.size - 1) // 2
    return float(np.partition(x, k)[k])


def _max_depth(dataset: str, max_depth: "float | None") -> float:
    validate.choice("dataset", dataset, tuple(MAX_DEPTH))
    if max_depth is None:
        return MAX_DEPTH[dataset]
    if isinstance(max_depth, bool) or not isinstance(max_depth, (int, float)) \
            or not np.isfinite(max_depth) or max_depth <= MIN_PRED:
        raise ValueError(f"max_depth: expected a finite number > {MIN_PRED:g} (metres), got {max_depth!r}")
    return float(max_depth)


def _as_depth(name: str, x) -> torch.Tensor:
    """A depth batch as a float64 CPU tensor (B,1,H,W), from (B,1,H,W) or (B,H,W)."""
    x = as_float64(name, x, "depth values")
    if x.dim() == 3:
        x = x.unsqueeze(1)
    if x.dim() != 4 or x.shape[1] != 1 or x.shape[0] == 0:
        raise ValueError(f"{name}: expected shape (B,1,H,W) or (B,H,W) with B ≥ 1, got {tuple(x.shape)}")
    if not torch.isfinite(x).all():
        raise ValueError(f"{name}: expected finite values, got {int((~torch.isfinite(x)).sum())} non-finite")
    if (x < 0).any():
        raise ValueError(f"{name}: expected depth ≥ 0, got minimum {float(x.min()):.4g}")
    return x
