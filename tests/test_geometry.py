"""geometry.py: closed-form rotations, round trips, transforms and intrinsics ops."""
import math

import numpy as np
import pytest
import torch

from scdepth_mini import geometry as g


def closed_form_R(rx, ry, rz):
    """R = Rx @ Ry @ Rz written out by hand (the release's convention)."""
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def K_of(w=8, h=6):
    return torch.tensor([[5.0, 0, (w - 1) / 2], [0, 4.5, (h - 1) / 2], [0, 0, 1]], dtype=torch.float64)


class TestRotations:
    def test_single_axis_quarter_turns(self):
        # a quarter turn about z sends x to y (right-handed, OpenCV frame)
        R = g.euler_to_mat(torch.tensor([[0.0, 0.0, math.pi / 2]], dtype=torch.float64))[0]
        assert torch.allclose(R @ torch.tensor([1.0, 0, 0], dtype=torch.float64),
                              torch.tensor([0.0, 1, 0], dtype=torch.float64), atol=1e-12)
        R = g.euler_to_mat(torch.tensor([[math.pi / 2, 0.0, 0.0]], dtype=torch.float64))[0]
        assert torch.allclose(R @ torch.tensor([0.0, 1, 0], dtype=torch.float64),
                              torch.tensor([0.0, 0, 1], dtype=torch.float64), atol=1e-12)

    @pytest.mark.parametrize("angles", [(0.1, -0.2, 0.3), (1.0, 0.5, -2.0), (-0.7, 1.2, 0.05)])
    def test_euler_matches_closed_form(self, angles):
        R = g.euler_to_mat(torch.tensor([angles], dtype=torch.float64))[0].numpy()
        np.testing.assert_allclose(R, closed_form_R(*angles), atol=1e-12)

    def test_euler_round_trip(self):
        angles = torch.tensor([[0.1, -0.2, 0.3], [1.0, 0.5, -2.0]], dtype=torch.float64)
        assert torch.allclose(g.mat_to_euler(g.euler_to_mat(angles)), angles, atol=1e-12)

    def test_axis_angle_about_z_equals_rz(self):
        R = g.axis_angle_to_mat(torch.tensor([[0.0, 0.0, 0.4]], dtype=torch.float64))
        assert torch.allclose(R, g.euler_to_mat(torch.tensor([[0.0, 0.0, 0.4]], dtype=torch.float64)), atol=1e-12)

    def test_axis_angle_is_rotation_and_finite_gradient_at_zero(self):
        vec = torch.tensor([[0.3, -0.5, 0.8], [0.0, 0.0, 0.0]], dtype=torch.float64, requires_grad=True)
        R = g.axis_angle_to_mat(vec)
        eye = torch.eye(3, dtype=torch.float64).expand(2, 3, 3)
        assert torch.allclose(R @ R.transpose(1, 2), eye, atol=1e-12)
        assert torch.allclose(torch.linalg.det(R), torch.ones(2, dtype=torch.float64))
        R.sum().backward()
        assert torch.isfinite(vec.grad).all()

    def test_pose_vec_to_mat_layout(self):
        vec = torch.tensor([[1.0, 2.0, 3.0, 0.1, 0.2, 0.3]], dtype=torch.float64)
        T = g.pose_vec_to_mat(vec)[0].numpy()
        np.testing.assert_allclose(T[:3, :3], closed_form_R(0.1, 0.2, 0.3), atol=1e-12)
        np.testing.assert_allclose(T[:3, 3], [1, 2, 3])
        np.testing.assert_allclose(T[3], [0, 0, 0, 1])
        assert torch.allclose(g.mat_to_pose_vec(g.pose_vec_to_mat(vec)), vec, atol=1e-12)


class TestProjection:
    def test_project_unproject_is_pixel_grid(self):
        depth = torch.rand(2, 1, 6, 8, dtype=torch.float64) * 10 + 0.5
        uv, z = g.project(g.unproject(depth, K_of()), K_of())
        assert torch.allclose(uv, g.pixel_grid(2, 6, 8, dtype=torch.float64), atol=1e-9)
        assert torch.allclose(z, depth, atol=1e-12)

    def test_unproject_known_pixel(self):
        depth = torch.full((1, 1, 6, 8), 2.0, dtype=torch.float64)
        pts = g.unproject(depth, K_of())
        # pixel (u=7, v=0): x = (7 - 3.5)/5 * 2, y = (0 - 2.5)/4.5 * 2, z = 2
        assert torch.allclose(pts[0, :, 0, 7], torch.tensor([1.4, -5 / 4.5, 2.0], dtype=torch.float64))

    def test_project_with_transform_equals_transform_then_project(self):
        depth = torch.rand(1, 1, 6, 8, dtype=torch.float64) + 1
        T = g.pose_vec_to_mat(torch.tensor([[0.1, -0.05, 0.2, 0.02, -0.03, 0.01]], dtype=torch.float64))
        pts = g.unproject(depth, K_of())
        uv1, z1 = g.project(pts, K_of(), T)
        uv2, z2 = g.project(g.transform(T, pts), K_of())
        assert torch.allclose(uv1, uv2, atol=1e-9) and torch.allclose(z1, z2, atol=1e-12)

    def test_inverse_pose(self):
        T = g.pose_vec_to_mat(torch.tensor([[0.3, -0.2, 1.0, 0.4, -0.1, 0.7]], dtype=torch.float64))
        assert torch.allclose(g.inverse_pose(T) @ T, torch.eye(4, dtype=torch.float64)[None], atol=1e-12)
        assert torch.allclose(g.inverse_pose(T[:, :3]), torch.linalg.inv(T), atol=1e-12)

    def test_frames_cancel(self):
        a = g.pose_vec_to_mat(torch.tensor([[0.3, -0.2, 1.0, 0.4, -0.1, 0.7]], dtype=torch.float64))
        b = g.pose_vec_to_mat(torch.tensor([[-1.0, 0.5, 0.2, -0.3, 0.2, 0.1]], dtype=torch.float64))
        X_c = torch.tensor([[[0.5], [0.2], [3.0]]], dtype=torch.float64)
        # T_a_c = T_a_b @ T_b_c: transforming twice equals transforming once
        assert torch.allclose(g.transform(a @ b, X_c), g.transform(a, g.transform(b, X_c)), atol=1e-12)


class TestIntrinsics:
    def test_flip_profiles(self):
        K = K_of(w=8)
        assert g.flip_intrinsics(K, 8)[0, 2] == 7 - 3.5
        assert g.flip_intrinsics(K, 8, profile="official")[0, 2] == 8 - 3.5

    def test_clean_flip_maps_pixels_exactly(self):
        # a point at column u must appear at column W-1-u of the flipped image
        K = K_of(w=8)
        X = torch.tensor([[[0.4], [0.1], [2.0]]], dtype=torch.float64)
        u = (K @ X[0])[0, 0] / 2.0
        Xf = X.clone()
        Xf[0, 0] = -Xf[0, 0]  # the mirrored scene
        uf = (g.flip_intrinsics(K, 8) @ Xf[0])[0, 0] / 2.0
        assert torch.isclose(uf, 7 - u)

    def test_scale_and_crop(self):
        K = K_of(w=8)
        Ks = g.scale_intrinsics(K, 2.0, 3.0)
        assert Ks[0, 0] == 10 and Ks[1, 1] == 13.5
        assert Ks[0, 2] == (3.5 + 0.5) * 2 - 0.5 and Ks[1, 2] == (2.5 + 0.5) * 3 - 0.5
        Ko = g.scale_intrinsics(K, 2.0, 3.0, profile="official")
        assert Ko[0, 2] == 7.0 and Ko[1, 2] == 7.5
        Kc = g.crop_intrinsics(K, 2, 1)
        assert Kc[0, 2] == 1.5 and Kc[1, 2] == 1.5 and Kc[0, 0] == K[0, 0]


class TestBadInput:
    def test_messages_name_the_argument(self):
        with pytest.raises(ValueError, match=r"depth: expected shape \(\?,1,\?,\?\)"):
            g.unproject(torch.ones(1, 6, 8), K_of())
        with pytest.raises(ValueError, match="K: expected shape"):
            g.unproject(torch.ones(1, 1, 6, 8, dtype=torch.float64), torch.eye(4, dtype=torch.float64))
        with pytest.raises(ValueError, match=r"pose_vec: expected shape \(\?,6\)"):
            g.pose_vec_to_mat(torch.zeros(2, 7))
        with pytest.raises(ValueError, match="T_b_a: expected a pose"):
            g.transform(torch.zeros(1, 5, 5), torch.zeros(1, 3, 2))
        with pytest.raises(TypeError, match="depth: expected a torch.Tensor"):
            g.unproject(np.ones((1, 1, 2, 2)), K_of())
        with pytest.raises(ValueError, match="rotation: expected one of"):
            g.pose_vec_to_mat(torch.zeros(1, 6), rotation="quaternion")

    def test_batch_and_dtype_mismatch(self):
        with pytest.raises(ValueError, match="K: expected batch size 2"):
            g.unproject(torch.ones(2, 1, 3, 3), torch.eye(3).expand(3, 3, 3))
        with pytest.raises(TypeError, match="K: expected dtype torch.float32"):
            g.unproject(torch.ones(1, 1, 3, 3), torch.eye(3, dtype=torch.float64))
