"""losses.py: SSIM / NCC maps against hand-computed windows, smoothness, masked means."""
import numpy as np
import pytest
import torch
import torch.nn.functional as F

from scdepth_mini import losses as L


def ssim_numpy(x, y, c1=0.01 ** 2, c2=0.03 ** 2):
    """Textbook SSIM loss over explicit 3×3 windows of reflection-padded images (H,W)."""
    xp, yp = np.pad(x, 1, mode="reflect"), np.pad(y, 1, mode="reflect")
    out = np.zeros_like(x)
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            a, b = xp[i:i + 3, j:j + 3].ravel(), yp[i:i + 3, j:j + 3].ravel()
            mx, my = a.mean(), b.mean()
            vx, vy, cxy = a.var(), b.var(), ((a - mx) * (b - my)).mean()
            s = (2 * mx * my + c1) * (2 * cxy + c2) / ((mx ** 2 + my ** 2 + c1) * (vx + vy + c2))
            out[i, j] = np.clip((1 - s) / 2, 0, 1)
    return out


class TestStructural:
    def test_ssim_matches_explicit_windows(self):
        rng = np.random.default_rng(0)
        x, y = rng.random((5, 7)), rng.random((5, 7))
        got = L.ssim_loss_map(torch.from_numpy(x)[None, None], torch.from_numpy(y)[None, None])[0, 0]
        np.testing.assert_allclose(got.numpy(), ssim_numpy(x, y), atol=1e-12)

    def test_ssim_constant_images_closed_form(self):
        a, b = 0.2, 0.5
        got = L.ssim_loss_map(torch.full((1, 1, 4, 4), a, dtype=torch.float64), torch.full((1, 1, 4, 4), b, dtype=torch.float64))
        expected = (1 - (2 * a * b + L.C1) / (a ** 2 + b ** 2 + L.C1)) / 2
        assert torch.allclose(got, torch.full_like(got, expected), atol=1e-12)

    def test_ssim_of_self_is_zero_and_symmetric(self):
        x, y = torch.rand(2, 3, 9, 11), torch.rand(2, 3, 9, 11)
        assert L.ssim_loss_map(x, x).abs().max() < 1e-6
        assert torch.allclose(L.ssim_loss_map(x, y), L.ssim_loss_map(y, x))

    def test_box_filter_equals_avg_pool_bitwise(self):
        x = torch.randn(2, 5, 12, 17, requires_grad=True)
        g = torch.randn(2, 5, 10, 15)
        a = F.avg_pool2d(x, 3, 1)
        ga, = torch.autograd.grad(a, x, g)
        b = L.box3(x)
        gb, = torch.autograd.grad(b, x, g)
        assert torch.equal(a, b) and torch.equal(ga, gb)

    def test_ncc_properties(self):
        x = torch.rand(1, 3, 8, 8, dtype=torch.float64)
        assert L.ncc_loss_map(x, x).abs().max() < 1e-12
        assert L.ncc_loss_map(x, -x).mean() > 0.95  # anti-correlated patches
        # NCC ignores gain and offset (up to eps), SSIM does not
        assert L.ncc_loss_map(x, 2 * x + 0.3).mean() < 2e-3
        assert L.ssim_loss_map(x, 2 * x + 0.3).mean() > 0.05
        flat = torch.full_like(x, 0.5)
        assert L.ncc_loss_map(flat, flat).abs().max() < 1e-12

    def test_photometric_mix(self):
        x, y = torch.rand(1, 3, 6, 6), torch.rand(1, 3, 6, 6)
        l1 = (x - y).abs().clamp(0, 1)
        assert torch.allclose(L.photometric_map(x, y), 0.15 * l1 + 0.85 * L.ssim_loss_map(x, y))
        assert torch.equal(L.photometric_map(x, y, structure=None), l1)
        assert torch.allclose(L.photometric_map(x, y, structure="ncc"), 0.15 * l1 + 0.85 * L.ncc_loss_map(x, y))

    def test_gradcheck(self):
        x = torch.rand(1, 2, 5, 6, dtype=torch.float64)
        y = torch.rand(1, 2, 5, 6, dtype=torch.float64, requires_grad=True)
        assert torch.autograd.gradcheck(lambda t: L.ssim_loss_map(x, t), (y,))
        assert torch.autograd.gradcheck(lambda t: L.ncc_loss_map(x, t), (y,))


class TestDepthAndSmoothness:
    def test_depth_inconsistency(self):
        d = torch.rand(1, 1, 4, 4) + 0.5
        assert L.depth_inconsistency(d, d).abs().max() == 0
        assert torch.allclose(L.depth_inconsistency(d, 3 * d), torch.full_like(d, 0.5))  # |1-3|/(1+3)
        assert torch.equal(L.depth_inconsistency(d, torch.zeros_like(d)), torch.ones_like(d))

    def test_smoothness_ramp(self):
        # depth = u + 1 on a flat image: |∂x d| = 1 / mean(d) = 2/(W+1) everywhere, ∂y d = 0
        w = 9
        d = torch.arange(1.0, w + 1, dtype=torch.float64).expand(1, 1, 5, w)
        img = torch.zeros(1, 3, 5, w, dtype=torch.float64)
        assert torch.isclose(L.smoothness_loss(d, img), torch.tensor(2 / (w + 1), dtype=torch.float64))

    def test_smoothness_edge_weight_and_scale_invariance(self):
        d = torch.arange(1.0, 10, dtype=torch.float64).expand(1, 1, 4, 9)
        img = torch.zeros(1, 3, 4, 9, dtype=torch.float64)
        img[..., 5:] = 1.0  # one edge between columns 4 and 5: weight exp(-1) there
        expected = (2 / 10) * (8 - 1 + np.exp(-1)) / 8
        assert torch.isclose(L.smoothness_loss(d, img), torch.tensor(expected, dtype=torch.float64))
        assert torch.isclose(L.smoothness_loss(7 * d, img), L.smoothness_loss(d, img))

    def test_smoothness_gradcheck(self):
        d = (torch.rand(1, 1, 4, 5, dtype=torch.float64) + 1).requires_grad_()
        img = torch.rand(1, 3, 4, 5, dtype=torch.float64)
        assert torch.autograd.gradcheck(lambda t: L.smoothness_loss(t, img), (d,))


class TestMaskedMean:
    def test_plain_mean_and_empty_mask(self):
        x = torch.arange(8.0).reshape(1, 2, 2, 2).requires_grad_()
        m = torch.tensor([[[[1.0, 0.0], [0.0, 1.0]]]])
        assert L.masked_mean(x, m) == (0 + 3 + 4 + 7) / 4
        empty = L.masked_mean(x, torch.zeros_like(m))
        empty.backward()
        assert empty == 0 and torch.equal(x.grad, torch.zeros_like(x))

    def test_release_guard_counts_channel_expanded_pixels(self):
        # 100×100 mask: 10000 pixels. One channel: not > 10000 → 0. Three channels: 30000 → mean.
        m = torch.ones(1, 1, 100, 100)
        assert L.masked_mean(torch.ones(1, 1, 100, 100), m, min_count=10000) == 0
        assert L.masked_mean(torch.ones(1, 3, 100, 100), m, min_count=10000) == 1
        m101 = torch.ones(1, 1, 101, 100)
        assert L.masked_mean(torch.ones(1, 1, 101, 100), m101, min_count=10000) == 1

    def test_grouped(self):
        x = torch.arange(4.0).reshape(4, 1, 1, 1)
        got = L.grouped_masked_mean(x, torch.ones(4, 1, 1, 1), 2)
        assert torch.equal(got, torch.tensor([0.5, 2.5]))
        with pytest.raises(ValueError, match="groups: expected a divisor of the batch size 4"):
            L.grouped_masked_mean(x, torch.ones(4, 1, 1, 1), 3)


class TestBadInput:
    def test_shape_and_dtype(self):
        with pytest.raises(ValueError, match=r"y: expected shape \(1,3,4,4\), got \(1, 3, 4, 5\)"):
            L.ssim_loss_map(torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 5))
        with pytest.raises(TypeError, match="y: expected dtype torch.float32"):
            L.ssim_loss_map(torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 4, dtype=torch.float64))
        with pytest.raises(ValueError, match=r"img: expected shape \(2,\?,4,4\)"):
            L.smoothness_loss(torch.rand(2, 1, 4, 4), torch.rand(1, 3, 4, 4))
        with pytest.raises(ValueError, match="structure: expected one of"):
            L.photometric_map(torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 4), structure="ms-ssim")
        with pytest.raises(ValueError, match="at least 2×2"):
            L.ssim_loss_map(torch.rand(1, 3, 1, 4), torch.rand(1, 3, 1, 4))
        with pytest.raises(ValueError, match="depth: expected at least 2×2"):
            L.smoothness_loss(torch.rand(1, 1, 1, 4), torch.rand(1, 3, 1, 4))
