"""pose_refine: the projection Jacobian against autograd, the residual system against the full
warp, Gauss-Newton recovering a known rendered motion from a perturbed start, bad inputs, and
the training switch (TrainConfig.pose_refine / pose_refine_start, the CLI)."""
import math

import pytest
import torch

from scdepth_mini import geometry
from scdepth_mini.data import normalize, render_sequence, sequence_tensors
from scdepth_mini.pose_refine import pose_jacobian, refine_pose, refine_snippet_poses, residual_system
from scdepth_mini.warp import inverse_warp

K = torch.tensor([[[120.0, 0, 78], [0, 118.0, 24], [0, 0, 1]]], dtype=torch.float64)


def _direction_error_deg(T, G):
    a, b = T[0, :3, 3], G[0, :3, 3]
    return math.degrees(math.acos(float((a @ b) / (a.norm() * b.norm())).__round__(12)))


def _rotation_error_deg(T, G):
    R = T[0, :3, :3] @ G[0, :3, :3].T
    return math.degrees(math.acos(max(-1.0, min(1.0, (float(R.trace()) - 1) / 2))))


@pytest.fixture(scope="module")
def pair():
    """A rendered corridor pair (no moving object, area-sampled pixels, the training size):
    normalised images, GT depth, T_src_tgt."""
    seq = render_sequence("corridor", 4, 96, 320, seed=4, num_moving=0, antialias=True)
    st = sequence_tensors(seq)
    img = normalize(st.img.double())
    i, j = 2, 3
    return img[i:i + 1], img[j:j + 1], st.depth[i:i + 1].double(), st.relative_pose(src=j, tgt=i).double(), \
        torch.as_tensor(st.K, dtype=torch.float64)


def test_pose_jacobian_matches_autograd_of_the_projection():
    """∂uv/∂δ in closed form equals autograd's Jacobian of δ ↦ π(K · pose_vec_to_mat(δ) · X) at 0."""
    torch.manual_seed(0)
    pts = torch.rand(1, 3, 5, dtype=torch.float64) * torch.tensor([[[2.0], [1.0], [4.0]]]) + torch.tensor(
        [[[-1.0], [-0.5], [1.0]]])

    def uv(delta):
        X = geometry.transform(geometry.pose_vec_to_mat(delta[None]), pts)
        p = K[0] @ X[0]
        return (p[:2] / p[2:]).reshape(-1)

    want = torch.autograd.functional.jacobian(uv, torch.zeros(6, dtype=torch.float64)).reshape(2, 5, 6)
    got = pose_jacobian(pts, K)[0]  # (2,6,N)
    torch.testing.assert_close(got.permute(0, 2, 1), want, rtol=1e-10, atol=1e-10)


def test_residual_system_is_the_warp_and_its_secants(pair):
    """r is inverse_warp's reconstruction minus the target on valid pixels; column k of J is the
    secant of that residual when the pose moves by ε_k along δ_k (through the whole warp), up to
    the secant's second-order term."""
    tgt, src, depth, T, Kp = pair
    r, J = residual_system(tgt, src, depth, T, Kp[None])
    keep = r.reshape(1, 3, -1).abs().sum(1) > 0
    w = inverse_warp(src, depth, T, Kp)
    torch.testing.assert_close(r.reshape(1, 3, -1)[:, :, keep[0]],
                               (w.img - tgt).reshape(1, 3, -1)[:, :, keep[0]], rtol=1e-9, atol=1e-9)
    for k, eps in enumerate((1e-3,) * 3 + (1e-4,) * 3):
        e = torch.zeros(1, 6, dtype=torch.float64)
        e[0, k] = eps
        moved = inverse_warp(src, depth, geometry.pose_vec_to_mat(e) @ T, Kp).img
        secant = ((moved - w.img) / eps).reshape(1, 3, -1)[:, :, keep[0]].reshape(-1)
        col = J[..., k].reshape(1, 3, -1)[:, :, keep[0]].reshape(-1)
        assert torch.nn.functional.cosine_similarity(col, secant, 0) > 0.999, k


def _robust_cost(pair, T, c=0.1):
    tgt, src, depth, _, Kp = pair
    r, _ = residual_system(tgt, src, depth, T, Kp[None])
    return float(torch.log1p((r / c) ** 2).sum())


def test_gauss_newton_recovers_the_rendered_motion(pair):
    """From the true pose turned by 1.7° in translation direction and 0.26° in rotation, three
    steps with the true depth bring the direction error under a third and the rotation's under a
    fifth. Started at the true pose it stays within 1° (one pair's photometric minimum is not
    exactly the truth: the rendered pixels are not exact) at no higher robust cost."""
    tgt, src, depth, G, Kp = pair
    off = geometry.pose_vec_to_mat(torch.tensor([[0.0, 0.0, 0.0, 0.002, -0.004, 0.001]], dtype=torch.float64))
    start = off @ G
    start[:, 0, 3] += math.tan(math.radians(1.5)) * float(G[0, :3, 3].norm())
    d0, r0 = _direction_error_deg(start, G), _rotation_error_deg(start, G)
    assert d0 > 1.5 and r0 > 0.2
    refined = refine_pose(tgt, src, depth, start, Kp, iters=3) @ start
    assert _direction_error_deg(refined, G) < d0 / 3 and _rotation_error_deg(refined, G) < r0 / 5
    at_truth = refine_pose(tgt, src, depth, G, Kp, iters=2) @ G
    assert _direction_error_deg(at_truth, G) < 1.0 and _rotation_error_deg(at_truth, G) < 0.05
    assert _robust_cost(pair, at_truth) <= _robust_cost(pair, G) < _robust_cost(pair, start) / 2


def test_flat_images_leave_the_pose_alone_and_bad_arguments_are_named():
    """Without texture the system is singular: the correction stays the identity (no NaN)."""
    flat = torch.full((2, 3, 32, 48), 0.3)
    depth = torch.full((2, 1, 32, 48), 4.0)
    T = geometry.pose_vec_to_mat(torch.tensor([[0.0, 0, 0.1, 0, 0, 0]] * 2))
    D = refine_pose(flat, flat, depth, T, K[0].float())
    torch.testing.assert_close(D, torch.eye(4).expand(2, 4, 4))
    for kwargs, msg in (({"iters": -1}, "iters: expected an int ≥ 0, got -1"),
                        ({"iters": True}, "iters: expected an int ≥ 0, got True"),
                        ({"robust_scale": 0}, "robust_scale: expected a positive number, got 0")):
        with pytest.raises(ValueError, match=msg):
            refine_pose(flat, flat, depth, T, K[0].float(), **kwargs)
    with pytest.raises(ValueError, match="depth_tgt"):
        refine_pose(flat, flat, depth[:, :, :16], T, K[0].float())


def test_snippet_refinement_keeps_the_gradient_to_posenet(pair):
    """refine_snippet_poses returns D @ T per direction: T's gradient flows, D is a constant."""
    tgt, src, depth, G, Kp = pair
    vec = geometry.mat_to_pose_vec(G).float().requires_grad_(True)
    vec_inv = geometry.mat_to_pose_vec(geometry.inverse_pose(G)).float().requires_grad_(True)
    fwd, bwd = refine_snippet_poses(tgt.float(), [src.float()], [depth.float()], [[depth.float()]], [vec],
                                    [vec_inv], Kp.float(), 1)
    (fwd[0].sum() + bwd[0].sum()).backward()
    assert vec.grad is not None and vec_inv.grad is not None and torch.isfinite(vec.grad).all()
    assert fwd[0].shape == (1, 4, 4) and bwd[0].shape == (1, 4, 4)


def test_snippet_refinement_in_one_call_equals_one_call_per_pair():
    """refine_snippet_poses refines its 2S pairs stacked in one refine_pose call; each batch
    element's steps are its own, so the result is refine_pose's per pair (two sources, batch 2,
    poses given as vectors, two steps at stride 2: some pairs take both steps, some stop)."""
    seq = render_sequence("corridor", 5, 48, 160, seed=3, num_moving=0)
    st = sequence_tensors(seq)
    img, depth = normalize(st.img.double()), st.depth.double()
    Kb = torch.as_tensor(st.K, dtype=torch.float64)
    tgt, srcs = img[[2, 1]], [img[[1, 0]], img[[3, 2]]]
    d_tgt, d_srcs = depth[[2, 1]], [depth[[1, 0]], depth[[3, 2]]]
    noise = torch.tensor([0.02, -0.01, 0.01, 0.003, -0.002, 0.001], dtype=torch.float64)
    def noisy(src, tgt_):
        return torch.cat([geometry.mat_to_pose_vec(st.relative_pose(src=s, tgt=t).double()) + noise * (1 + k)
                          for k, (s, t) in enumerate(zip(src, tgt_))])
    poses = [noisy((1, 0), (2, 1)), noisy((3, 2), (2, 1))]
    poses_inv = [noisy((2, 1), (1, 0)), noisy((2, 1), (3, 2))]
    fwd, bwd = refine_snippet_poses(tgt, srcs, d_tgt, [[d] for d in d_srcs], poses, poses_inv, Kb, 2, stride=2)
    for i in range(2):
        P, Pi = geometry.as_matrix(poses[i]), geometry.as_matrix(poses_inv[i])
        want_f = refine_pose(tgt, srcs[i], d_tgt, P, Kb, 2, stride=2) @ P
        want_b = refine_pose(srcs[i], tgt, d_srcs[i], Pi, Kb, 2, stride=2) @ Pi
        torch.testing.assert_close(fwd[i], want_f, rtol=1e-9, atol=1e-10)
        torch.testing.assert_close(bwd[i], want_b, rtol=1e-9, atol=1e-10)
        assert not torch.allclose(want_f, P)  # the refinement moved them


def test_training_refines_from_the_configured_step(tmp_path, monkeypatch):
    """TrainConfig.pose_refine > 0 refines PoseNet's poses in every step from pose_refine_start
    on (and not with pose_refine 0); bad values are clear errors; the CLI's flags land in the
    checkpoint's config."""
    import scdepth_mini.train as train_mod
    from scdepth_mini import cli
    from scdepth_mini.train import TrainConfig, load_checkpoint, train
    calls = []
    real = train_mod.refine_snippet_poses

    def counting(*args):
        calls.append(args[-3:][::2])  # (iters, stride)
        return real(*args)

    monkeypatch.setattr(train_mod, "refine_snippet_poses", counting)
    base = dict(height=64, width=96, steps=3, val_every=0)
    train(TrainConfig.preset("cpu-tiny", **base, pose_refine=1, pose_refine_start=1), progress=False)
    assert calls == [(1, 1), (1, 1)]
    train(TrainConfig.preset("cpu-tiny", **base, pose_refine=0, pose_refine_start=0), progress=False)
    assert calls == [(1, 1), (1, 1)]
    bad_values = (("pose_refine", -1, 0), ("pose_refine_start", 1.5, 0), ("pose_refine", True, 0),
                  ("pose_refine_stride", 0, 1), ("pose_refine_stride", 2.0, 1), ("pose_refine_stride", True, 1),
                  ("steps", True, 1), ("batch_size", 0, 1))  # the counts share one check: bools are not counts
    for name, bad, least in bad_values:
        with pytest.raises(ValueError, match=f"TrainConfig.{name}: expected an int ≥ {least}, got {bad!r}"):
            TrainConfig(**{name: bad})
    assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "1",
                     "--pose-refine", "2", "--pose-refine-start", "0", "--pose-refine-stride", "2"]) == 0
    cfg = load_checkpoint(tmp_path / "last.pt")[2]
    assert (cfg.pose_refine, cfg.pose_refine_start, cfg.pose_refine_stride) == (2, 0, 2)
    assert calls == [(1, 1), (1, 1), (2, 2)]


def test_strided_refinement_fits_a_subset_at_exact_positions(pair):
    """stride 2 uses the pixels (2i, 2j): its residual is the full one's at those pixels (the
    source still sampled at full size), and it recovers the rendered motion too."""
    tgt, src, depth, G, Kp = pair
    r_full, _ = residual_system(tgt, src, depth, G, Kp[None])
    r_half, J_half = residual_system(tgt, src, depth, G, Kp[None], stride=2)
    torch.testing.assert_close(r_half.reshape(1, 3, 48, 160), r_full.reshape(1, 3, 96, 320)[..., ::2, ::2])
    assert J_half.shape == (1, 3 * 48 * 160, 6)
    start = geometry.pose_vec_to_mat(torch.tensor([[0.0, 0.0, 0.0, 0.002, -0.004, 0.001]], dtype=torch.float64)) @ G
    r0 = _rotation_error_deg(start, G)
    refined = refine_pose(tgt, src, depth, start, Kp, iters=3, stride=2) @ start
    assert _rotation_error_deg(refined, G) < r0 / 5
    with pytest.raises(ValueError, match="stride: expected an int ≥ 1, got 0"):
        refine_pose(tgt, src, depth, start, Kp, stride=0)
