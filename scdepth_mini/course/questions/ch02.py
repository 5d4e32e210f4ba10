"""Chapter 02 — differentiable inverse warping: uv_to_grid and inverse_warp (clean profile,
``align_corners=True``; the library's :mod:`scdepth_mini.warp`)."""
from __future__ import annotations

import torch

from scdepth_mini import geometry, warp
from scdepth_mini.course.questions.inputs import generator, intrinsics, size, small_pose, uniform
from scdepth_mini.course.registry import question

BORDER_EPS = 1e-3  # grid units: samples this close to the image border may round either way


def _grid(uv):
    return warp.uv_to_grid(uv)[0]


def _unclamped(uv: torch.Tensor) -> torch.Tensor:
    """Normalised coordinates (B,H,W,2) before the out-of-range rule."""
    h, w = uv.shape[-2:]
    return torch.stack([2 * uv[:, 0] / (w - 1) - 1, 2 * uv[:, 1] / (h - 1) - 1], -1)


def _grid_ignore(uv):
    """(B,H,W,2) True where a coordinate lies within rounding of ±1 (either answer is right)."""
    return ((_unclamped(uv).abs() - 1).abs() < 1e-5)


def _grid_edge():
    uv = geometry.pixel_grid(1, 3, 4).clone()  # exactly the corners: -1 and 1 stay in range
    return [{"uv": uv}, {"uv": uv - 0.75}]


@question("uv_to_grid", chapter="02", points=1, reference=_grid, ignore=_grid_ignore, edge=_grid_edge,
          hint="map column 0 to -1 and column W-1 to +1 (and the same for rows with H); then move "
               "every coordinate outside [-1, 1] to 2 so that grid_sample reads pure padding.")
def _grid_cases(seed: int) -> dict:
    g = generator(seed)
    b, h, w = size(g, 1, 2), size(g, 2, 6), size(g, 2, 7)
    uv = torch.stack([uniform(g, (b, h, w), -1.0, w), uniform(g, (b, h, w), -1.0, h)], 1)
    return {"uv": uv}


def _warp(img_src, depth_tgt, T_src_tgt, K):
    result = warp.inverse_warp(img_src, depth_tgt, T_src_tgt, K)
    return result.img, result.valid


def _warp_ignore(img_src, depth_tgt, T_src_tgt, K):
    """(B,1,H,W) True where the projection lands within BORDER_EPS of the border."""
    uv, _ = geometry.reproject(depth_tgt, K, T_src_tgt)
    near = ((_unclamped(uv).abs() - 1).abs() < BORDER_EPS).any(-1)
    return near.unsqueeze(1)


def _warp_edge():
    g = generator(11)
    img = uniform(g, (1, 3, 4, 5))
    depth = uniform(g, (1, 1, 4, 5), 1.0, 3.0)
    K = intrinsics(g, 1, 4, 5)
    far = torch.eye(4)[None].clone()
    far[0, 0, 3] = 50.0  # everything lands outside the source: valid 0, image 0
    return [{"img_src": img, "depth_tgt": depth, "T_src_tgt": torch.eye(4)[None], "K": K},
            {"img_src": img, "depth_tgt": depth, "T_src_tgt": far, "K": K}]


@question("inverse_warp", chapter="02", points=3, reference=_warp, ignore=_warp_ignore, edge=_warp_edge,
          rtol=1e-4, atol=1e-4, library=("reproject", "uv_to_grid", "sample", "WarpResult"),
          hint="back-project the target pixels with the target depth, move them with T_src_tgt "
               "(target -> source), project with K, normalise for grid_sample with "
               "align_corners=True and zero padding; valid is 1 where both normalised "
               "coordinates lie in [-1, 1].")
def _warp_cases(seed: int) -> dict:
    g = generator(seed)
    b, h, w = size(g, 1, 2), size(g, 4, 8), size(g, 5, 10)
    T = geometry.pose_vec_to_mat(small_pose(g, b, rot=0.05, trans=0.3))
    return {"img_src": uniform(g, (b, 3, h, w)), "depth_tgt": uniform(g, (b, 1, h, w), 1.0, 5.0),
            "T_src_tgt": T, "K": intrinsics(g, b, h, w)}
