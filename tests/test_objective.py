"""objective.py: the snippet loss in both profiles, against an independent release oracle."""
import dataclasses

import pytest
import torch
import torch.nn.functional as F

import reference_release as release
from scdepth_mini import LossConfig, losses, pair_terms, snippet_loss


def snippet(b=2, h=64, w=208, dtype=torch.float32, seed=0):
    """Smooth random images (normalised like the release), depths and small poses."""
    g = torch.Generator().manual_seed(seed)
    imgs = [(F.avg_pool2d(torch.rand(b, 3, h, w, generator=g, dtype=dtype), 5, 1, 2) - 0.45) / 0.225
            for _ in range(3)]
    depths = [(1 + 4 * torch.rand(b, 1, h, w, generator=g, dtype=dtype)).requires_grad_() for _ in range(3)]
    poses = [(0.01 * torch.randn(b, 6, generator=g, dtype=dtype)).requires_grad_() for _ in range(4)]
    K = torch.tensor([[0.58 * w, 0, (w - 1) / 2], [0, 1.92 * h, (h - 1) / 2], [0, 0, 1]], dtype=dtype)
    return imgs, depths, poses, K.expand(b, 3, 3).contiguous()


def library(imgs, depths, poses, K, cfg):
    return snippet_loss(imgs[1], [imgs[0], imgs[2]], depths[1], [depths[0], depths[2]],
                        poses[:2], poses[2:], K, cfg)


def test_official_reproduces_the_release():
    imgs, depths, poses, K = snippet()
    ref = release.loss_step(imgs[1], [imgs[0], imgs[2]], depths[1], [depths[0], depths[2]],
                            poses[:2], poses[2:], K)
    ref_grads = torch.autograd.grad(ref[0], depths + poses)
    ours = library(imgs, depths, poses, K, LossConfig.official())
    got = (ours.total, ours.photo, ours.geometry, ours.smooth)
    assert all(torch.equal(a, b) for a, b in zip(got, ref)), [(float(a), float(b)) for a, b in zip(got, ref)]
    for a, b in zip(torch.autograd.grad(ours.total, depths + poses), ref_grads):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-5 * b.abs().max())


def test_sum_of_four_pairs_and_weights():
    imgs, depths, poses, K = snippet(h=16, w=24)
    cfg = LossConfig(min_valid=0)
    t = library(imgs, depths, poses, K, cfg)
    pairs = [pair_terms(imgs[1], imgs[0], depths[1], depths[0], poses[0], K, cfg),
             pair_terms(imgs[0], imgs[1], depths[0], depths[1], poses[2], K, cfg),
             pair_terms(imgs[1], imgs[2], depths[1], depths[2], poses[1], K, cfg),
             pair_terms(imgs[2], imgs[1], depths[2], depths[1], poses[3], K, cfg)]
    assert torch.allclose(t.photo, sum(p.photo for p in pairs))
    assert torch.allclose(t.geometry, sum(p.geometry for p in pairs))
    smooth = sum(losses.smoothness_loss(d, i) for d, i in zip(depths, imgs))
    assert torch.allclose(t.smooth, smooth)
    assert torch.allclose(t.total, t.photo + 0.1 * t.smooth + 0.5 * t.geometry)
    assert [p.warp.img.shape for p in t.pairs] == [p.warp.img.shape for p in pairs]


def test_official_guard_zeroes_small_images():
    imgs, depths, poses, K = snippet(b=1, h=16, w=24)
    t = library(imgs, depths, poses, K, LossConfig.official())
    assert t.photo == 0 and t.geometry == 0 and t.smooth > 0
    assert library(imgs, depths, poses, K, LossConfig()).photo > 0  # clean: no guard


def test_consistent_depth_has_zero_inconsistency():
    # a fronto-parallel plane seen by two cameras related by a pure translation along z
    b, h, w = 1, 12, 16
    K = torch.tensor([[10.0, 0, 7.5], [0, 10.0, 5.5], [0, 0, 1]])
    T = torch.eye(4)[None].clone()
    T[0, 2, 3] = -0.5  # target points are 0.5 m closer in the source camera
    d_tgt, d_src = torch.full((b, 1, h, w), 3.0), torch.full((b, 1, h, w), 2.5)
    terms = pair_terms(torch.rand(b, 3, h, w), torch.rand(b, 3, h, w), d_tgt, d_src, T, K,
                       LossConfig(use_auto_mask=False))
    valid = terms.warp.valid > 0
    assert valid.sum() > 0 and terms.diff_depth[valid].abs().max() < 1e-6
    assert terms.geometry.abs() < 1e-6
    scaled = pair_terms(torch.rand(b, 3, h, w), torch.rand(b, 3, h, w), d_tgt, 1.05 * d_src, T, K,
                        LossConfig(use_auto_mask=False))
    assert torch.isclose(scaled.geometry, torch.tensor(0.05 / 2.05), atol=1e-5)  # |1-1.05|/(1+1.05)


def test_switches_change_what_they_should():
    imgs, depths, poses, K = snippet(h=16, w=24)
    base = LossConfig(min_valid=0)
    full = library(imgs, depths, poses, K, base)
    no_geo = library(imgs, depths, poses, K, base.with_(w_geometry=0.0))
    assert torch.equal(no_geo.photo, full.photo) and torch.allclose(no_geo.total, full.photo + 0.1 * full.smooth)
    no_self = library(imgs, depths, poses, K, base.with_(use_self_mask=False))
    assert no_self.photo > full.photo  # M_s ≤ 1 only ever lowers the photometric map
    assert all(torch.equal(p.self_mask, torch.ones_like(p.self_mask)) for p in no_self.pairs)
    no_auto = library(imgs, depths, poses, K, base.with_(use_auto_mask=False))
    assert all(p.auto_mask is None and torch.equal(p.mask, p.warp.valid) for p in no_auto.pairs)
    ncc = library(imgs, depths, poses, K, base.with_(structure="ncc"))
    l1 = library(imgs, depths, poses, K, base.with_(use_ssim=False))
    assert len({ncc.photo.item(), l1.photo.item(), full.photo.item()}) == 3


def test_multi_scale_upsamples_and_sums():
    imgs, depths, poses, K = snippet(h=16, w=24)
    coarse = [F.avg_pool2d(d, 2) for d in depths]
    cfg = LossConfig(min_valid=0, num_scales=2)
    ms = library(imgs, [[d, c] for d, c in zip(depths, coarse)], poses, K, cfg)
    up = [F.interpolate(c, (16, 24), mode="nearest") for c in coarse]
    single = LossConfig(min_valid=0)
    s0 = library(imgs, depths, poses, K, single)
    s1 = library(imgs, up, poses, K, single)
    assert len(ms.pairs) == 8
    assert torch.allclose(ms.photo, s0.photo + s1.photo) and torch.allclose(ms.geometry, s0.geometry + s1.geometry)
    assert torch.allclose(ms.smooth, s0.smooth)  # smoothness on the full-size depth only
    one = library(imgs, [[d, c] for d, c in zip(depths, coarse)], poses, K, single)
    assert torch.allclose(one.photo, s0.photo)  # num_scales=1 ignores the coarse scale



def test_pyramid_compares_coarse_scales_at_their_own_size():
    imgs, depths, poses, K = snippet(h=16, w=24)
    coarse = [F.avg_pool2d(d, 2) for d in depths]
    pyr = library(imgs, [[d, c] for d, c in zip(depths, coarse)], poses, K, LossConfig(min_valid=0, num_scales=2,
                                                                                         pyramid=True))
    half = [F.avg_pool2d(i, 2) for i in imgs]  # "area" halving = the mean of each 2x2 block
    K_half = K.clone()  # pixel centres at integers: f/2, c' = (c + 0.5)/2 − 0.5
    K_half[:, :2, :2] /= 2
    K_half[:, :2, 2] = (K[:, :2, 2] + 0.5) / 2 - 0.5
    single = LossConfig(min_valid=0)
    s0, s1 = library(imgs, depths, poses, K, single), library(half, coarse, poses, K_half, single)
    assert torch.allclose(pyr.photo, s0.photo + s1.photo) and torch.allclose(pyr.geometry, s0.geometry + s1.geometry)
    assert torch.allclose(pyr.smooth, s0.smooth)
    assert [tuple(p.photo_map.shape[-2:]) for p in pyr.pairs[:4]] == [(16, 24)] * 2 + [(8, 12)] * 2
    one = library(imgs, [[d, c] for d, c in zip(depths, coarse)], poses, K, LossConfig(min_valid=0, pyramid=True))
    assert torch.allclose(one.photo, s0.photo)  # one scale: the pyramid changes nothing


def test_pyramid_coarse_scale_reconstructs_a_known_shift():
    """Constant depth 1 and a sideways move of 2/fx: the source is the target shifted by 2 pixels,
    by 1 at half size, where the coarse pair must reconstruct its target exactly."""
    g = torch.Generator().manual_seed(3)
    wide = F.avg_pool2d(torch.rand(1, 3, 16, 30, generator=g), 3, 1, 1)
    tgt, src = wide[..., 2:26], wide[..., 0:24]  # src(x) = tgt(x − 2)
    K = torch.tensor([[[20.0, 0, 11.5], [0, 20.0, 7.5], [0, 0, 1]]])
    T = torch.eye(4)[None].clone()
    T[0, 0, 3] = 2 / 20.0
    T_inv = torch.eye(4)[None].clone()
    T_inv[0, 0, 3] = -2 / 20.0
    ones = [torch.ones(1, 1, 16, 24), torch.ones(1, 1, 8, 12)]
    cfg = LossConfig(min_valid=0, num_scales=2, pyramid=True, use_ssim=False, use_auto_mask=False,
                     use_self_mask=False)
    terms = snippet_loss(tgt, [src], ones, [ones], [T], [T_inv], K, cfg)
    fwd_full, bwd_full, fwd_half, bwd_half = terms.pairs
    assert fwd_half.mask.sum() == 8 * 11 and bwd_half.mask.sum() == 8 * 11  # one column leaves the view
    for pair in terms.pairs:
        assert float(pair.photo) < 1e-6
    assert fwd_full.mask.sum() == 16 * 22
    with pytest.raises(ValueError, match="at most the images' size"):
        snippet_loss(tgt, [src], [torch.ones(1, 1, 32, 48)], [[torch.ones(1, 1, 32, 48)]], [T], [T_inv], K,
                     LossConfig(pyramid=True))

def test_gradcheck_snippet_loss():
    imgs, depths, poses, K = snippet(b=1, h=6, w=7, dtype=torch.float64, seed=1)
    cfg = LossConfig(use_auto_mask=False, padding_mode="border")
    def f(*xs):
        return library(imgs, list(xs[:3]), list(xs[3:]), K, cfg).total
    assert torch.autograd.gradcheck(f, tuple(depths + poses))


@pytest.mark.parametrize("profile", ["clean", "official"])
def test_robust_depths_masks_and_tiny_images(profile):
    for h, w in ((2, 2), (3, 5), (32, 40)):
        imgs, _, poses, K = snippet(b=1, h=h, w=w)
        span = torch.logspace(-3, 4, h * w).reshape(1, 1, h, w)
        depths = [span.clone().requires_grad_(), span.flip(-1).clone().requires_grad_(),
                  torch.full_like(span, 1e4).requires_grad_()]
        t = library(imgs, depths, poses, K, LossConfig(profile=profile))
        t.total.backward()
        assert torch.isfinite(t.total)
        assert all(torch.isfinite(x.grad).all() for x in depths + poses if x.grad is not None)
    # all-invalid: the sources see nothing of the target (10 km sideways)
    imgs, depths, _, K = snippet(b=1, h=16, w=24)
    far = [torch.tensor([[1e4, 0, 0, 0, 0, 0]], requires_grad=True) for _ in range(4)]
    t = library(imgs, depths, far, K, LossConfig(profile=profile))
    t.total.backward()
    assert t.photo == 0 and t.geometry == 0
    assert all(torch.isfinite(x.grad).all() for x in depths + far)


class TestBadInput:
    def test_config(self):
        with pytest.raises(ValueError, match="LossConfig.w_smooth: expected a finite number ≥ 0, got -1"):
            LossConfig(w_smooth=-1)
        with pytest.raises(ValueError, match="LossConfig.profile: expected one of"):
            LossConfig(profile="pl")
        with pytest.raises(ValueError, match="LossConfig.num_scales"):
            LossConfig(num_scales=0)
        with pytest.raises(dataclasses.FrozenInstanceError):
            LossConfig().w_photo = 2.0

    def test_lists_and_shapes(self):
        imgs, depths, poses, K = snippet(h=16, w=24)
        with pytest.raises(ValueError, match=r"T_tgt_src: expected one entry per source image \(2\), got 1"):
            snippet_loss(imgs[1], [imgs[0], imgs[2]], depths[1], [depths[0], depths[2]], poses[:2], poses[2:3], K)
        with pytest.raises(ValueError, match="depth_tgt: expected a depth tensor or a non-empty list"):
            snippet_loss(imgs[1], [imgs[0]], [], [depths[0]], poses[:1], poses[1:2], K)
        with pytest.raises(ValueError, match=r"img_src: expected shape \(2,3,16,24\)"):
            pair_terms(imgs[1], imgs[0][:1], depths[1], depths[0], poses[0], K)
        with pytest.raises(ValueError, match="K: expected shape"):
            pair_terms(imgs[1], imgs[0], depths[1], depths[0], poses[0], torch.eye(4))
        with pytest.raises(ValueError, match="T_src_tgt: expected a pose of shape"):
            pair_terms(imgs[1], imgs[0], depths[1], depths[0], torch.zeros(2, 3), K)
        with pytest.raises(ValueError, match="depth_tgt: expected values > 0"):
            pair_terms(imgs[1], imgs[0], -depths[1], depths[0], poses[0], K)


def test_self_mask_is_not_detached():
    # the photometric term sees depth_src only through M_s = 1 - D_diff: a detached mask
    # would give it zero gradient there (the release keeps the gradient; pl detaches)
    imgs, depths, poses, K = snippet(b=1, h=16, w=24)
    cfg = LossConfig(min_valid=0)
    t = pair_terms(imgs[1], imgs[0], depths[1], depths[0], poses[0], K, cfg)
    g, = torch.autograd.grad(t.photo, depths[0])
    assert g.abs().sum() > 0
    off = pair_terms(imgs[1], imgs[0], depths[1], depths[0], poses[0], K, cfg.with_(use_self_mask=False))
    g_off, = torch.autograd.grad(off.photo, depths[0], allow_unused=True)
    assert g_off is None or g_off.abs().sum() == 0


@pytest.mark.parametrize("profile", ["clean", "official"])
def test_points_behind_the_camera_get_the_release_depth_clamp(profile):
    # a source camera 5 m in front of a plane at 2 m sees the points behind it: z = -3 -> 1e-3
    from scdepth_mini import inverse_warp
    T = torch.eye(4)[None].clone()
    T[0, 2, 3] = -5.0
    K = torch.tensor([[4.0, 0, 2.5], [0, 4.0, 1.5], [0, 0, 1]])  # no pixel on the optical axis
    w = inverse_warp(torch.rand(1, 3, 4, 6), torch.full((1, 1, 4, 6), 2.0), T, K, profile=profile)
    assert torch.allclose(w.depth_computed, torch.full_like(w.depth_computed, 1e-3))
    assert w.valid.sum() == 0  # divided by 1e-3 they project far outside the image


class TestContentMasks:
    """A weakly rectified source's black border holds no picture: no pixel may learn from it."""

    def pair(self, **content):
        b, h, w = 1, 12, 16
        K = torch.tensor([[10.0, 0, 7.5], [0, 10.0, 5.5], [0, 0, 1]])
        T = torch.eye(4)[None].clone()
        T[0, 0, 3] = 0.3  # the source camera sits 0.3 m to the left: X_src = X_tgt + 0.3
        d = torch.full((b, 1, h, w), 3.0)  # a plane at 3 m: each target pixel lands 1 px right
        g = torch.Generator().manual_seed(0)
        return pair_terms(torch.rand(b, 3, h, w, generator=g), torch.rand(b, 3, h, w, generator=g), d, d, T, K,
                          LossConfig(use_auto_mask=False), **content)

    def test_source_border_drops_the_pixels_that_land_on_it(self):
        content = torch.ones(1, 1, 12, 16)
        content[..., :5] = 0  # source columns 0-4 are border
        plain, masked = self.pair(), self.pair(content_src=content)
        # target column u lands on source column u + 1: columns 0-3 land on the border, and
        # column 4 lands exactly on 5 (bilinear weight 1 on content) stays
        expect = plain.mask.clone()
        expect[..., :4] = 0
        torch.testing.assert_close(masked.mask, expect, atol=1e-6, rtol=0)
        assert plain.mask[..., :4].sum() > 0 and masked.photo != plain.photo

    def test_target_border_is_dropped_where_it_is(self):
        content = torch.ones(1, 1, 12, 16)
        content[..., 10:] = 0
        masked = self.pair(content_tgt=content)
        torch.testing.assert_close(masked.mask, self.pair().mask * content)

    def test_snippet_loss_masks_both_directions_of_each_pair(self):
        imgs, depths, poses, K = snippet(b=1, h=16, w=24)
        content = [torch.ones(1, 1, 16, 24), torch.ones(1, 1, 16, 24)]
        content[1][..., :6] = 0
        cfg = LossConfig()
        t = snippet_loss(imgs[1], [imgs[0], imgs[2]], depths[1], [depths[0], depths[2]], poses[:2], poses[2:], K,
                         cfg, content)
        fwd = pair_terms(imgs[1], imgs[2], depths[1], depths[2], poses[1], K, cfg, content_src=content[1])
        bwd = pair_terms(imgs[2], imgs[1], depths[2], depths[1], poses[3], K, cfg, content_tgt=content[1])
        assert torch.equal(t.pairs[2].mask, fwd.mask) and torch.equal(t.pairs[3].mask, bwd.mask)
        assert (t.pairs[3].mask[..., :6] == 0).all()
        with pytest.raises(ValueError, match="content_src: expected one entry per source image"):
            snippet_loss(imgs[1], [imgs[0], imgs[2]], depths[1], [depths[0], depths[2]], poses[:2], poses[2:], K,
                         cfg, content[:1])
        with pytest.raises(ValueError, match=r"content_src: expected a \(B,1,H,W\) mask for every source image, "
                                              r"or None for all, got \[None, \(1, 1, 16, 24\)\]"):
            snippet_loss(imgs[1], [imgs[0], imgs[2]], depths[1], [depths[0], depths[2]], poses[:2], poses[2:], K,
                         cfg, [None, content[1]])


def test_stacked_pairs_are_the_separate_pairs():
    """snippet_loss computes each scale's directed pairs stacked along the batch (stacked_pairs);
    every pair it returns (two sources, a two-level pyramid, batch 2, per-image K, the auto- and
    self-masks on) is pair_terms of that pair alone: scalars, maps and warp, in the release's
    order; a source or pose of another batch size is a clear error naming it."""
    imgs, depths, poses, K = snippet(h=16, w=24)
    coarse = [F.avg_pool2d(d, 2) for d in depths]
    cfg = LossConfig(num_scales=2, pyramid=True, min_valid=0)
    t = library(imgs, [[d, c] for d, c in zip(depths, coarse)], poses, K, cfg)
    half = [F.avg_pool2d(i, 2) for i in imgs]
    K_half = K.clone()
    K_half[:, :2, :2] /= 2
    K_half[:, :2, 2] = (K[:, :2, 2] + 0.5) / 2 - 0.5
    want = []
    for i, s in ((0, 0), (2, 1)):  # source frame, its pose index; per source: scale 0 then 1, fwd then bwd
        for im, d, Ks in ((imgs, depths, K), (half, coarse, K_half)):
            want += [pair_terms(im[1], im[i], d[1], d[i], poses[s], Ks, cfg),
                     pair_terms(im[i], im[1], d[i], d[1], poses[s + 2], Ks, cfg)]
    assert len(t.pairs) == len(want) == 8
    for got, ref in zip(t.pairs, want):
        for name in ("photo", "geometry", "photo_map", "mask", "diff_depth", "self_mask", "auto_mask"):
            torch.testing.assert_close(getattr(got, name), getattr(ref, name), rtol=1e-5, atol=1e-6, msg=name)
        for name in ("img", "valid", "depth_computed", "depth_sampled", "uv_src"):
            torch.testing.assert_close(getattr(got.warp, name), getattr(ref.warp, name), rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(t.photo, sum(p.photo for p in want))
    with pytest.raises(ValueError, match=r"imgs_src\[1\]: expected shape \(2,3,16,24\)"):
        snippet_loss(imgs[1], [imgs[0], imgs[2][:1]], depths[1], [depths[0], depths[2]], poses[:2], poses[2:], K)
    with pytest.raises(ValueError, match=r"depths_src\[1\]: expected 2 scale\(s\), as depth_tgt gives, got 1"):
        snippet_loss(imgs[1], [imgs[0], imgs[2]], [depths[1], coarse[1]], [[depths[0], coarse[0]], [depths[2]]],
                     poses[:2], poses[2:], K, cfg)
    with pytest.raises(ValueError, match=r"T_tgt_src\[0\]: expected batch size 2 \(as img_tgt\), got 1"):
        snippet_loss(imgs[1], [imgs[0], imgs[2]], depths[1], [depths[0], depths[2]], poses[:2],
                     [poses[2][:1], poses[3]], K)


def test_table2_variants_are_the_papers_rows():
    from scdepth_mini import TABLE2_VARIANTS
    cfgs = {name: LossConfig().with_(**changes) for name, changes in TABLE2_VARIANTS.items()}
    has = {name: (c.w_geometry > 0, c.use_self_mask, c.use_auto_mask) for name, c in cfgs.items()}
    assert has["baseline"] == (False, False, False)  # photometric + smoothness only
    assert has["+L_G"] == (True, False, False)
    assert has["+L_G+M_s"] == (True, True, False)
    assert has["+L_G+M_a"] == (True, False, True)
    assert has["full"] == has["full, NCC"] == has["full, multi-scale"] == (True, True, True)
    assert cfgs["full"] == LossConfig()  # the default objective is the paper's full model
    assert (cfgs["full, NCC"].structure, cfgs["full, multi-scale"].num_scales) == ("ncc", 4)
    assert all(g or not s for g, s, _ in has.values())  # M_s is never used without L_G


def test_pose_cycle_is_zero_for_inverses_and_composes_known_motions():
    from scdepth_mini.geometry import inverse_pose, mat_to_pose_vec, pose_vec_to_mat
    from scdepth_mini.objective import pose_cycle
    g = torch.Generator().manual_seed(3)
    v = 0.1 * torch.randn(5, 6, generator=g, dtype=torch.float64)
    inv = mat_to_pose_vec(inverse_pose(pose_vec_to_mat(v)))
    assert float(pose_cycle(v, inv)) < 1e-12 and float(pose_cycle(pose_vec_to_mat(v), inv)) < 1e-12
    # two 0.1 m steps forward compose to 0.2 m; two turns of 0.1 and 0.2 rad about z to 0.3 rad:
    # the mean of |ξ| over the 6 components is then 0.2 / 6 and 0.3 / 6
    step = torch.tensor([[0.0, 0, 0.1, 0, 0, 0]], dtype=torch.float64)
    assert float(pose_cycle(step, step)) == pytest.approx(0.2 / 6, abs=1e-12)
    turn = torch.tensor([[0.0, 0, 0, 0, 0, 0.1]], dtype=torch.float64)
    assert float(pose_cycle(turn, 2 * turn)) == pytest.approx(0.3 / 6, abs=1e-12)
    a = (0.05 * torch.randn(2, 6, generator=g, dtype=torch.float64)).requires_grad_()
    b = (0.05 * torch.randn(2, 6, generator=g, dtype=torch.float64)).requires_grad_()
    assert torch.autograd.gradcheck(pose_cycle, (a, b))
    with pytest.raises(ValueError, match="T_tgt_src: expected the batch size of T_src_tgt"):
        pose_cycle(a, b[:1])
    with pytest.raises(ValueError, match="T_src_tgt: expected a pose of shape"):
        pose_cycle(a[:, :5], b)


def test_pose_cycle_weight_adds_to_the_total_and_reaches_only_the_poses():
    from scdepth_mini.objective import pose_cycle
    imgs, depths, poses, K = snippet(h=32, w=48)
    off = library(imgs, depths, poses, K, LossConfig())
    on = library(imgs, depths, poses, K, LossConfig(w_pose_cycle=2.0))
    cycle = pose_cycle(poses[0], poses[2]) + pose_cycle(poses[1], poses[3])
    assert torch.allclose(off.pose_cycle, cycle) and torch.allclose(on.pose_cycle, cycle) and cycle > 0
    assert torch.allclose(on.total, off.total + 2.0 * cycle)
    g_off = torch.autograd.grad(off.total, depths + poses)
    g_on = torch.autograd.grad(on.total, depths + poses)
    assert all(torch.equal(a, b) for a, b in zip(g_off[:3], g_on[:3]))  # DepthNet's inputs: unchanged
    assert all(not torch.allclose(a, b) for a, b in zip(g_off[3:], g_on[3:]))  # every pose: changed
    for bad in (-1.0, float("nan"), "1"):
        with pytest.raises(ValueError, match="LossConfig.w_pose_cycle: expected a finite number"):
            LossConfig(w_pose_cycle=bad)


def test_floating_margin_drops_the_floating_target_pixels_from_both_means():
    """LossConfig.floating_margin (NOT in the paper): a pair's mask is the one without it times
    masks.floating_mask of the target depth, and the photometric and geometry means run over it."""
    from scdepth_mini import floating_mask
    imgs, depths, poses, K = snippet(b=1, h=64, w=96)
    depth_tgt = depths[0].detach().clone()
    depth_tgt[:, :, 40:60, 30:50] *= 0.3  # a patch far nearer than what lies beneath it, below c_y = 31.5
    off = LossConfig(use_auto_mask=False)
    on = dataclasses.replace(off, floating_margin=0.15)
    a = pair_terms(imgs[0], imgs[1], depth_tgt, depths[1], poses[0], K, off)
    b = pair_terms(imgs[0], imgs[1], depth_tgt, depths[1], poses[0], K, on)
    floating = floating_mask(depth_tgt, K, 0.15)
    assert floating[0, 0, 42:60, 32:50].max() == 0 and floating.mean() < 0.95  # the patch floats
    assert torch.equal(b.mask, a.mask * floating)
    torch.testing.assert_close(b.photo, (b.photo_map * b.mask).sum() / (b.mask.sum() * 3))
    torch.testing.assert_close(b.geometry, (b.diff_depth * b.mask).sum() / b.mask.sum())
    assert not torch.allclose(a.photo, b.photo)


@pytest.mark.parametrize("bad", [0, -1.0, float("inf"), True, "0.1"])
def test_floating_margin_rejects_bad_values(bad):
    with pytest.raises(ValueError, match=r"LossConfig.floating_margin: expected a finite number > 0 or None \(off\)"):
        LossConfig(floating_margin=bad)


def test_ground_contact_term_is_the_mean_over_scales_of_the_targets_and_enters_the_total():
    """LossConfig.w_contact (NOT in the paper): LossTerms.contact is ground_contact_loss of the
    target's depth at each loss scale (the pyramid's coarse one with K scaled to its size), averaged
    over the scales; the total gains w_contact times it; 0 without floating_margin."""
    from scdepth_mini import geometry, ground_contact_loss
    imgs, depths, poses, K = snippet(b=1, h=64, w=96)
    full = depths[1].detach().clone()
    full[:, :, 40:60, 30:50] *= 0.3  # a patch far nearer than what lies beneath it, below c_y = 31.5
    coarse = [F.avg_pool2d(d.detach() if i != 1 else full, 2) for i, d in enumerate(depths)]
    scaled = [[d.detach() if i != 1 else full, c] for i, (d, c) in enumerate(zip(depths, coarse))]
    base = LossConfig(use_auto_mask=False, num_scales=2, pyramid=True, floating_margin=0.15)
    off, on = library(imgs, scaled, poses, K, base), library(imgs, scaled, poses, K, base.with_(w_contact=2.0))
    K2 = geometry.scale_intrinsics(K, 0.5, 0.5, "clean")
    expected = (ground_contact_loss(full, K, 0.15) + ground_contact_loss(coarse[1], K2, 0.15)) / 2
    assert float(expected) > 0.01
    torch.testing.assert_close(on.contact, expected)
    torch.testing.assert_close(off.contact, expected)  # reported with w_contact 0, not added
    torch.testing.assert_close(on.total - off.total, 2.0 * expected)
    plain = library(imgs, scaled, poses, K, base.with_(floating_margin=None))
    assert float(plain.contact) == 0.0
    with pytest.raises(ValueError, match="LossConfig.w_contact: the ground-contact term needs floating_margin"):
        LossConfig(w_contact=1.0)
    with pytest.raises(ValueError, match="LossConfig.w_contact: expected a finite number ≥ 0"):
        LossConfig(w_contact=-1.0, floating_margin=0.15)


def test_term_weights_rebuild_the_total():
    """LossConfig.term_weights: every LossTerms term with its weight, in total = Σ w·term (Eq. 1 plus
    the pose cycle and ground contact), for weights that are all different and nonzero."""
    imgs, depths, poses, K = snippet(b=1, h=64, w=96)
    cfg = LossConfig(w_photo=0.7, w_smooth=0.3, w_geometry=0.4, w_pose_cycle=0.2, w_contact=1.5,
                     floating_margin=0.15, use_auto_mask=False)
    terms = library(imgs, depths, poses, K, cfg)
    weights = cfg.term_weights()
    assert all(float(getattr(terms, k).detach()) > 0 for k in weights)  # each weight is seen in the total
    assert weights == {"photo": 0.7, "geometry": 0.4, "smooth": 0.3, "pose_cycle": 0.2, "contact": 1.5}
    torch.testing.assert_close(terms.total, sum(w * getattr(terms, k) for k, w in weights.items()))
