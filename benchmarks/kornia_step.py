"""The SC-Depth loss step assembled from kornia's functions, for timing only (bench_loss.py).

Same structure as the release (4 directed pairs, auto-mask, self-mask, L1 + SSIM, masked
means, smoothness on mean-normalised depth), but each piece is kornia's: pose from
axis-angle, depth_to_3d_v2, transform_points, project_points, normalize_pixel_coordinates,
ssim_loss (3×3 Gaussian window), inverse_depth_smoothness_loss. Its numbers differ from the
release's (other window, other normalisation); only its time is compared.
"""
import kornia
import torch
import torch.nn.functional as F
from kornia.geometry import conversions, depth as kdepth, linalg
from kornia.geometry.camera import perspective


def pose_matrix(vec):
    """(B,6) [t, axis-angle] → (B,4,4)."""
    T = torch.eye(4, dtype=vec.dtype).repeat(vec.shape[0], 1, 1)
    T[:, :3, :3] = conversions.axis_angle_to_rotation_matrix(vec[:, 3:])
    T[:, :3, 3] = vec[:, :3]
    return T


def pair(tgt, src, d_tgt, d_src, pose, K):
    b, _, h, w = tgt.shape
    pts = kdepth.depth_to_3d_v2(d_tgt[:, 0], K).reshape(b, -1, 3)  # (B,HW,3) target camera
    pts_src = linalg.transform_points(pose_matrix(pose), pts)      # (B,HW,3) source camera
    z = pts_src[..., 2].clamp(min=1e-3)
    uv = perspective.project_points(pts_src, K[:, None])            # (B,HW,2)
    grid = conversions.normalize_pixel_coordinates(uv, h, w).reshape(b, h, w, 2)
    warped = F.grid_sample(src, grid, align_corners=True)
    d_sampled = F.grid_sample(d_src, grid, align_corners=True)
    valid = (grid.abs().amax(-1) <= 1)[:, None].float()
    z = z.reshape(b, 1, h, w)
    diff_depth = ((z - d_sampled).abs() / (z + d_sampled)).clamp(0, 1)
    l1 = (tgt - warped).abs().clamp(0, 1)
    mask = (l1.mean(1, True) < (tgt - src).abs().mean(1, True)).float() * valid
    photo_map = (0.15 * l1 + 0.85 * kornia.losses.ssim_loss(tgt, warped, 3, reduction="none")) * (1 - diff_depth)
    m3 = mask.expand_as(photo_map)
    return (photo_map * m3).sum() / m3.sum().clamp_min(1), (diff_depth * mask).sum() / mask.sum().clamp_min(1)


def loss_step(imgs, depths, poses, K):
    photo = geometry = 0
    for i, (src, d_src) in enumerate(((imgs[0], depths[0]), (imgs[2], depths[2]))):
        p1, g1 = pair(imgs[1], src, depths[1], d_src, poses[i], K)
        p2, g2 = pair(src, imgs[1], d_src, depths[1], poses[2 + i], K)
        photo, geometry = photo + p1 + p2, geometry + g1 + g2
    smooth = sum(kornia.losses.inverse_depth_smoothness_loss(d / d.mean((2, 3), True), im)
                 for d, im in zip(depths, imgs))
    return photo + 0.1 * smooth + 0.5 * geometry, photo, geometry, smooth
