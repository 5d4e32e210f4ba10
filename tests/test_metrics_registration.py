"""Tests for scdepth_mini/metrics/registration.py (Open3D evaluate_registration semantics)."""
import math

import numpy as np
import pytest
import torch

from scdepth_mini.metrics import backproject, depth_consistency, registration_metrics


def grid(n=10, spacing=1.0):
    """(n², 3) points on a z = 0 grid, far apart relative to the thresholds used."""
    u, v = np.meshgrid(np.arange(n) * spacing, np.arange(n) * spacing, indexing="ij")
    return np.stack([u.ravel(), v.ravel(), np.zeros(n * n)], 1)


def shift(t):
    T = np.eye(4)
    T[:3, 3] = t
    return T


class TestRegistrationMetrics:
    def test_identical_clouds(self):
        pts = np.random.default_rng(0).uniform(-1, 1, size=(200, 3))
        res = registration_metrics(pts, pts.copy(), 0.01)
        assert (res.fitness, res.inlier_rmse, res.num_correspondences) == (1.0, 0.0, 200)

    def test_known_shift(self):
        pts = grid()
        res = registration_metrics(pts, pts, 0.05, T=shift([0.03, 0, 0]))
        assert res.fitness == 1.0 and res.inlier_rmse == pytest.approx(0.03, rel=1e-9)
        same = registration_metrics(pts + [0.03, 0, 0], pts, 0.05)
        assert same.inlier_rmse == pytest.approx(0.03, rel=1e-9)
        none = registration_metrics(pts, pts, 0.02, T=shift([0.03, 0, 0]))
        assert (none.fitness, none.inlier_rmse, none.num_correspondences) == (0.0, 0.0, 0)

    def test_asymmetric_in_source_and_target(self):
        # Only source points look for a partner and fitness divides by #source: a source
        # that is a subset of the target finds itself everywhere (1.0); a source twice the
        # target's size has half its points without a partner within 5 cm (0.5).
        full = grid()
        half = full[::2]
        assert registration_metrics(half, full, 0.05).fitness == 1.0
        assert registration_metrics(full, half, 0.05).fitness == 0.5

    def test_strict_threshold(self):
        # d = 0.5 exactly (binary-exact): d² < thr² is false at thr = 0.5
        src, tgt = np.array([[0.5, 0.0, 0.0]]), np.zeros((1, 3))
        assert registration_metrics(src, tgt, 0.5).num_correspondences == 0
        assert registration_metrics(src, tgt, 0.5 + 1e-12).num_correspondences == 1

    def test_rotation_in_T(self):
        # a 90° turn about z maps (1,0,0) onto (0,1,0)
        T = np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
        res = registration_metrics(np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]]), 1e-6, T=T)
        assert res.fitness == 1.0

    def test_torch_float32_and_3x4(self):
        pts = grid()
        ref = registration_metrics(pts, pts, 0.05, T=shift([0.03, 0, 0]))
        got = registration_metrics(torch.from_numpy(pts).float(), torch.from_numpy(pts).float(), 0.05,
                                   T=torch.from_numpy(shift([0.03, 0, 0])[:3]).float())
        assert got.fitness == ref.fitness and got.inlier_rmse == pytest.approx(ref.inlier_rmse, rel=1e-6)

    def test_empty_source(self):
        assert registration_metrics(np.zeros((0, 3)), grid(), 0.1).fitness == 0.0

    @pytest.mark.parametrize("source, target, threshold, T, name", [
        (np.zeros((4, 2)), np.zeros((4, 3)), 0.1, None, "source"),
        (np.zeros((4, 3)), np.zeros((0, 3)), 0.1, None, "target"),
        (np.zeros((4, 3)), np.full((4, 3), np.nan), 0.1, None, "target"),
        (np.zeros((4, 3)), np.zeros((4, 3)), 0.0, None, "threshold"),
        (np.zeros((4, 3)), np.zeros((4, 3)), 0.1, np.eye(3), "T"),
    ])
    def test_bad_inputs_name_the_argument(self, source, target, threshold, T, name):
        with pytest.raises(ValueError, match=f"^{name}: "):
            registration_metrics(source, target, threshold, T=T)


class TestBackproject:
    K = np.array([[10.0, 0, 1], [0, 10.0, 1], [0, 0, 1]])

    def test_hand_point_and_missing_pixels(self):
        depth = np.zeros((3, 4))
        depth[1, 2] = 2.0  # u = 2, v = 1: X = 2·(2-1)/10, Y = 2·(1-1)/10, Z = 2
        depth[0, 0] = 1.0  # u = v = 0: X = Y = -0.1
        pts = backproject(depth, self.K)
        np.testing.assert_allclose(pts, [[-0.1, -0.1, 1.0], [0.2, 0.0, 2.0]], atol=1e-15)

    def test_stride_mask_and_shapes(self):
        depth = np.ones((4, 6))
        assert backproject(depth, self.K).shape == (24, 3)
        assert backproject(depth, self.K, stride=2).shape == (6, 3)  # rows 0,2 × cols 0,2,4
        mask = np.zeros((4, 6), dtype=bool)
        mask[3, 5] = True
        np.testing.assert_allclose(backproject(depth, self.K, mask=mask), [[0.4, 0.2, 1.0]], atol=1e-15)
        np.testing.assert_array_equal(backproject(torch.ones(1, 1, 4, 6), torch.from_numpy(self.K)),
                                      backproject(depth, self.K))

    def test_bad_inputs(self):
        with pytest.raises(ValueError, match="^depth: "):
            backproject(np.ones((2, 4, 6)), self.K)
        with pytest.raises(ValueError, match="^depth: "):
            backproject(-np.ones((4, 6)), self.K)
        with pytest.raises(ValueError, match="^K: "):
            backproject(np.ones((4, 6)), np.eye(4))
        with pytest.raises(ValueError, match="^stride: "):
            backproject(np.ones((4, 6)), self.K, stride=0)
        with pytest.raises(ValueError, match="^mask: "):
            backproject(np.ones((4, 6)), self.K, mask=np.ones((3, 3), dtype=bool))


class TestDepthConsistency:
    """A tilted plane n·X = d (about 2 m away) seen from two nearby cameras; depth is analytic."""

    H, W = 48, 64
    K = np.array([[50.0, 0, 31.5], [0, 50.0, 23.5], [0, 0, 1]])

    def plane_depth(self, n, d):
        """z-depth (H,W) of the plane n·X = d: along ray r = K⁻¹[u,v,1], z = d / (n·r)."""
        v, u = np.meshgrid(np.arange(self.H), np.arange(self.W), indexing="ij")
        rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(self.K).T  # (H,W,3), z = 1
        return d / (rays @ n)

    def pair(self):
        n_i = np.array([0.0, 0.3, 1.0]) / math.sqrt(1.09)
        d_i = 2.0
        a = math.radians(1.0)  # T_i_j: 1° about y, then a few centimetres
        T_i_j = np.eye(4)
        T_i_j[:3, :3] = [[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]]
        T_i_j[:3, 3] = [0.02, 0.01, 0.03]
        # in frame j: n_i·(R X_j + t) = d_i  ⇒  (Rᵀ n_i)·X_j = d_i − n_i·t
        n_j, d_j = T_i_j[:3, :3].T @ n_i, d_i - n_i @ T_i_j[:3, 3]
        return self.plane_depth(n_i, d_i), self.plane_depth(n_j, d_j), T_i_j

    def test_correct_pair_is_consistent(self):
        depth_i, depth_j, T_i_j = self.pair()
        res = depth_consistency(depth_i, depth_j, self.K, T_i_j, 0.05)
        assert res.fitness > 0.95  # only points beyond the edge of frame i's view miss
        assert res.inlier_rmse < 0.03  # lateral offsets below one pixel footprint (~4 cm)

    def test_five_percent_scale_error_collapses_fitness(self):
        # scaling frame j's depth by 1.05 moves its points 0.05·d_j ≈ 0.1 m off the plane,
        # and every frame-i point lies on the plane: no distance can drop below 5 cm
        depth_i, depth_j, T_i_j = self.pair()
        res = depth_consistency(depth_i, 1.05 * depth_j, self.K, T_i_j, 0.05)
        assert res.fitness == 0.0 and res.num_correspondences == 0

    def test_wrong_direction_of_the_pose_is_worse(self):
        depth_i, depth_j, T_i_j = self.pair()
        right = depth_consistency(depth_i, depth_j, self.K, T_i_j, 0.01)
        wrong = depth_consistency(depth_i, depth_j, self.K, np.linalg.inv(T_i_j), 0.01)
        assert wrong.fitness < right.fitness
