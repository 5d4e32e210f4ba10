"""The loss is blind to a global scale (depth and translation × f), as the paper's Eq. 1 must be:
monocular video fixes depth only up to scale. Which terms keep that, in value and in gradient."""
import math

import pytest
import torch
import torch.nn.functional as F

from scdepth_mini import LossConfig, geometry, snippet_loss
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


def loss_at(log_f, imgs, depths, poses, K, cfg=CFG):
    """snippet_loss with every depth and every translation multiplied by exp(log_f)."""
    f = torch.exp(log_f)
    scaled = [[d * f, F.avg_pool2d(d, 2) * f] for d in depths]
    moved = [torch.cat([P[:, :3] * f, P[:, 3:]], 1) for P in poses]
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


def test_no_term_has_a_slope_along_the_scale():
    """Euler's theorem for a function of degree 0: Σ x·∂L/∂x = 0, so nothing in the loss prefers
    one unit over another. The ground-contact term holds the ground beneath a floating pixel fixed
    relative to the frame's scale, and the pose cycle weighs its translation residual relative to
    the pair's step length, so their gradients have no slope along the scale either (with the
    ground held in the network's units the contact term's slope would be minus the share of
    floating pixels; the cycle's, its translation residual)."""
    imgs, depths, poses, K = snippet()
    s = torch.zeros((), dtype=torch.float64, requires_grad=True)
    terms = loss_at(s, imgs, depths, poses, K)
    assert float(terms.contact.detach()) > 1e-3 and float(terms.pose_cycle.detach()) > 1e-4
    tol = {"smooth": 1e-6}  # smoothness divides by the mean depth + 1e-7
    for name, slope in slopes(terms, s).items():
        assert abs(slope) < tol.get(name, 1e-9) * float(getattr(terms, name).detach()), (name, slope)


def test_the_refined_poses_leave_the_loss_without_a_slope_along_the_scale():
    """The refinement's correction D is a constant for the gradient; its translation is tied to
    the length of PoseNet's (pose_refine.scale_tied), so scaling depth and translation leaves the
    loss at D @ T flat. Held in the network's units, D gives the photometric term a slope."""
    imgs, depths, poses, K = snippet(b=1)
    s = torch.zeros((), dtype=torch.float64, requires_grad=True)
    f = torch.exp(s)
    scaled = [d * f for d in depths]
    moved = [torch.cat([P[:, :3] * f, P[:, 3:]], 1) for P in poses]
    fwd, bwd = refine_snippet_poses(imgs[1], [imgs[0], imgs[2]], scaled[1], [scaled[0], scaled[2]],
                                    moved[:2], moved[2:], K, 1)
    D = [F_.detach() @ torch.linalg.inv(geometry.as_matrix(P)) for F_, P in zip(fwd + bwd, poses)]
    assert max(float((d - torch.eye(4, dtype=d.dtype)).abs().max()) for d in D) > 1e-4  # it corrected
    cfg = LossConfig(use_auto_mask=False, min_valid=0)
    terms = snippet_loss(imgs[1], [imgs[0], imgs[2]], scaled[1], [scaled[0], scaled[2]], fwd, bwd, K, cfg)
    got = slopes(terms, s, ("photo", "geometry"))
    assert all(abs(v) < 1e-9 * float(getattr(terms, n).detach()) for n, v in got.items()), got
    # the same correction held in units: the loss at D @ T(s) has a slope
    held = [d.detach() @ geometry.as_matrix(P) for d, P in zip(D, moved)]
    terms = snippet_loss(imgs[1], [imgs[0], imgs[2]], scaled[1], [scaled[0], scaled[2]], held[:2], held[2:], K, cfg)
    assert abs(slopes(terms, s, ("photo",))["photo"]) > 1e-6


def test_a_camera_that_does_not_move_keeps_finite_gradients():
    """Zero translations: the step lengths the cycle and the refinement's tie divide by are 0."""
    from scdepth_mini.losses import pose_cycle
    from scdepth_mini.pose_refine import scale_tied
    a, b = torch.zeros(2, 6, requires_grad=True), torch.zeros(2, 6, requires_grad=True)
    pose_cycle(a, b).backward()
    assert torch.isfinite(a.grad).all() and torch.isfinite(b.grad).all()
    x = torch.zeros(1, 6, requires_grad=True)
    D = geometry.pose_vec_to_mat(torch.tensor([[0.1, 0.0, 0.0, 0.0, 0.0, 0.01]]))
    T = geometry.pose_vec_to_mat(x)
    out = scale_tied(D, T)
    assert torch.equal(out, D)  # the same values
    (out @ T).sum().backward()
    assert torch.isfinite(x.grad).all()
