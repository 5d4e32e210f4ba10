"""Differentiable inverse warping (layer 1: imports only ``geometry``).

To reconstruct the target view from a source view we back-project every target pixel with
the target depth, move the points into the source camera with ``T_src_tgt``, project them
and bilinearly sample the source image there (SC-Depth §3.2, after Jaderberg et al.).

Every ``grid_sample`` of the project goes through :func:`sample`, and the pixel → [-1, 1]
normalisation lives in :func:`uv_to_grid` beside it: the two must agree on
``align_corners``. The authors' release normalises with ``2u/(W-1) - 1`` (which is the
``align_corners=True`` convention) but samples with ``align_corners=False``; profile
``official`` keeps that pairing (a zero-pose warp then resamples the image by up to half a
pixel), profile ``clean`` uses ``align_corners=True`` so a zero-pose warp is the identity.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from scdepth_mini import geometry, validate

PADDING_MODES = ("zeros", "border")
OUT_OF_RANGE = 2.0  # the release moves out-of-range samples here so they read pure padding


@dataclass(frozen=True)
class WarpResult:
    """The source image seen from the target camera.

    img: (B,C,H,W) source image sampled at the projections of the target pixels (paper I'_a).
    valid: (B,1,H,W) float, 1 where the projection lands inside the source image.
    depth_computed: (B,1,H,W) z-depth of the target points in the source camera (paper
        D_b^a), clamped to ≥ 1e-3.
    depth_sampled: (B,1,H,W) source depth sampled at the projections (paper D'_b), or None
        when no source depth was given.
    uv_src: (B,2,H,W) where each target pixel lands in the source image, in pixels.
    """
    img: torch.Tensor
    valid: torch.Tensor
    depth_computed: torch.Tensor
    depth_sampled: "torch.Tensor | None"
    uv_src: torch.Tensor


def uv_to_grid(uv: torch.Tensor, profile: str = "clean", padding_mode: str = "zeros",
               size: "tuple[int, int] | None" = None) -> tuple[torch.Tensor, bool]:
    """Normalise pixel coordinates for ``grid_sample``.

    Args:
        uv: (B,2,H,W) pixel coordinates (u = column) into an image of the same size H×W
            as the grid itself (source and target views share one camera), or of ``size``
            (H, W) when given (a grid of some of the image's pixels, pose_refine's).
        profile: "clean" or "official" (see the module docstring).
        padding_mode: "zeros" moves every coordinate with |x_n| > 1 to 2, as the release
            does, so out-of-range samples read pure zeros; "border" leaves them.
    Returns: grid (B,H,W,2) in [-1, 1] for the in-range part, and the ``align_corners``
        flag that :func:`sample` must use with it.
    """
    validate.choice("profile", profile, geometry.PROFILES)
    validate.choice("padding_mode", padding_mode, PADDING_MODES)
    h, w = uv.shape[-2:] if size is None else size
    x = 2 * uv[:, 0] / (w - 1) - 1 if w > 1 else torch.zeros_like(uv[:, 0])
    y = 2 * uv[:, 1] / (h - 1) - 1 if h > 1 else torch.zeros_like(uv[:, 1])
    if padding_mode == "zeros":
        far = torch.full_like(x, OUT_OF_RANGE)
        x = torch.where((x > 1) | (x < -1), far, x)
        y = torch.where((y > 1) | (y < -1), far, y)
    return torch.stack([x, y], -1), profile == "clean"


def sample(img: torch.Tensor, grid: torch.Tensor, align_corners: bool,
           padding_mode: str = "zeros") -> torch.Tensor:
    """Bilinear ``grid_sample`` of img (B,C,H,W) at grid (B,H',W',2) → (B,C,H',W')."""
    return F.grid_sample(img, grid, mode="bilinear", padding_mode=padding_mode, align_corners=align_corners)


def inverse_warp(img_src: torch.Tensor, depth_tgt: torch.Tensor, T_src_tgt: torch.Tensor,
                 K: torch.Tensor, depth_src: "torch.Tensor | None" = None,
                 padding_mode: str = "zeros", profile: str = "clean") -> WarpResult:
    """Reconstruct the target view by sampling the source image (SC-Depth Fig. 2 / §3.2).

    Args:
        img_src: (B,C,H,W) source image.
        depth_tgt: (B,1,H,W) target z-depth, > 0.
        T_src_tgt: (B,4,4), (B,3,4) or Euler pose vector (B,6) moving target-camera points
            into the source camera (what PoseNet(img_tgt, img_src) predicts).
        K: (B,3,3) or (3,3) intrinsics shared by both views, pixels.
        depth_src: optional (B,1,H,W) source depth, sampled alongside the image (paper D'_b).
        padding_mode: "zeros" or "border".
        profile: "clean" (zero pose = identity) or "official" (the release's sampling).
    Returns: :class:`WarpResult`.

    >>> import torch
    >>> img = torch.rand(1, 3, 4, 5); d = torch.ones(1, 1, 4, 5); K = torch.eye(3)
    >>> bool(torch.equal(inverse_warp(img, d, torch.eye(4)[None], K).img, img))
    True
    """
    sizes = validate.tensor("img_src", img_src, ("B", None, "H", "W"))
    dims = (sizes["B"], 1, sizes["H"], sizes["W"])
    validate.tensor("depth_tgt", depth_tgt, dims)
    if depth_src is not None:
        validate.tensor("depth_src", depth_src, dims)
    T = geometry.as_matrix(T_src_tgt, "T_src_tgt")
    validate.same_size("T_src_tgt", T.shape[0], sizes["B"], "batch size", "img_src")
    K = geometry.intrinsics(K, sizes["B"])
    validate.same_kind("img_src", img_src, depth_tgt=depth_tgt, depth_src=depth_src, T_src_tgt=T, K=K)
    for name, d in (("depth_tgt", depth_tgt), ("depth_src", depth_src)):
        if d is not None:
            validate.positive_finite(name, d.detach())
    uv_src, depth_computed = geometry.reproject(depth_tgt, K, T, profile)
    grid, align = uv_to_grid(uv_src, profile, padding_mode)
    img = sample(img_src, grid, align, padding_mode)
    valid = (grid.abs().amax(-1) <= 1).unsqueeze(1).to(img_src.dtype)
    depth_sampled = None if depth_src is None else sample(depth_src, grid, align, padding_mode)
    return WarpResult(img, valid, depth_computed, depth_sampled, uv_src)

