"""Trajectory metrics (metrics/trajectory.py, odometry.py, trajectory_io.py): exact answers
on constructed trajectories, invariances, file round trips and input errors."""
from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from scdepth_mini.metrics import (
    ate, ate_result, kitti_odometry_errors, read_trajectory, rpe, snippet_pose_error,
    umeyama_alignment, write_trajectory,
)


def poses(R, p) -> np.ndarray:
    """(N,4,4) from rotations (N,3,3) and positions (N,3)."""
    T = np.tile(np.eye(4), (len(p), 1, 1))
    T[:, :3, :3], T[:, :3, 3] = R, p
    return T


def random_traj(n=20, seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    R = Rotation.random(n, random_state=seed).as_matrix()
    return poses(R, np.cumsum(rng.normal(size=(n, 3)), axis=0))


def rigid(seed=1) -> np.ndarray:
    return poses(Rotation.random(1, random_state=seed).as_matrix(), [[1.0, -2.0, 3.0]])[0]


def straight(n, step=1.0) -> np.ndarray:
    """n frames along +z, ``step`` metres apart, identity rotations."""
    p = np.zeros((n, 3))
    p[:, 2] = step * np.arange(n)
    return poses(np.tile(np.eye(3), (n, 1, 1)), p)


def circle(n, radius) -> np.ndarray:
    """n frames 1 m of arc apart on a circle in the x-z plane, camera z along the tangent."""
    a = np.arange(n) / radius
    R = Rotation.from_rotvec(a[:, None] * [0.0, 1.0, 0.0]).as_matrix()  # yaw about y
    p = np.stack([radius * np.sin(a), np.zeros(n), radius * (1 - np.cos(a))], axis=1)
    return poses(R, p)


def scaled(T, s) -> np.ndarray:
    out = T.copy()
    out[:, :3, 3] *= s
    return out


class TestUmeyama:
    def test_recovers_known_similarity(self):
        x = np.random.default_rng(0).normal(size=(30, 3))
        R = Rotation.from_rotvec([0.3, -1.1, 0.4]).as_matrix()
        t, s = np.array([0.5, 2.0, -1.0]), 2.5
        R_, t_, s_ = umeyama_alignment(x, s * x @ R.T + t, with_scale=True)
        np.testing.assert_allclose(R_, R, atol=1e-12)
        np.testing.assert_allclose(t_, t, atol=1e-12)
        assert s_ == pytest.approx(s, abs=1e-12)

    def test_rigid_has_unit_scale_and_reflection_is_avoided(self):
        x = np.random.default_rng(1).normal(size=(10, 3))
        R, _, s = umeyama_alignment(x, x * [1, 1, -1], with_scale=False)  # a mirror image
        assert s == 1.0 and np.linalg.det(R) == pytest.approx(1.0)

    def test_bad_points(self):
        with pytest.raises(ValueError, match=r"x: expected shape \(N,3\)"):
            umeyama_alignment(np.zeros((4, 2)), np.zeros((4, 2)), True)
        with pytest.raises(ValueError, match="y: expected number of points 4"):
            umeyama_alignment(np.zeros((4, 3)), np.zeros((5, 3)), True)
        with pytest.raises(ValueError, match="σx² = 0"):
            umeyama_alignment(np.ones((4, 3)), np.zeros((4, 3)), True)


class TestATE:
    def test_identity_estimate(self):
        T = random_traj()
        assert ate(T, T) == 0.0 and ate(T, T, "se3") < 1e-12 and ate(T, T, "sim3") < 1e-12

    def test_rigidly_moved_estimate_needs_se3(self):
        gt = random_traj()
        est = rigid() @ gt
        assert ate(gt, est, "none") > 1.0
        assert ate(gt, est, "se3") < 1e-10
        res = ate_result(gt, est, "se3")
        np.testing.assert_allclose(res.est_aligned, gt, atol=1e-10)
        np.testing.assert_allclose(np.r_[np.c_[res.R, res.t], [[0, 0, 0, 1]]],
                                   np.linalg.inv(rigid()), atol=1e-10)

    def test_half_scale_needs_sim3(self):
        gt = random_traj()
        est = scaled(rigid() @ gt, 0.5)
        assert ate(gt, est, "se3") > 0.5
        assert ate(gt, est, "sim3") < 1e-10
        assert ate_result(gt, est, "sim3").s == pytest.approx(2.0)

    def test_constant_offset_statistics(self):
        gt = random_traj(5)
        est = gt.copy()
        est[:, 0, 3] += 0.3  # every position 0.3 m off
        res = ate_result(gt, torch.from_numpy(est), "none")
        for v in (res.rmse, res.mean, res.median, res.max):
            assert v == pytest.approx(0.3)


class TestRPE:
    def test_constant_velocity_with_known_step_error(self):
        gt = straight(11)
        est = straight(11, step=1.1)  # every step 0.1 m too long
        r = rpe(gt, est)
        assert r.num_pairs == 10 and r.trans_rmse == pytest.approx(0.1)
        assert r.trans_mean == pytest.approx(0.1) and r.rot_rmse_deg == 0.0
        r3 = rpe(gt, est, delta=3)  # pairs (0,3), (3,6), (6,9)
        assert r3.num_pairs == 3 and r3.trans_mean == pytest.approx(0.3)
        assert rpe(gt, est, delta=3, all_pairs=True).num_pairs == 8

    def test_rotation_error_per_step(self):
        gt = straight(6)
        yaw = Rotation.from_rotvec(np.arange(6)[:, None] * [0, np.radians(2.0), 0]).as_matrix()
        est = poses(yaw, gt[:, :3, 3])  # each step turns 2° more than GT
        r = rpe(gt, est)
        assert r.rot_mean_deg == pytest.approx(2.0) and r.rot_rmse_deg == pytest.approx(2.0)

    def test_identity_and_bad_delta(self):
        T = random_traj()
        r = rpe(T, T, delta=2)
        assert r.trans_rmse < 1e-12 and r.rot_rmse_deg < 1e-5
        with pytest.raises(ValueError, match=r"delta: expected an integer in \[1, 19\]"):
            rpe(T, T, delta=20)


class TestKitti:
    def test_identity_estimate(self):
        gt = straight(301)
        t, r = kitti_odometry_errors(gt, gt)
        assert t == 0.0 and r == 0.0

    def test_half_scale_on_a_straight_line(self):
        # 1000 m, a frame every metre. The strict rule "dist > dist[first] + L" ends each
        # segment at first + L + 1, so GT moves L + 1 m, the estimate (L + 1)/2 m, and
        # ‖t_E‖ / L = 0.5 (1 + 1/L): a little MORE than 50 % (50.22 % pooled), never 45 %.
        gt = straight(1001)
        res = kitti_odometry_errors(gt, scaled(gt, 0.5))
        Ls = [L for L in range(100, 900, 100) for first in range(0, 1001, 10) if first + L + 1 <= 1000]
        assert res.num_segments == len(Ls)
        assert res.t_err_percent == pytest.approx(50 * np.mean([1 + 1 / L for L in Ls]), abs=1e-9)
        assert res.r_err_deg_per_100m == 0.0

    def test_half_scale_on_a_curve_gives_about_45_percent(self):
        # The "≈ 45 %, not 50 %": with a pure scale of 0.5 (rotations equal),
        # E = [I | 0.5 R_gᵀ c] with c the segment's CHORD, so t/L = 0.5·‖c‖/L, and on a
        # curve the chord is shorter than the path length L. On a circle of radius 250 m
        # (frames 1 m of arc apart) a segment of k frames has ‖c‖ = 2r sin(k / 2r), e.g.
        # 0.5·2·250·sin(801/500)/800 = 31 % for L = 800; pooled over all segments: 44.9 %.
        r, n = 250.0, 1001
        res = kitti_odometry_errors(circle(n, r), scaled(circle(n, r), 0.5))
        step = 2 * r * np.sin(1 / (2 * r))  # GT path length between neighbouring frames
        terms = []
        for L in range(100, 900, 100):
            k = int(np.floor(L / step)) + 1  # frames to the first dist > L
            terms += [0.5 * 2 * r * np.sin(k / (2 * r)) / L] * len(range(0, n - k, 10))
        assert res.num_segments == len(terms)
        assert res.t_err_percent == pytest.approx(100 * np.mean(terms), abs=1e-9)
        assert 44.5 < res.t_err_percent < 45.5
        assert res.r_err_deg_per_100m < 1e-6  # arccos near 1 leaves ~1e-8

    @pytest.mark.parametrize("align", ["scale", "7dof"])
    def test_scale_alignments_fix_pure_scale(self, align):
        gt = circle(401, 250.0)
        t, r = kitti_odometry_errors(gt, scaled(gt, 0.5), align)
        # t fails without the alignment; r checks that the alignment adds no rotation, down to
        # its floor, arccos of a cosine a few ulps below 1: k ulps (1.1e-16 each) give
        # sqrt(2·k·1.1e-16) rad, 1.5e-6° for k = 3 on a 100-m segment (7dof's SVD rotation
        # left 1.01e-6 on one CPU, so the old bound of 1e-6 sat below the floor)
        assert t < 1e-9 and r < 1e-5

    def test_se3_alignment_changes_nothing(self):
        gt = circle(401, 100.0)
        noise = Rotation.from_rotvec(np.random.default_rng(0).normal(0, 0.01, (401, 3))).as_matrix()
        est = poses(gt[:, :3, :3] @ noise, gt[:, :3, 3] * 1.05)
        est = rigid() @ est  # whole trajectory moved: frame-0 re-expression removes it too
        a, b = kitti_odometry_errors(gt, est, "none"), kitti_odometry_errors(gt, est, "6dof")
        assert a.t_err_percent > 1 and a.r_err_deg_per_100m > 0.1
        assert b.t_err_percent == pytest.approx(a.t_err_percent, rel=1e-9)
        assert b.r_err_deg_per_100m == pytest.approx(a.r_err_deg_per_100m, rel=1e-9)

    def test_short_trajectory_says_so_and_short_lengths_work(self):
        gt = straight(61)  # 60 m
        with pytest.raises(ValueError, match=r"GT path of 60 m.*lengths="):
            kitti_odometry_errors(gt, gt)
        res = kitti_odometry_errors(gt, scaled(gt, 0.5), lengths=(10, 20))
        # starts 0, 10, ...; L=10 needs first + 11 ≤ 60 (5 starts), L=20 first + 21 ≤ 60 (4)
        assert res.num_segments == 5 + 4
        assert res.t_err_percent == pytest.approx(100 * np.mean([0.55] * 5 + [0.525] * 4))


class TestSnippet:
    def test_exact_cases(self):
        gt = random_traj(5)
        ate_, re = snippet_pose_error(gt, gt)
        assert ate_ < 1e-12 and re < 1e-12
        half = inverse_first(gt)
        half[:, :3, 3] *= 0.5
        res = snippet_pose_error(gt, half)
        assert res.scale == pytest.approx(2.0) and res.ate < 1e-12 and res.re < 1e-12

    def test_ate_is_root_sse_over_n_and_re_is_the_mean_angle(self):
        gt = straight(5)
        pred = gt.copy()
        pred[4, 0, 3] = 1.0  # last frame 1 m off sideways
        pred[1, :3, :3] = Rotation.from_rotvec([0, 0, 0.3]).as_matrix()  # one frame 0.3 rad off
        res = snippet_pose_error(gt, pred)
        s = 30 / 31  # Σ gt·pred / Σ pred² = (1+4+9+16) / (1+4+9+17)
        sse = np.sum((gt[:, :3, 3] - s * pred[:, :3, 3]) ** 2)
        assert res.scale == pytest.approx(s)
        assert res.ate == pytest.approx(np.sqrt(sse) / 5)  # not sqrt(sse / 5)
        assert res.re == pytest.approx(0.3 / 5)


def inverse_first(T) -> np.ndarray:
    return np.linalg.inv(T[0]) @ T


class TestIO:
    @pytest.mark.parametrize("fmt", ["kitti", "tum"])
    def test_round_trip(self, tmp_path, fmt):
        T = random_traj(7)
        stamps = np.linspace(0.5, 3.5, 7) if fmt == "tum" else None
        write_trajectory(tmp_path / "t.txt", T, fmt=fmt, timestamps=stamps)
        back = read_trajectory(tmp_path / "t.txt")  # format from the column count
        assert back.fmt == fmt
        np.testing.assert_allclose(back.T_w_c, T, atol=1e-12)
        if fmt == "tum":
            np.testing.assert_array_equal(back.timestamps, stamps)
            qw = np.loadtxt(tmp_path / "t.txt")[:, 7]
            assert (qw >= 0).all()

    def test_bad_files(self, tmp_path):
        (tmp_path / "x.txt").write_text("1 2 3\n")
        with pytest.raises(ValueError, match="12 \\(kitti\\) or 8 \\(tum\\) columns"):
            read_trajectory(tmp_path / "x.txt")
        with pytest.raises(ValueError, match="fmt: expected one of"):
            write_trajectory(tmp_path / "y.txt", random_traj(2), fmt="euroc")


class TestBadInputs:
    def test_messages(self):
        T = random_traj(5)
        with pytest.raises(ValueError, match="est_T_w_c: expected number of poses 5"):
            ate(T, T[:4])
        with pytest.raises(ValueError, match="at least 2 poses, got 1"):
            ate(T[:1], T[:1])
        with pytest.raises(ValueError, match="at least 3 poses, got 2"):
            ate(T[:2], T[:2], "sim3")
        with pytest.raises(ValueError, match=r"align: expected one of \['none', 'se3', 'sim3'\], got 'scale'"):
            ate(T, T, "scale")
        with pytest.raises(ValueError, match="align: expected one of"):
            kitti_odometry_errors(T, T, "sim3")
        with pytest.raises(ValueError, match=r"expected shape \(N,4,4\) or \(N,3,4\)"):
            rpe(T[:, :3, :3], T[:, :3, :3])

    def test_non_rigid_and_non_finite_name_the_pose(self):
        T = random_traj(5)
        bad = T.copy()
        bad[3, :3, :3] *= 1.01
        with pytest.raises(ValueError, match="est: expected a rotation.*in pose 3"):
            rpe(T, bad)
        mirror = T.copy()
        mirror[2, :3, 0] *= -1  # orthonormal but det −1
        with pytest.raises(ValueError, match="det = -1 in pose 2"):
            snippet_pose_error(T, mirror)
        nan = T.copy()
        nan[1, 0, 3] = np.nan
        with pytest.raises(ValueError, match="gt_T_w_c: expected finite values, got NaN/inf in pose 1"):
            ate(nan, T)
        with pytest.raises(TypeError, match="est_T_w_c: expected a torch.Tensor or numpy array"):
            ate(T, T.tolist())
