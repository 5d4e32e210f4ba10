"""The loss is blind to a global scale (depth and translation × f), as the paper's Eq. 1 must be:
monocular video fixes depth only up to scale. Which terms keep that, in value and in gradient."""
import math

import pytest
import torch
import torch.nn.functional as F

from scdepth_mini import LossConfig, geometry, masks, snippet_loss
from scdepth_mini.pose_refine import refine_snippet_poses

CFG = LossConfig(use_auto_mask=False, num_scales=2, pyramid=True, floating_margin=0.05, min_valid=0)


def snippet(b=2, h=48, w=96, seed=0):
    """Smooth random images, depths (with a near patch that floats below c_y) and small poses."""
    g = torch.Generator().manual_seed(seed)
    imgs = [(F.avg_pool2d(torch.rand(b, 3, h, w, generator=g, dtype=torch.float64), 5, 1, 2) - 0.45) / 0.225
            for _ in range(3)]
    depths = [F.avg_pool2d(1 + 4 * torch.rand(b, 1, h, w, generator=g, dtype=torch.float64), 3, 1, 1) for _ in range(3)]
    depths[1][:, :, 30:44, 30:60] *= 0.3
    poses = [torch.cat([0.05 * torch.randn(b, 3, generator=g), 0.01 * torch.randn(b, 3, generator=g)], 1).double()
             for _ in range(4)]
    K = torch.tensor([[0.6 * w, 0, (w - 1) / 2], [0, 0.6 * w, (h - 1) / 2], [0, 0, 1]], dtype=torch.float64)
    return imgs, depths, poses, K.expand(b, 3, 3).contiguous()


def on_scale(log_f, depths, poses):
    """Every depth (each a list of its full and half size) and every translation × exp(log_f)."""
    f = torch.exp(log_f)
    return ([[d * f, F.avg_pool2d(d, 2) * f] for d in depths],
            [torch.cat([P[:, :3] * f, P[:, 3:]], 1) for P in poses])


def loss_at(log_f, imgs, depths, poses, K, cfg=CFG):
    """snippet_loss with every depth and every translation multiplied by exp(log_f)."""
    scaled, moved = on_scale(log_f, depths, poses)
    return snippet_loss(imgs[1], [imgs[0], imgs[2]], scaled[1], [scaled[0], scaled[2]], moved[:2], moved[2:], K, cfg)


def cycle_parts(poses):
    """|ξ(T_src_tgt · T_tgt_src)| per source: (translation part (B,3), rotation part (B,3))."""
    xi = [geometry.mat_to_pose_vec(geometry.as_matrix(a) @ geometry.as_matrix(b)).abs()
          for a, b in zip(poses[:2], poses[2:])]
    return [x[:, :3] for x in xi], [x[:, 3:] for x in xi]


def test_every_term_but_the_pose_cycle_keeps_its_value_under_a_global_scale():
    imgs, depths, poses, K = snippet()
    one = loss_at(torch.tensor(0.0, dtype=torch.float64), imgs, depths, poses, K)
    f = 3.7
    big = loss_at(torch.tensor(math.log(f), dtype=torch.float64), imgs, depths, poses, K)
    assert float(one.contact) > 1e-3 and float(one.photo) > 0 and float(one.geometry) > 0
    for name in ("photo", "geometry", "smooth", "contact"):
        # smoothness divides by the mean depth + 1e-7: scale-free up to ~1e-7 / mean depth
        rtol = 1e-6 if name == "smooth" else 1e-9
        torch.testing.assert_close(getattr(big, name), getattr(one, name), rtol=rtol, atol=1e-12, msg=name)
    # the pose cycle's translation residual is in the network's unit: it grows with f, exactly
    trans, rot = cycle_parts(poses)
    expected = sum(torch.cat([f * t, r], 1).mean() for t, r in zip(trans, rot))
    torch.testing.assert_close(big.pose_cycle, expected, rtol=1e-9, atol=0)


def slopes(terms, s, names=("photo", "geometry", "smooth", "contact", "pose_cycle")):
    return {n: float(torch.autograd.grad(getattr(terms, n), s, retain_graph=True)[0]) for n in names}


def test_only_the_contact_term_and_the_pose_cycle_have_a_slope_along_the_scale():
    """Euler's theorem for a function of degree 0: Σ x·∂L/∂x = 0, so no term of Eq. 1 prefers one
    unit over another. Two additions (not in the paper) do: the ground-contact term holds the ground
    beneath a floating pixel fixed in the network's unit, so along the scale its slope is minus the
    share of floating pixels (averaged over the loss scales: it pushes the whole scene further);
    the pose cycle's translation residual is in that unit, so its slope is that residual's mean
    share (it pulls the scene nearer)."""
    imgs, depths, poses, K = snippet()
    s = torch.zeros((), dtype=torch.float64, requires_grad=True)
    terms = loss_at(s, imgs, depths, poses, K)
    got = slopes(terms, s)
    tol = {"smooth": 1e-6}  # smoothness divides by the mean depth + 1e-7
    for name in ("photo", "geometry", "smooth"):
        assert abs(got[name]) < tol.get(name, 1e-9) * float(getattr(terms, name).detach()), (name, got[name])
    Ks = [K, geometry.scale_intrinsics(K, 0.5, 0.5, "clean")]
    floating = [masks.floating_pixels(d, k, CFG.floating_margin)[0].double().mean()
                for d, k in zip([depths[1], F.avg_pool2d(depths[1], 2)], Ks)]
    assert float(floating[0]) > 0.01
    assert got["contact"] == pytest.approx(-float(sum(floating)) / 2, rel=1e-9)
    trans, _ = cycle_parts(poses)
    expected = sum(torch.cat([t, torch.zeros_like(t)], 1).mean() for t in trans)
    assert got["pose_cycle"] == pytest.approx(float(expected), rel=1e-9)


def test_the_refinement_held_in_units_gives_the_loss_a_slope_along_the_scale():
    """The refinement's correction D is a constant for the gradient, held in the network's unit:
    scale depth and PoseNet's translation and D's translation stays, so the loss at D @ T is no
    longer flat along the scale (on the corridor recipe's networks it pulls the scene nearer,
    benchmarks/scale_slopes.py). With PoseNet's own poses the same loss is flat."""
    imgs, depths, poses, K = snippet(b=1)
    cfg = LossConfig(use_auto_mask=False, min_valid=0)
    s = torch.zeros((), dtype=torch.float64, requires_grad=True)
    scaled, moved = on_scale(s, depths, poses)
    scaled = [d[0] for d in scaled]  # full size only: one loss scale
    plain = snippet_loss(imgs[1], [imgs[0], imgs[2]], scaled[1], [scaled[0], scaled[2]], moved[:2], moved[2:], K, cfg)
    assert abs(slopes(plain, s, ("photo",))["photo"]) < 1e-9 * float(plain.photo.detach())
    fwd, bwd = refine_snippet_poses(imgs[1], [imgs[0], imgs[2]], scaled[1], [scaled[0], scaled[2]],
                                    moved[:2], moved[2:], K, 1)
    D = [F_.detach() @ torch.linalg.inv(geometry.as_matrix(P)) for F_, P in zip(fwd + bwd, poses)]
    assert max(float((d - torch.eye(4, dtype=d.dtype)).abs().max()) for d in D) > 1e-4  # it corrected
    refined = snippet_loss(imgs[1], [imgs[0], imgs[2]], scaled[1], [scaled[0], scaled[2]], fwd, bwd, K, cfg)
    assert abs(slopes(refined, s, ("photo",))["photo"]) > 1e-6
