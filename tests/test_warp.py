"""warp.py: identity warps, the official resampling, known motion, gradients, bad input."""
import pytest
import torch

from scdepth_mini import geometry, inverse_warp, uv_to_grid
from scdepth_mini.data import render_sequence, sequence_tensors


def K_of(w, h, dtype=torch.float32):
    return torch.tensor([[0.8 * w, 0, (w - 1) / 2], [0, 0.8 * w, (h - 1) / 2], [0, 0, 1]], dtype=dtype)


def test_clean_zero_pose_is_identity():
    img = torch.rand(2, 3, 7, 9)
    depth = torch.rand(2, 1, 7, 9) * 5 + 0.1
    for pose in (torch.zeros(2, 6), torch.eye(4).expand(2, 4, 4), torch.eye(4)[:3].expand(2, 3, 4)):
        w = inverse_warp(img, depth, pose, K_of(9, 7), depth_src=depth)
        # the source coordinates are exactly the pixel grid (geometry.reproject's flow form),
        # so every pixel stays valid; grid_sample's own [-1,1] round trip costs ≤ 1e-6
        assert torch.equal(w.uv_src, geometry.pixel_grid(2, 7, 9))
        assert torch.equal(w.valid, torch.ones(2, 1, 7, 9))
        assert torch.equal(w.depth_computed, depth)
        assert (w.img - img).abs().max() <= 1e-6
        assert (w.depth_sampled - depth).abs().max() <= 1e-5 * depth.max()


def test_official_zero_pose_resamples_like_the_release():
    # With align_corners=False a normalised x_n reads pixel x_n·W/2 + (W-1)/2 = u·W/(W-1) - 1/2.
    # For W = 6: u -> 1.2u - 0.5, blended linearly (zero padding beyond the border); H = 2 does
    # the same vertically: both rows are read at v = -0.5 or 1.5, i.e. half weight.
    row = torch.arange(6.0)
    img = row.expand(1, 1, 2, 6).clone()
    w = inverse_warp(img, torch.ones(1, 1, 2, 6), torch.zeros(1, 6), torch.eye(3), profile="official")
    expected = torch.tensor([0.0, 0.35, 0.95, 1.55, 2.15, 1.25])  # REFERENCE_FACTS §2
    assert torch.allclose(w.img[0, 0, 0], expected, atol=1e-6)
    assert torch.allclose(w.img[0, 0, 1], expected, atol=1e-6)


def test_grid_normalisation_and_forcing():
    uv = torch.tensor([[[[0.0, 4.0, 4.5, -0.2, 2.0]], [[0.0, 0.0, 0.0, 0.0, 0.0]]]])  # (1,2,1,5): W=5, H=1
    grid, align = uv_to_grid(uv, "clean")
    assert align is True
    assert torch.allclose(grid[0, 0, :2, 0], torch.tensor([-1.0, 1.0]))
    assert grid[0, 0, 2, 0] == 2 and grid[0, 0, 3, 0] == 2  # out of range -> forced to 2
    assert uv_to_grid(uv, "official")[1] is False
    assert uv_to_grid(uv, "clean", padding_mode="border")[0][0, 0, 2, 0] == 2 * 4.5 / 4 - 1


def test_known_translation_shifts_image():
    # fronto-parallel plane at depth 2, camera moved by tx: pixels shift by fx·tx/2 exactly
    h, w = 6, 12
    K = torch.tensor([[4.0, 0, 5.5], [0, 4.0, 2.5], [0, 0, 1]])
    img = torch.rand(1, 1, h, w)
    T = torch.eye(4)[None].clone()
    T[0, 0, 3] = 1.0  # target points move +1 m in x in the source frame -> u shifts by fx·1/2 = 2
    res = inverse_warp(img, torch.full((1, 1, h, w), 2.0), T, K)
    assert torch.allclose(res.img[..., :-2], img[..., 2:], atol=1e-6)
    assert res.valid[..., -2:].sum() == 0 and res.valid[..., :-2].all()
    assert torch.allclose(res.uv_src[0, 0], geometry.pixel_grid(1, h, w)[0, 0] + 2)


@pytest.mark.parametrize("scene,size,frames", [("corridor", (48, 156), (3, 4)), ("room", (96, 128), (3, 5))])
def test_rendered_pair_reconstructs_target(scene, size, frames):
    seq = render_sequence(scene, 6, *size, seed=3, num_moving=1)
    i, j = frames  # target i, source j
    st = sequence_tensors(seq)
    img, depth = st.img, st.depth
    T_src_tgt = st.relative_pose(src=j, tgt=i)  # inverse_pose(T_w_src) @ T_w_tgt
    res = inverse_warp(img[j:j + 1], depth[i:i + 1], T_src_tgt, st.K, depth_src=depth[j:j + 1])
    not_occluded = (res.depth_sampled - res.depth_computed).abs() < 0.01 * res.depth_computed
    static = torch.from_numpy(~seq.motion_masks[i] & ~seq.motion_masks[j])[None, None]
    keep = (res.valid > 0) & not_occluded & static
    assert keep.float().mean() > 0.5
    err = (res.img - img[i:i + 1]).abs().mean(1, keepdim=True)[keep].mean()
    assert err < 2 / 255, f"mean abs error {err * 255:.2f}/255"
    # the wrong direction (the inverse pose) does not reconstruct it
    wrong = inverse_warp(img[j:j + 1], depth[i:i + 1], geometry.inverse_pose(T_src_tgt), st.K)
    ok = (wrong.valid > 0) & static
    assert (wrong.img - img[i:i + 1]).abs().mean(1, keepdim=True)[ok].mean() > 3 * err


def test_gradcheck_float64():
    torch.manual_seed(0)
    h, w = 5, 6
    img = torch.rand(1, 2, h, w, dtype=torch.float64, requires_grad=True)
    depth = (torch.rand(1, 1, h, w, dtype=torch.float64) + 2).requires_grad_()
    depth_src = (torch.rand(1, 1, h, w, dtype=torch.float64) + 2).requires_grad_()
    pose = torch.tensor([[0.013, -0.021, 0.03, 0.011, -0.017, 0.007]], dtype=torch.float64, requires_grad=True)
    K = K_of(w, h, torch.float64)
    for profile in ("clean", "official"):
        def f(i, d, ds, p):
            r = inverse_warp(i, d, p, K, depth_src=ds, profile=profile, padding_mode="border")
            return r.img, r.depth_sampled, r.depth_computed
        assert torch.autograd.gradcheck(f, (img, depth, depth_src, pose))


def test_extreme_depths_stay_finite():
    img = torch.rand(1, 3, 8, 8)
    depth = torch.logspace(-3, 4, 64).reshape(1, 1, 8, 8).requires_grad_()
    pose = torch.tensor([[0.1, 0.0, -0.2, 0.0, 0.05, 0.0]], requires_grad=True)
    r = inverse_warp(img, depth, pose, K_of(8, 8), depth_src=depth.detach().flip(-1))
    (r.img.sum() + r.depth_sampled.sum() + r.depth_computed.sum()).backward()
    assert torch.isfinite(depth.grad).all() and torch.isfinite(pose.grad).all()
    assert torch.isfinite(r.img).all() and (r.depth_computed >= 1e-3 * (1 - 1e-6)).all()


class TestBadInput:
    def args(self):
        return torch.rand(2, 3, 6, 8), torch.ones(2, 1, 6, 8), torch.zeros(2, 6), K_of(8, 6)

    def test_shapes(self):
        img, d, p, K = self.args()
        with pytest.raises(ValueError, match=r"depth_tgt: expected shape \(2,1,6,8\), got \(2, 1, 6, 7\)"):
            inverse_warp(img, d[..., :7], p, K)
        with pytest.raises(ValueError, match="img_src: expected shape"):
            inverse_warp(img[0], d, p, K)
        with pytest.raises(ValueError, match="T_src_tgt: expected a pose of shape"):
            inverse_warp(img, d, torch.zeros(2, 4), K)
        with pytest.raises(ValueError, match="T_src_tgt: expected batch size 2"):
            inverse_warp(img, d, torch.zeros(3, 6), K)
        with pytest.raises(ValueError, match="K: expected shape"):
            inverse_warp(img, d, p, torch.eye(4))
        with pytest.raises(ValueError, match=r"depth_src: expected shape \(2,1,6,8\)"):
            inverse_warp(img, d, p, K, depth_src=d[:1])

    def test_values_dtype_device(self):
        img, d, p, K = self.args()
        bad = d.clone()
        bad[0, 0, 0, 0] = float("nan")
        with pytest.raises(ValueError, match="depth_tgt: expected finite values"):
            inverse_warp(img, bad, p, K)
        with pytest.raises(ValueError, match="depth_tgt: expected values > 0"):
            inverse_warp(img, d * 0, p, K)
        with pytest.raises(TypeError, match="depth_tgt: expected dtype torch.float32"):
            inverse_warp(img, d.double(), p, K)
        with pytest.raises(ValueError, match="depth_tgt: expected device cpu"):
            inverse_warp(img, torch.ones(2, 1, 6, 8, device="meta"), p, K)
        with pytest.raises(ValueError, match="profile: expected one of"):
            inverse_warp(img, d, p, K, profile="paper")
