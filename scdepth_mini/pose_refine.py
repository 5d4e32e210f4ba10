"""Photometric pose refinement: a few robust Gauss-Newton steps on one pair's pose (layer 2).

NOT in the paper or the release. PoseNet regresses a pose from two images in one pass; on the
corridor its translation direction is off by ~1° with a systematic bias, and DepthNet learns
the walls bent to fit it. Before the loss, :func:`refine_pose` moves each predicted pose to
(near) the minimum of the photometric residual with the current depth held (direct image
alignment, as in DSO / LSD-SLAM), and the loss is taken at the refined pose
(``TrainConfig.pose_refine``). The correction is a constant: gradients still reach PoseNet
through ``correction @ T``.

Residual: ``r = I_src(π(K · exp(δ) T X)) − I_tgt`` over every valid pixel and channel, with
X = D_tgt · K⁻¹[u, v, 1]ᵀ; δ = (t, ω) a left perturbation (the Euler pose vector near 0,
``geometry.pose_vec_to_mat``). The Jacobian is the source image's slope along the pixel step
each δ component makes (∂uv/∂δ in closed form, :func:`pose_jacobian`; the slope a secant,
:func:`residual_system`). Each step
solves ``(JᵀWJ + λ diag) δ = −JᵀWr`` with Cauchy weights ``W = 1 / (1 + (r/c)²)``, so pixels
that no rigid motion explains (a moving car, occlusions) weigh little.
"""
from __future__ import annotations

import torch

import scdepth_mini.geometry as geometry
import scdepth_mini.validate as validate
import scdepth_mini.warp as warp

DAMPING = 1e-6  # λ, relative to JᵀWJ's diagonal (Levenberg's damping; keeps a flat direction finite)
SECANT_STEPS = (1e-3,) * 3 + (1e-4,) * 3  # ε of δ = (t, ω) for the Jacobian's secants (depth's units, radians)


def pose_jacobian(pts_src: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """∂uv/∂δ (B,2,6,N) of the projection of ``exp(δ) · X`` at δ = 0.

    pts_src: (B,3,N) points X = (x, y, z) in the source camera (z > 0); K: (B,3,3).
    δ = (tx, ty, tz, ωx, ωy, ωz) with ∂X/∂t = I, ∂X/∂ω = −[X]ₓ, and u = fx x/z + cx,
    v = fy y/z + cy, so (a = x/z, b = y/z):
    ∂u/∂δ = fx (1/z, 0, −a/z, −ab, 1 + a², −b),  ∂v/∂δ = fy (0, 1/z, −b/z, −(1 + b²), ab, a).
    """
    x, y, z = pts_src.unbind(1)
    a, b, iz = x / z, y / z, 1 / z
    zero = torch.zeros_like(z)
    fx, fy = K[:, 0, 0, None, None], K[:, 1, 1, None, None]
    du = torch.stack([iz, zero, -a * iz, -a * b, 1 + a * a, -b], 1)
    dv = torch.stack([zero, iz, -b * iz, -(1 + b * b), a * b, a], 1)
    return torch.stack([fx * du, fy * dv], 1)


def residual_system(img_tgt: torch.Tensor, img_src: torch.Tensor, depth_tgt: torch.Tensor,
                    T_src_tgt: torch.Tensor, K: torch.Tensor, profile: str = "clean", jacobian: bool = True,
                    stride: int = 1) -> tuple[torch.Tensor, "torch.Tensor | None"]:
    """The residual r (B,C·N) of reconstructing ``img_tgt`` from ``img_src`` at ``T_src_tgt``
    (B,4,4), and its Jacobian J (B,C·N,6) with respect to δ (None with ``jacobian=False``);
    pixels that project outside the source have r = 0 and J = 0. Images (B,C,H,W), depth
    (B,1,H,W), K (B,3,3). ``stride``: only every stride-th target pixel along each axis
    (N = ⌈H/s⌉·⌈W/s⌉), each still sampled at its exact position in the full-size source.

    Column k of J is a secant: the source sampled at ``uv + ε_k ∂uv/∂δ_k`` minus at ``uv``,
    over ε_k (:data:`SECANT_STEPS`). For the corridor network at 96x320 (depth ≈ 0.4 units,
    |t| ≈ 0.02 a frame) the translation steps move pixels by a median 0.5 px, the rotation
    steps by 0.02 px. The bilinear sample's exact derivative is constant between pixel centres
    and jumps at each; with it and that network's depth the translation direction came out worse
    than PoseNet's (median 1.28° against 1.07°, central differences of the image 0.87°, these
    secants 0.60°; 19 held-out pairs, two steps). The steps are in the depth's units: with the
    true depth in metres (|t| ≈ 0.6) they move pixels by hundredths of a pixel, and steps of |t|/20
    instead recovered a rendered motion less well (0.88° against 0.32°, tests).
    """
    b, c, full_h, full_w = img_tgt.shape
    img_tgt, depth_tgt = img_tgt[..., ::stride, ::stride], depth_tgt[..., ::stride, ::stride]
    h, w = depth_tgt.shape[-2:]
    pts = geometry.transform(T_src_tgt, _strided_points(depth_tgt, K, stride))  # (B,3,h,w), source camera
    uv, _ = geometry.project(pts, K)  # only the pixels the fit uses, each projected once
    pts = pts.reshape(b, 3, h * w)
    steps = torch.tensor((0.0,) + (SECANT_STEPS if jacobian else ()), dtype=uv.dtype, device=uv.device)
    n = len(steps)
    uv_all = uv.reshape(b, 2, 1, h * w)
    if jacobian:
        d_uv = torch.cat([torch.zeros_like(pts[:, :2, None]), pose_jacobian(pts, K)], 2)  # (B,2,7,N)
        uv_all = uv_all + steps.view(1, 1, n, 1) * d_uv  # the base and the six moves
    grid, align = warp.uv_to_grid(uv_all.transpose(1, 2).reshape(b * n, 2, h, w), profile, "zeros",
                                  (full_h, full_w))
    grid = grid.reshape(b, n * h, w, 2)  # the sample sets stacked along the rows
    sampled = warp.sample(img_src, grid, align, "zeros").reshape(b, c, n, h * w)
    keep = (grid.abs().amax(-1) <= 1).reshape(b, 1, n, h * w).all(2).to(img_tgt.dtype)  # (B,1,N)
    base = sampled[:, :, 0]
    r = ((base - img_tgt.reshape(b, c, h * w)) * keep).reshape(b, c * h * w)
    if not jacobian:
        return r, None
    J = (sampled[:, :, 1:] - base[:, :, None]) / steps[1:].view(1, 1, 6, 1) * keep[:, :, None]
    return r, J.permute(0, 1, 3, 2).reshape(b, c * h * w, 6)


def _strided_points(depth: torch.Tensor, K: torch.Tensor, stride: int) -> torch.Tensor:
    """3-D points (B,3,h,w) of the target pixels (s·i, s·j) whose depths ``depth`` (B,1,h,w) holds."""
    K = geometry.intrinsics(K, depth.shape[0]).clone()
    K[:, :2] = K[:, :2] / stride  # pixel (s·i, s·j) of K is pixel (i, j) of K / s (centres at integers)
    return geometry.unproject(depth, K)


def robust_cost(r: torch.Tensor, robust_scale: float) -> torch.Tensor:
    """The Cauchy cost Σ log(1 + (r/c)²) per batch element (B,) of residuals r (B,M)."""
    return torch.log1p((r.double() / robust_scale) ** 2).sum(-1)


def gauss_newton_step(r: torch.Tensor, J: torch.Tensor, robust_scale: float) -> torch.Tensor:
    """δ (B,6) solving ``(JᵀWJ + λ diag(JᵀWJ)) δ = −JᵀWr`` with the Cauchy weights
    ``W = 1/(1 + (r/c)²)`` (r (B,M), J (B,M,6)); a non-finite solution is 0."""
    Jw = J * (1 / (1 + (r / robust_scale) ** 2))[..., None]
    H = (Jw.transpose(1, 2) @ J).double()
    eye6 = torch.eye(6, dtype=H.dtype, device=H.device)
    H = H + DAMPING * torch.diag_embed(torch.diagonal(H, dim1=1, dim2=2)) + 1e-12 * eye6
    delta = -torch.linalg.solve(H, (Jw.transpose(1, 2) @ r[..., None]).double())[..., 0]
    return torch.where(torch.isfinite(delta).all(-1, keepdim=True), delta, torch.zeros_like(delta))


@torch.no_grad()
def refine_pose(img_tgt: torch.Tensor, img_src: torch.Tensor, depth_tgt: torch.Tensor,
                T_src_tgt: torch.Tensor, K: torch.Tensor, iters: int = 2, robust_scale: float = 0.1,
                profile: str = "clean", stride: int = 1) -> torch.Tensor:
    """The correction D (B,4,4) that up to ``iters`` Gauss-Newton steps find: ``D @ T_src_tgt``
    fits the images at least as well as ``T_src_tgt``. Nothing here is differentiated (D is a
    constant for the caller).

    img_tgt, img_src: (B,C,H,W) (normalised, as the loss sees them); depth_tgt: (B,1,H,W) > 0;
    T_src_tgt: (B,6)/(B,3,4)/(B,4,4) target → source; K: (B,3,3) or (3,3). robust_scale: c of
    the Cauchy weights, in the images' units. stride: fit every stride-th pixel along each
    axis (:func:`residual_system`; about stride² times cheaper). A step that does not lower the pair's robust cost
    (:func:`robust_cost`; a textureless pair, an overshoot) is undone and ends that pair's
    refinement, so D is the identity where nothing fits better.
    """
    sizes = validate.tensor("img_tgt", img_tgt, ("B", "C", "H", "W"))
    validate.tensor("img_src", img_src, tuple(img_tgt.shape))
    validate.tensor("depth_tgt", depth_tgt, (sizes["B"], 1, sizes["H"], sizes["W"]))
    if isinstance(iters, bool) or not isinstance(iters, int) or iters < 0:
        raise ValueError(f"iters: expected an int ≥ 0, got {iters!r}")
    if not (isinstance(robust_scale, (int, float)) and robust_scale > 0):
        raise ValueError(f"robust_scale: expected a positive number, got {robust_scale!r}")
    if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
        raise ValueError(f"stride: expected an int ≥ 1, got {stride!r}")
    T, depth_tgt = geometry.as_matrix(T_src_tgt, "T_src_tgt").detach(), depth_tgt.detach()
    K = geometry.intrinsics(K, sizes["B"])
    D = torch.eye(4, dtype=T.dtype, device=T.device).repeat(T.shape[0], 1, 1)
    active = torch.ones(T.shape[0], dtype=torch.bool, device=T.device)
    best = None
    for it in range(iters + 1):
        r, J = residual_system(img_tgt, img_src, depth_tgt, D @ T, K, profile, it < iters, stride)
        cost = robust_cost(r, robust_scale)
        if best is not None:
            better = active & (cost < best[1])
            D = torch.where(better[:, None, None], D, best[0])  # undo the steps that did not help
            active, best = better, (D, torch.where(better, cost, best[1]))
        else:
            best = (D, cost)
        if it == iters or not active.any():
            return D
        delta = gauss_newton_step(r, J, robust_scale) * active[:, None]
        D = geometry.pose_vec_to_mat(delta.to(T.dtype)) @ D
    return D


def refine_snippet_poses(img_tgt: torch.Tensor, imgs_src: list, depth_tgt, depths_src: list, poses: list,
                         poses_inv: list, K: torch.Tensor, iters: int, profile: str = "clean",
                         stride: int = 1) -> tuple[list, list]:
    """A snippet's PoseNet poses, each refined (:func:`refine_pose`) with the full-size depth of
    the view it warps from: per source, ``T_src_tgt`` with ``depth_tgt`` and ``T_tgt_src`` with
    that source's depth. Depths are (B,1,H,W) or lists over scales (index 0 full size); poses
    (B,6)/(B,4,4). Returns (refined T_src_tgt list, refined T_tgt_src list) as ``D @ T``
    (B,4,4), differentiable in T; ``stride`` as :func:`refine_pose`'s. The 2S pairs are refined in
    one call, stacked along the batch (each element's steps are its own: the same corrections
    as one call per pair, in fewer, larger operations). A weakly rectified source's black border
    is not masked out here (the Cauchy weights make its large residuals count little)."""
    def full(d):
        return d if isinstance(d, torch.Tensor) else d[0]

    S, B = len(imgs_src), img_tgt.shape[0]
    T = torch.cat([geometry.as_matrix(P, "T_src_tgt") for P in poses] +
                  [geometry.as_matrix(P, "T_tgt_src") for P in poses_inv])
    D = refine_pose(torch.cat([img_tgt] * S + list(imgs_src)), torch.cat(list(imgs_src) + [img_tgt] * S),
                    torch.cat([full(depth_tgt)] * S + [full(d) for d in depths_src]), T,
                    geometry.intrinsics(K, B).repeat(2 * S, 1, 1), iters, profile=profile, stride=stride)
    refined = list((D @ T).split(B))
    return refined[:S], refined[S:]
