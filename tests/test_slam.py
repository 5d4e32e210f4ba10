"""Pseudo-RGBD SLAM pieces (slam/frame, matching, optimize, mapping, bundle) on constructed
problems with exact answers, and the whole tracker on short rendered videos."""
from __future__ import annotations

import numpy as np
import pytest

from scdepth_mini.data import render_sequence
from scdepth_mini.geometry import euler_to_mat
from scdepth_mini.metrics.trajectory import ate
from scdepth_mini.slam import PseudoRGBDSLAM, run_slam
from scdepth_mini.slam.frame import Features, Frame, keypoint_depth, right_coordinate
from scdepth_mini.slam.tracking import TrackerConfig
from scdepth_mini.slam.mapping import KeyFrame, Map, new_point_candidates
from scdepth_mini.slam.matching import hamming, project_points, search_by_projection
from scdepth_mini.slam.optimize import CHI2_3DOF, huber_weight, jacobians, optimize_pose, residuals
from scdepth_mini.slam.bundle import local_bundle_adjustment

K = np.array([[200.0, 0, 103.5], [0, 200.0, 63.5], [0, 0, 1]])
BF = 8.0


def pose(rx, ry, rz, t) -> np.ndarray:
    import torch
    T = np.eye(4)
    T[:3, :3] = euler_to_mat(torch.tensor([[rx, ry, rz]], dtype=torch.float64))[0].numpy()
    T[:3, 3] = t
    return T


def observe(T_c_w, pts, with_depth=True):
    """Exact observations (uv, u_R) of world points by camera T_c_w."""
    uv, z = project_points(pts, T_c_w, K)
    ur = uv[:, 0] - BF / z if with_depth else np.full(len(pts), -1.0)
    return uv, ur, z


def scene_points(n, seed=0):
    g = np.random.default_rng(seed)
    return np.stack([g.uniform(-3, 3, n), g.uniform(-2, 2, n), g.uniform(4, 12, n)], 1)


class TestFramePieces:
    def test_hamming_counts_bits(self):
        g = np.random.default_rng(0)
        a, b = g.integers(0, 256, (50, 32), dtype=np.uint8), g.integers(0, 256, (50, 32), dtype=np.uint8)
        want = np.unpackbits(a ^ b, axis=1).sum(1)
        assert np.array_equal(hamming(a, b), want)
        assert hamming(a, a).max() == 0

    def test_right_coordinate(self):
        u, d = np.array([100.0, 50.0, 10.0]), np.array([2.0, 0.0, 8.0])
        assert np.allclose(right_coordinate(u, d, BF), [100 - 4, -1, 10 - 1])

    def test_keypoint_depth_drops_depth_edges_only_when_asked(self):
        depth = np.full((20, 30), 2.0)
        depth[:, 15:] = 8.0  # an occlusion boundary between columns 14 and 15
        depth[3, 3] = 0.0  # a hole
        depth[10:, :6] = 2.0 + 0.01 * np.arange(6)  # a gentle slope: 0.5 % per pixel
        uv = np.array([[14.0, 5], [15.2, 5], [8, 5], [25, 5], [4, 3], [3, 12], [29.4, 19.3]])  # (u, v)
        assert keypoint_depth(depth, uv).tolist() == [2, 8, 2, 8, 2, 2.03, 8]  # nearest pixel; hole at (3,3) not hit
        got = keypoint_depth(depth, uv, edge_ratio=1.05)
        # both sides of the step lose their depth, so does the hole's neighbour; the slope and the
        # clipped corner pixel (its window repeats the border) keep theirs
        assert got.tolist() == [0, 0, 2, 8, 0, 2.03, 8]
        assert keypoint_depth(depth, uv, edge_ratio=5.0).tolist() == [2, 8, 2, 8, 0, 2.03, 8]
        for bad in (1.0, 0.5, float("nan"), True):
            with pytest.raises(ValueError, match="edge_ratio"):
                keypoint_depth(depth, uv, edge_ratio=bad)
            with pytest.raises(ValueError, match="depth_edge_ratio"):
                TrackerConfig(depth_edge_ratio=bad)

    def test_new_points_close_and_at_least_min(self):
        f = _frame(np.zeros((6, 2)), depth=np.array([5.0, 1.0, 0.0, 3.0, 9.0, 2.0]))
        f.map_ids[5] = 7  # already matched: never a candidate
        assert new_point_candidates(f, close_depth=4.0, min_new=1).tolist() == [1, 3]
        assert new_point_candidates(f, close_depth=0.5, min_new=3).tolist() == [1, 3, 0]
        assert new_point_candidates(f, close_depth=100, min_new=0).tolist() == [1, 3, 0, 4]


def _frame(uv, depth=None, desc=None, T_c_w=None):
    n = len(uv)
    desc = desc if desc is not None else np.zeros((n, 32), np.uint8)
    depth = depth if depth is not None else np.ones(n)
    feats = Features(np.asarray(uv, float), np.zeros(n, np.int64), desc)
    return Frame(0, feats, depth, right_coordinate(feats.uv[:, 0], depth, BF), K, T_c_w, image_size=(128, 208))


class TestOptimize:
    def test_jacobian_matches_finite_differences(self):
        from scdepth_mini.slam.optimize import apply_update
        T, pts = pose(0.05, -0.1, 0.02, [0.1, -0.2, 0.3]), scene_points(5)
        uv, ur, _ = observe(T, pts)
        uv = uv + 0.7
        e0, p_c, _ = residuals(T, pts, uv, ur, K, BF)
        J = jacobians(p_c, K, BF, ur >= 0)
        for d in range(6):
            xi = np.zeros(6)
            xi[d] = 1e-7
            num = (residuals(apply_update(T, xi), pts, uv, ur, K, BF)[0] - e0) / 1e-7
            assert np.allclose(num, J[:, :, d], rtol=1e-4, atol=1e-3)

    def test_huber_weight_per_edge(self):
        w = huber_weight(np.array([0.0, CHI2_3DOF, 4 * CHI2_3DOF]), np.full(3, CHI2_3DOF))
        assert np.allclose(w, [1.0, 1.0, 0.5])

    @pytest.mark.parametrize("with_depth", [True, False])
    def test_recovers_the_exact_pose_and_flags_outliers(self, with_depth):
        T_true, pts = pose(0.03, 0.08, -0.02, [0.3, -0.1, 0.5]), scene_points(200, 1)
        uv, ur, _ = observe(T_true, pts, with_depth)
        bad = np.arange(0, 200, 5)  # 20 % gross outliers
        uv[bad] += np.random.default_rng(2).uniform(20, 40, (len(bad), 2))
        start = pose(0.0, 0.0, 0.0, [0.2, 0.0, 0.3])
        res = optimize_pose(start, pts, uv, ur, np.ones(200), K, BF)
        assert np.abs(res.T_c_w - T_true).max() < 1e-6
        assert set(np.flatnonzero(~res.inlier)) == set(bad)

    def test_bad_shapes(self):
        with pytest.raises(ValueError, match="obs_uv"):
            optimize_pose(np.eye(4), np.zeros((3, 3)), np.zeros((2, 2)), np.zeros(3), np.ones(3), K, BF)


class TestMatching:
    def test_projected_points_find_their_keypoints_one_to_one(self):
        g = np.random.default_rng(3)
        T, pts = pose(0.0, 0.05, 0.0, [0.0, 0.0, 0.2]), scene_points(60, 4)
        uv, _, z = observe(T, pts)
        inside = (uv[:, 0] > 0) & (uv[:, 0] < 207) & (uv[:, 1] > 0) & (uv[:, 1] < 127)
        pts, uv, z = pts[inside], uv[inside], z[inside]
        desc = g.integers(0, 256, (len(pts), 32), dtype=np.uint8)
        order = g.permutation(len(pts))  # keypoints in another order, 1.5 px off
        frame = _frame(uv[order] + 1.5, depth=z[order], desc=desc[order])
        m = search_by_projection(frame, T, pts, desc, np.zeros(len(pts), np.int64), th=3.0, bf=BF)
        assert len(m) == len(pts)
        assert np.array_equal(order[m.kp_idx], m.point_idx)
        assert len(set(m.kp_idx)) == len(m)

    def test_descriptor_and_radius_gates(self):
        desc = np.zeros((1, 32), np.uint8)
        T, pts = np.eye(4), np.array([[0.0, 0.0, 5.0]])
        uv, _, z = observe(T, pts)
        far = _frame(uv + 10, depth=z, desc=desc)
        assert len(search_by_projection(far, T, pts, desc, np.zeros(1, np.int64), 3.0, BF)) == 0
        flipped = _frame(uv, depth=z, desc=np.full((1, 32), 255, np.uint8))  # 256 bits apart
        assert len(search_by_projection(flipped, T, pts, desc, np.zeros(1, np.int64), 3.0, BF)) == 0


class TestBundle:
    def test_local_ba_pulls_perturbed_keyframes_back(self):
        pts = scene_points(150, 5)
        poses = [pose(0, 0.02 * k, 0, [0.3 * k, 0, 0.2 * k]) for k in range(4)]
        world = Map()
        ids = world.add_points(pts.copy(), np.zeros((150, 32), np.uint8), np.zeros(150, np.int64), pts[:, 2])
        g = np.random.default_rng(6)
        for k, T in enumerate(poses):
            uv, ur, _ = observe(T, pts)
            T_noisy = T if k == 0 else pose(0.004, 0.02 * k, -0.003, [0.3 * k + 0.05, 0.03, 0.2 * k])
            world.keyframes.append(KeyFrame(k, T_noisy, ids, uv, ur, np.ones(150)))
        world.points += g.normal(0, 0.02, world.points.shape)
        before = max(np.abs(kf.T_c_w - T).max() for kf, T in zip(world.keyframes, poses))
        local_bundle_adjustment(world, K, BF, window=4)
        after = max(np.abs(kf.T_c_w - T).max() for kf, T in zip(world.keyframes, poses))
        assert before > 0.04 and after < 1e-5
        assert np.abs(world.points - pts).max() < 1e-4

    def test_older_keyframes_hold_the_points_they_made(self):
        # keyframes 0-1 saw the points with depth; the window (2-4, 2 fixed) sees them without
        # (2-dof edges): on its own the window is a monocular problem whose scale is free, so
        # only the older keyframes, taking part as fixed poses, pin the solution to the truth
        pts = scene_points(150, 7)
        poses = [pose(0, 0.02 * k, 0, [0.3 * k, 0, 0.2 * k]) for k in range(5)]
        world = Map()
        ids = world.add_points(pts.copy(), np.zeros((150, 32), np.uint8), np.zeros(150, np.int64), pts[:, 2])
        for k, T in enumerate(poses):
            uv, ur, _ = observe(T, pts, with_depth=k < 2)
            T_start = T if k < 3 else pose(0.004, 0.02 * k, -0.003, [0.3 * k + 0.08, 0.03, 0.2 * k - 0.05])
            world.keyframes.append(KeyFrame(k, T_start, ids, uv, ur, np.ones(150)))
        world.points = world.points * 1.05  # the points start 5 % too far from the origin
        local_bundle_adjustment(world, K, BF, window=3)
        assert max(np.abs(kf.T_c_w - T).max() for kf, T in zip(world.keyframes, poses)) < 1e-5
        assert np.abs(world.points - pts).max() < 1e-4


@pytest.fixture(scope="module")
def corridor():
    return render_sequence("corridor", 40, 128, 416, seed=3)


class TestTracking:
    def test_gt_depth_tracks_the_corridor(self, corridor):
        r = run_slam(corridor.images, corridor.depths, corridor.K)
        gt = np.linalg.inv(corridor.T_w_c[0]) @ corridor.T_w_c
        path = np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1).sum()
        assert r.initialized_at == 0 and np.allclose(r.T_w_c[0], np.eye(4))
        assert r.lost_frames == 0 and set(r.state) == {"OK"}
        assert ate(gt, r.T_w_c, "none") < 0.01 * path  # no alignment at all: frame 0 is the world
        assert r.keyframe[0] and 2 <= len(r.keyframes) < len(corridor)
        assert (r.tracked[1:] >= 30).all()

    def test_scaling_depth_scales_the_trajectory(self, corridor):
        a = run_slam(corridor.images[:15], corridor.depths[:15], corridor.K)
        b = run_slam(corridor.images[:15], 2.0 * corridor.depths[:15], corridor.K)
        assert np.allclose(b.T_w_c[:, :3, 3], 2.0 * a.T_w_c[:, :3, 3], atol=1e-4 * 2 * 9)
        assert np.allclose(b.T_w_c[:, :3, :3], a.T_w_c[:, :3, :3], atol=1e-5)

    def test_depth_scale_alignment_undoes_per_frame_scale_errors(self, corridor):
        n = 20
        f = 1.0 + 0.08 * np.random.default_rng(0).standard_normal(n)  # each frame's depth off by f_i
        f[0] = 1.0  # frame 0 fixes the map's scale
        depths = corridor.depths[:n] * f[:, None, None]
        plain = run_slam(corridor.images[:n], depths, corridor.K)
        def aligned_run(change):
            return run_slam(corridor.images[:n], depths, corridor.K,
                            config=TrackerConfig(align_depth_scale=True, align_max_change=change))
        aligned = aligned_run(np.inf)
        assert np.allclose(plain.depth_scale, 1.0)
        # the map asks each frame for 1 / f_i, the factor that brings its depth back to frame 0's scale
        assert np.abs(aligned.depth_scale[1:] * f[1:] - 1).max() < 0.01
        # on fewer points (those seen at about the depth they were made at) a little less exactly
        assert np.abs(aligned_run(0.1).depth_scale[1:] * f[1:] - 1).max() < 0.03
        gt = np.linalg.inv(corridor.T_w_c[0]) @ corridor.T_w_c[:n]
        assert ate(gt, aligned.T_w_c, "none") < 0.5 * ate(gt, plain.T_w_c, "none")

    def test_depth_scale_alignment_ignores_a_distance_dependent_bias(self, corridor):
        # the same error in every frame, but larger far away (D' = 10·(D/10)^0.8): the frames
        # agree in scale, so nothing should be rescaled. Points made far and seen nearer compare
        # two different errors: on all matched points the ratio drifts frame after frame; on
        # points at about the depth they were made at it stays at 1
        d = corridor.depths
        biased = np.where(d > 0, 10.0 * (np.maximum(d, 1e-6) / 10.0) ** 0.8, 0.0)
        def scales(change):
            cfg = TrackerConfig(align_depth_scale=True, align_max_change=change)
            return run_slam(corridor.images, biased, corridor.K, config=cfg).depth_scale
        assert scales(np.inf)[-1] < 0.9
        assert np.abs(np.log(scales(0.1))).max() < 0.07

    @pytest.mark.parametrize("bad", [0, -0.1, True, "0.1", None])
    def test_align_max_change_must_be_positive(self, bad):
        with pytest.raises(ValueError, match="align_max_change"):
            TrackerConfig(align_max_change=bad)

    def test_pose_guesses_are_used(self, corridor):
        n = 12
        gt = corridor.T_w_c[:n]
        rel = np.stack([np.eye(4)] + [np.linalg.inv(gt[i - 1]) @ gt[i] for i in range(1, n)])
        frames = np.repeat(corridor.images[:1], n, 0)  # every image the same: only the guess moves
        r = run_slam(frames, np.repeat(corridor.depths[:1], n, 0), corridor.K, rel)
        # the identical images pull the pose back to frame 0's view: tracking must override the guess
        assert np.abs(r.T_w_c[:, :3, 3]).max() < 0.05

    def test_lost_reinitialises_instead_of_dying(self, corridor):
        room = render_sequence("room", 2, 128, 416, seed=0)
        images = np.concatenate([corridor.images[:5], room.images[:1], corridor.images[5:8]])
        depths = np.concatenate([corridor.depths[:5], room.depths[:1], corridor.depths[5:8]])
        r = run_slam(images, depths, corridor.K)
        assert r.state[5] == "LOST" and np.isfinite(r.T_w_c).all()
        assert "LOST" not in r.state[:5]

    def test_too_few_keypoints_waits_in_init(self, corridor):
        flat = np.full((3, 128, 416, 3), 128, np.uint8)
        r = run_slam(flat, corridor.depths[:3], corridor.K)
        assert r.state == ("INIT",) * 3 and r.initialized_at == -1 and np.isnan(r.T_w_c).all()

    def test_bad_inputs(self, corridor):
        slam = PseudoRGBDSLAM(corridor.K)
        with pytest.raises(ValueError, match="depth: expected shape"):
            slam.track(corridor.images[0], corridor.depths[0][:10])
        with pytest.raises(ValueError, match="depth: expected finite"):
            slam.track(corridor.images[0], np.full((128, 416), np.nan))
        with pytest.raises(ValueError, match="pose_guess: expected a rigid"):
            slam.track(corridor.images[0], corridor.depths[0], 2 * np.eye(4))
        with pytest.raises(ValueError, match="K: expected"):
            PseudoRGBDSLAM(np.eye(2))
        with pytest.raises(ValueError, match="images: expected"):
            run_slam(corridor.images[:2].astype(float), corridor.depths[:2], corridor.K)
        with pytest.raises(ValueError, match="depths: expected 2"):
            run_slam(corridor.images[:2], corridor.depths[:3], corridor.K)
