"""An independent, op-by-op statement of the authors' released loss step.

Written from REFERENCE_FACTS.md §1-3 (not from the library): one directed pair at a time,
five separate SSIM pools, in-place coordinate forcing, Python-level masked-mean guard.
Tests use it as the oracle for ``profile="official"``; ``benchmarks/bench_loss.py`` uses it
as the timing baseline ("the release"). It deliberately shares no code with scdepth_mini.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F


def euler2mat(angle):
    """(B,3) → (B,3,3), R = Rx @ Ry @ Rz."""
    x, y, z = angle[:, 0], angle[:, 1], angle[:, 2]
    zeros, ones = torch.zeros_like(z), torch.ones_like(z)
    zmat = torch.stack([torch.cos(z), -torch.sin(z), zeros, torch.sin(z), torch.cos(z), zeros,
                        zeros, zeros, ones], 1).reshape(-1, 3, 3)
    ymat = torch.stack([torch.cos(y), zeros, torch.sin(y), zeros, ones, zeros,
                        -torch.sin(y), zeros, torch.cos(y)], 1).reshape(-1, 3, 3)
    xmat = torch.stack([ones, zeros, zeros, zeros, torch.cos(x), -torch.sin(x),
                        zeros, torch.sin(x), torch.cos(x)], 1).reshape(-1, 3, 3)
    return xmat @ ymat @ zmat


def pose_vec2mat(vec):
    """(B,6) → (B,3,4)."""
    return torch.cat([euler2mat(vec[:, 3:]), vec[:, :3].unsqueeze(-1)], 2)


def inverse_warp(img, depth, ref_depth, pose, K):
    b, _, h, w = img.shape
    i_range = torch.arange(0, h, dtype=depth.dtype).view(1, h, 1).expand(1, h, w)
    j_range = torch.arange(0, w, dtype=depth.dtype).view(1, 1, w).expand(1, h, w)
    pix = torch.stack((j_range, i_range, torch.ones(1, h, w, dtype=depth.dtype)), 1)
    pix = pix[:, :, :h, :w].expand(b, 3, h, w).reshape(b, 3, -1)
    cam = (K.inverse() @ pix).reshape(b, 3, h, w) * depth
    proj = K @ pose_vec2mat(pose)
    pcoords = proj[:, :, :3] @ cam.reshape(b, 3, -1) + proj[:, :, -1:]
    X, Y, Z = pcoords[:, 0], pcoords[:, 1], pcoords[:, 2].clamp(min=1e-3)
    X_norm = 2 * (X / Z) / (w - 1) - 1
    Y_norm = 2 * (Y / Z) / (h - 1) - 1
    X_mask = ((X_norm > 1) + (X_norm < -1)).detach()
    X_norm[X_mask] = 2
    Y_mask = ((Y_norm > 1) + (Y_norm < -1)).detach()
    Y_norm[Y_mask] = 2
    grid = torch.stack([X_norm, Y_norm], 2).reshape(b, h, w, 2)
    warped = F.grid_sample(img, grid, padding_mode="zeros", align_corners=False)
    valid = (grid.abs().max(dim=-1)[0] <= 1).unsqueeze(1).float()
    projected_depth = F.grid_sample(ref_depth, grid, padding_mode="zeros", align_corners=False)
    return warped, valid, projected_depth, Z.reshape(b, 1, h, w)


def ssim(x, y):
    pool = lambda t: F.avg_pool2d(t, 3, 1)  # noqa: E731
    x, y = F.pad(x, (1, 1, 1, 1), mode="reflect"), F.pad(y, (1, 1, 1, 1), mode="reflect")
    mu_x, mu_y = pool(x), pool(y)
    sigma_x = pool(x ** 2) - mu_x ** 2
    sigma_y = pool(y ** 2) - mu_y ** 2
    sigma_xy = pool(x * y) - mu_x * mu_y
    n = (2 * mu_x * mu_y + 0.01 ** 2) * (2 * sigma_xy + 0.03 ** 2)
    d = (mu_x ** 2 + mu_y ** 2 + 0.01 ** 2) * (sigma_x + sigma_y + 0.03 ** 2)
    return torch.clamp((1 - n / d) / 2, 0, 1)


def mean_on_mask(diff, valid_mask):
    mask = valid_mask.expand_as(diff)
    if mask.sum() > 10000:
        return (diff * mask).sum() / mask.sum()
    return torch.tensor(0).float()


def pairwise(tgt_img, ref_img, tgt_depth, ref_depth, pose, K):
    warped, valid, projected_depth, computed_depth = inverse_warp(ref_img, tgt_depth, ref_depth, pose, K)
    diff_img = (tgt_img - warped).abs().clamp(0, 1)
    diff_depth = ((computed_depth - projected_depth).abs() / (computed_depth + projected_depth)).clamp(0, 1)
    auto = (diff_img.mean(dim=1, keepdim=True) < (tgt_img - ref_img).abs().mean(dim=1, keepdim=True)).float()
    valid = auto * valid
    diff_img = 0.15 * diff_img + 0.85 * ssim(tgt_img, warped)
    diff_img = diff_img * (1 - diff_depth)
    return mean_on_mask(diff_img, valid), mean_on_mask(diff_depth, valid)


def smooth(depth, img):
    d = depth / (depth.mean(2, True).mean(3, True) + 1e-7)
    gx = torch.abs(d[:, :, :, :-1] - d[:, :, :, 1:])
    gy = torch.abs(d[:, :, :-1, :] - d[:, :, 1:, :])
    ix = torch.mean(torch.abs(img[:, :, :, :-1] - img[:, :, :, 1:]), 1, keepdim=True)
    iy = torch.mean(torch.abs(img[:, :, :-1, :] - img[:, :, 1:, :]), 1, keepdim=True)
    gx *= torch.exp(-ix)
    gy *= torch.exp(-iy)
    return gx.mean() + gy.mean()


def loss_step(tgt_img, ref_imgs, tgt_depth, ref_depths, poses, poses_inv, K):
    """Total, photo, geometry, smooth for one snippet (single scale, the release's defaults)."""
    photo = geometry = 0
    for ref_img, ref_depth, pose, pose_inv in zip(ref_imgs, ref_depths, poses, poses_inv):
        p1, g1 = pairwise(tgt_img, ref_img, tgt_depth, ref_depth, pose, K)
        p2, g2 = pairwise(ref_img, tgt_img, ref_depth, tgt_depth, pose_inv, K)
        photo += p1 + p2
        geometry += g1 + g2
    s = smooth(tgt_depth, tgt_img)
    for ref_depth, ref_img in zip(ref_depths, ref_imgs):
        s += smooth(ref_depth, ref_img)
    return 1.0 * photo + 0.1 * s + 0.5 * geometry, photo, geometry, s
