"""Per-pixel loss maps and scalar loss terms of SC-Depth (layer 2).

Equation numbers refer to the IJCV paper: photometric loss Eq. 2 with SSIM Eq. 3,
smoothness Eq. 4, depth inconsistency Eq. 5, geometry consistency Eq. 6. The constants
and the exact arithmetic follow the authors' release (REFERENCE_FACTS §3); where the
release departs from the paper (first-order L1 smoothness on mean-normalised depth, the
masked-mean guard) the docstring says so. The full objective that combines these terms
over a 3-frame snippet is in :mod:`scdepth_mini.objective`.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

from scdepth_mini import geometry, masks, validate

C1 = 0.01 ** 2
C2 = 0.03 ** 2
STRUCTURES = ("ssim", "ncc")


def _pair(name_x: str, x, name_y: str, y) -> None:
    sizes = validate.tensor(name_x, x, ("B", "C", "H", "W"))
    validate.tensor(name_y, y, (sizes["B"], sizes["C"], sizes["H"], sizes["W"]))
    validate.same_kind(name_x, x, **{name_y: y})


class _Box3(torch.autograd.Function):
    """3×3 mean with stride 1 and no padding: (B,C,H+2,W+2) → (B,C,H,W).

    Bit-for-bit ``F.avg_pool2d(x, 3, 1)`` in both directions: the forward adds the nine
    shifted views in the kernel's row-major order and divides by 9; the backward adds
    grad/9 into the nine shifted views in the order avg_pool2d_backward visits outputs.
    Whole-tensor adds vectorise where the generic pooling kernel does not (about 2× faster
    on a CPU for the SSIM of a 256×832 batch).
    """

    @staticmethod
    def forward(ctx, x):
        h, w = x.shape[-2] - 2, x.shape[-1] - 2
        out = x[..., :h, :w].clone()
        for i in range(3):
            for j in range(3):
                if i or j:
                    out += x[..., i:i + h, j:j + w]
        return out / 9

    @staticmethod
    def backward(ctx, grad):
        h, w = grad.shape[-2:]
        g9 = grad / 9
        out = grad.new_zeros(*grad.shape[:-2], h + 2, w + 2)
        for i in (2, 1, 0):
            for j in (2, 1, 0):
                out[..., i:i + h, j:j + w] += g9
        return out


def box3(x: torch.Tensor) -> torch.Tensor:
    """3×3 box mean (B,C,H,W) → (B,C,H-2,W-2), identical to ``F.avg_pool2d(x, 3, 1)``."""
    if x.shape[-1] < 3 or x.shape[-2] < 3:
        raise ValueError(f"x: expected at least 3×3 pixels for a 3×3 window, got {tuple(x.shape)}")
    return _Box3.apply(x)


def _local_stats(x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """3×3 means, variances and covariance (each (B,C,H,W)) with reflection padding 1."""
    if min(x.shape[-2:]) < 2:
        raise ValueError(f"x: expected images of at least 2×2 pixels for a 3×3 window, got {tuple(x.shape)}")
    xp, yp = F.pad(x, (1, 1, 1, 1), mode="reflect"), F.pad(y, (1, 1, 1, 1), mode="reflect")
    mu_x, mu_y = box3(xp), box3(yp)
    return mu_x, mu_y, box3(xp * xp) - mu_x ** 2, box3(yp * yp) - mu_y ** 2, box3(xp * yp) - mu_x * mu_y


def ssim_loss_map(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """SSIM loss map (B,C,H,W) = clamp((1 − SSIM(x, y)) / 2, 0, 1), per channel (Eq. 3).

    x, y: (B,C,H,W). 3×3 average-pool windows, reflection padding, C1 = 0.01², C2 = 0.03².
    0 where x == y; at most 1.
    """
    _pair("x", x, "y", y)
    mu_x, mu_y, sigma_x, sigma_y, sigma_xy = _local_stats(x, y)
    num = (2 * mu_x * mu_y + C1) * (2 * sigma_xy + C2)
    den = (mu_x ** 2 + mu_y ** 2 + C1) * (sigma_x + sigma_y + C2)
    return torch.clamp((1 - num / den) / 2, 0, 1)


def ncc_loss_map(x: torch.Tensor, y: torch.Tensor, eps: float = 1e-4) -> torch.Tensor:
    """Zero-mean normalised cross-correlation loss map (B,C,H,W) in [0, 1], per channel.

    ``NCC = (σ_xy + eps) / sqrt((σ_x² + eps)(σ_y² + eps))`` over the same 3×3
    reflection-padded windows as SSIM (it is SSIM's structure term, without luminance and
    contrast); the map is clamp((1 − NCC)/2, 0, 1), so it drops into the place of the SSIM
    map for the paper's "NCC instead of SSIM" ablation. ``eps`` keeps flat patches finite:
    NCC(x, x) = 1 exactly, and a flat patch against a textured one tends to loss ½.
    """
    _pair("x", x, "y", y)
    _, _, sigma_x, sigma_y, sigma_xy = _local_stats(x, y)
    ncc = (sigma_xy + eps) / torch.sqrt((sigma_x.clamp_min(0) + eps) * (sigma_y.clamp_min(0) + eps))
    return torch.clamp((1 - ncc) / 2, 0, 1)


def photometric_map(img_tgt: torch.Tensor, img_warped: torch.Tensor, ssim_weight: float = 0.85,
                    structure: "str | None" = "ssim") -> torch.Tensor:
    """Per-pixel photometric error (B,C,H,W) of Eq. 2 (before any mask).

    ``(1 − w)·clamp(|I_t − I'_t|, 0, 1) + w·structural_map``, w = ``ssim_weight`` (0.85);
    ``structure`` "ssim" (paper), "ncc" (ablation) or None (clamped L1 alone).
    """
    _pair("img_tgt", img_tgt, "img_warped", img_warped)
    l1 = (img_tgt - img_warped).abs().clamp(0, 1)
    if structure is None:
        return l1
    validate.choice("structure", structure, STRUCTURES)
    smap = ssim_loss_map if structure == "ssim" else ncc_loss_map
    return (1 - ssim_weight) * l1 + ssim_weight * smap(img_tgt, img_warped)


def depth_inconsistency(depth_computed: torch.Tensor, depth_sampled: torch.Tensor) -> torch.Tensor:
    """D_diff (B,1,H,W) = clamp(|D_b^a − D'_b| / (D_b^a + D'_b), 0, 1) (Eq. 5).

    depth_computed: (B,1,H,W) target points' z in the source camera (> 0);
    depth_sampled: (B,1,H,W) source depth sampled there (≥ 0; 0 outside the image).
    Symmetric, scale-free, 0 for a consistent pair.
    """
    _pair("depth_computed", depth_computed, "depth_sampled", depth_sampled)
    return ((depth_computed - depth_sampled).abs() / (depth_computed + depth_sampled)).clamp(0, 1)


def smoothness_loss(depth: torch.Tensor, img: torch.Tensor) -> torch.Tensor:
    """Edge-aware first-order smoothness of one depth map (scalar), the release's form of Eq. 4.

    depth: (B,1,H,W); img: (B,C,H,W) guiding image. The depth is divided by its per-image
    mean (+1e-7) so the term is scale-free; ``mean(|∂x d|·exp(−mean_c|∂x I|)) +`` the same
    in y. The paper writes a squared term on D; the release uses this L1 one.
    """
    sizes = validate.tensor("depth", depth, ("B", 1, "H", "W"))
    validate.tensor("img", img, (sizes["B"], None, sizes["H"], sizes["W"]))
    validate.same_kind("depth", depth, img=img)
    if min(sizes["H"], sizes["W"]) < 2:
        raise ValueError(f"depth: expected at least 2×2 pixels for image gradients, got {tuple(depth.shape)}")
    d = depth / (depth.mean(2, True).mean(3, True) + 1e-7)
    grad_d_x = (d[:, :, :, :-1] - d[:, :, :, 1:]).abs()
    grad_d_y = (d[:, :, :-1, :] - d[:, :, 1:, :]).abs()
    grad_i_x = (img[:, :, :, :-1] - img[:, :, :, 1:]).abs().mean(1, keepdim=True)
    grad_i_y = (img[:, :, :-1, :] - img[:, :, 1:, :]).abs().mean(1, keepdim=True)
    return (grad_d_x * torch.exp(-grad_i_x)).mean() + (grad_d_y * torch.exp(-grad_i_y)).mean()


def ground_contact_loss(depth: torch.Tensor, K: torch.Tensor, margin: float) -> torch.Tensor:
    """The ground-contact term (NOT in the paper): a scalar ≥ 0 that sets floating pixels back on the ground.

    depth: (B,1,H,W) > 0, a frame's predicted depth; K: (B,3,3) or (3,3) its intrinsics at that
    size; margin > 0 in log depth. For the pixels that float (:func:`masks.floating_pixels`: below
    the horizon and nearer, by more than ``margin``, than the farthest pixel beneath them) the mean
    over all B·H·W pixels of ``b − log D``, ``b`` the log of that farthest depth beneath, held fixed
    (no gradient): it pushes a floating pixel's depth out to the ground at its foot, where an
    object standing there has its depth. 0 when nothing floats.
    """
    floats, beneath = masks.floating_pixels(depth, K, margin)
    gap = torch.where(floats, beneath - depth.clamp(min=1e-12).log(), torch.zeros_like(depth))
    return gap.mean()


def masked_mean(x: torch.Tensor, mask: torch.Tensor, min_count: float = 0) -> torch.Tensor:
    """Mean of x (B,C,H,W) over the mask (B,1,H,W) (broadcast to x's channels): a scalar.

    ``sum(x·m) / sum(m)`` when the channel-expanded ``sum(m) > min_count``, else exactly 0
    (with zero gradient, never NaN). The release uses ``min_count = 10000``, so every
    image smaller than about 100×100 pixels gets a zero loss there.
    """
    return grouped_masked_mean(x, mask, 1, min_count)[0]


def grouped_masked_mean(x: torch.Tensor, mask: torch.Tensor, groups: int,
                        min_count: float = 0) -> torch.Tensor:
    """:func:`masked_mean` of each of ``groups`` equal slices of the batch: a (groups,) tensor.

    x: (G·B,C,H,W), mask: (G·B,1,H,W); slice g is rows g·B … (g+1)·B − 1.
    """
    validate.tensor("x", x, (None, None, None, None))
    validate.tensor("mask", mask, (x.shape[0], None, x.shape[2], x.shape[3]))
    if x.shape[0] % groups:
        raise ValueError(f"groups: expected a divisor of the batch size {x.shape[0]}, got {groups}")
    m = mask.expand_as(x)
    if groups == 1:  # one full reduction, the same arithmetic as the release's .sum()
        num, den = (x * m).sum().reshape(1), m.sum().reshape(1)
    else:
        num, den = (x * m).reshape(groups, -1).sum(1), m.reshape(groups, -1).sum(1)
    return torch.where(den > min_count, num / den.clamp_min(1e-12), torch.zeros_like(num))


def pose_cycle(T_src_tgt: torch.Tensor, T_tgt_src: torch.Tensor) -> torch.Tensor:
    """How far the two PoseNet passes of one pair are from being inverses (a scalar ≥ 0).

    T_src_tgt, T_tgt_src: (B,6) Euler pose vectors or (B,3,4)/(B,4,4) matrices of the same
    pair, target → source and source → target. Returns the mean over the batch and the six
    components of |ξ(T_src_tgt · T_tgt_src)|, ξ = :func:`~scdepth_mini.geometry.mat_to_pose_vec`
    (metres in the network's units, and radians): 0 exactly when the two are inverses.
    Not in the paper: nothing in Eq. 1 ties the two passes together, so each direction can
    drift on its own (LossConfig.w_pose_cycle turns it into a training term).
    """
    A = geometry.as_matrix(T_src_tgt, "T_src_tgt")
    B = geometry.as_matrix(T_tgt_src, "T_tgt_src")
    if A.shape[0] != B.shape[0]:
        raise ValueError(f"T_tgt_src: expected the batch size of T_src_tgt ({A.shape[0]}), got {B.shape[0]}")
    return geometry.mat_to_pose_vec(A @ B.to(A.dtype)).abs().mean()
