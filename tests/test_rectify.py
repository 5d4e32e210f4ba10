"""Tests for data/rectify.py: weak rectification (derotation) of training pairs."""
import numpy as np
import pytest
import torch

from scdepth_mini import geometry
from scdepth_mini.data import render_sequence
from scdepth_mini.data.snippets import SnippetDataset, collate
from scdepth_mini.data import images_to_tensor
from scdepth_mini.data.rectify import (derotate, derotate_valid, derotated_poses, estimate_rotation,
                                       rectified_sources, rotation_homography, video_rotations)
from scdepth_mini.inference import predict_relative_poses
from scdepth_mini.warp import inverse_warp


def angle_deg(R):
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))


def rel(seq, t, s):
    """T_src_tgt (4,4) float64 from the ground truth."""
    return np.linalg.inv(seq.T_w_c[s]) @ seq.T_w_c[t]


def photo_error(seq, t, s, R):
    """Mean abs difference (grey levels) between target and derotated source where the latter saw the source."""
    valid = derotate_valid(seq.images[s].shape, seq.K, R)
    return np.abs(derotate(seq.images[s], seq.K, R).astype(float) - seq.images[t])[valid].mean()


@pytest.fixture(scope="module")
def room():
    return render_sequence("room", 8, 128, 160, seed=0, num_moving=0)


class TestDerotate:
    def test_identity_is_exact(self, room):
        np.testing.assert_array_equal(derotate(room.images[0], room.K, np.eye(3)), room.images[0])

    def test_pure_rotation_is_undone(self, room):
        # a pure-rotation source made by hand: img_src(K R K^-1 x) = img_tgt(x) for every x
        R = geometry.euler_to_mat(torch.tensor([[0.02, -0.03, 0.01]], dtype=torch.float64))[0].numpy()
        img_src = derotate(room.images[3], room.K, R.T)  # the target seen from a camera rotated by R
        back = derotate(img_src, room.K, R)
        valid = derotate_valid(img_src.shape, room.K, R) & derotate_valid(img_src.shape, room.K, R.T)
        assert np.abs(back.astype(float) - room.images[3])[valid].mean() < 3  # two bilinear resamplings

    def test_gt_rotation_removes_most_of_the_difference(self, room):
        for t, s in ((3, 1), (3, 5), (4, 7)):
            R = rel(room, t, s)[:3, :3]
            assert angle_deg(R) > 1.0 and np.linalg.norm(rel(room, t, s)[:3, 3]) < 0.1  # rotation-heavy pair
            before = np.abs(room.images[s].astype(float) - room.images[t]).mean()
            after = photo_error(room, t, s, R)
            assert after < 0.7 * before  # what is left is the translation parallax
            assert photo_error(room, t, s, R.T) > after  # direction: R, not its inverse

    def test_homography_maps_target_rays_to_source(self, room):
        R = rel(room, 3, 1)[:3, :3]
        uv1 = np.array([40.0, 30.0, 1.0])
        ray_src = R @ np.linalg.inv(room.K) @ uv1  # the target ray in the source camera
        expect = (room.K @ ray_src)[:2] / ray_src[2]
        got = rotation_homography(room.K, R) @ uv1
        np.testing.assert_allclose(got[:2] / got[2], expect)


class TestEstimateRotation:
    def test_room_pairs_within_about_a_degree(self, room):
        for t, s in ((3, 1), (3, 5), (4, 7)):
            est = estimate_rotation(room.images[t], room.images[s], room.K)
            assert est.ok and est.num_inliers >= 15 and est.num_matches >= est.num_inliers
            assert angle_deg(est.R @ rel(room, t, s)[:3, :3].T) < 1.5  # rotation-translation ambiguity
            before = np.abs(room.images[s].astype(float) - room.images[t]).mean()
            assert photo_error(room, t, s, est.R) < 0.7 * before

    def test_driving_pair_is_accurate(self):
        seq = render_sequence("corridor", 4, 128, 416, seed=0, num_moving=0)
        est = estimate_rotation(seq.images[2], seq.images[0], seq.K)
        assert est.ok and angle_deg(est.R @ rel(seq, 2, 0)[:3, :3].T) < 0.5

    def test_textureless_falls_back_to_identity(self, room):
        flat = np.full_like(room.images[0], 128)
        est = estimate_rotation(flat, flat, room.K)
        assert not est.ok and np.array_equal(est.R, np.eye(3))

    def test_bad_image_named(self, room):
        with pytest.raises(ValueError, match="img_src"):
            estimate_rotation(room.images[0], room.images[0][..., 0], room.K)


class TestPosesAndDataset:
    def test_remaining_motion_is_translation(self, room):
        T = torch.from_numpy(np.stack([rel(room, 3, 1), rel(room, 3, 5)]))
        out = derotated_poses(T, T[:, :3, :3])
        torch.testing.assert_close(out[:, :3, :3], torch.eye(3, dtype=T.dtype).expand(2, 3, 3))
        torch.testing.assert_close(out[:, :3, 3:], T[:, :3, :3].transpose(1, 2) @ T[:, :3, 3:])

    def test_rectified_pose_reconstructs_target(self, room):
        """inverse_warp of the derotated source with T_src'_tgt rebuilds the target (pins the pose)."""
        item = SnippetDataset(room, rectify="gt")[2]  # target 3
        img = inverse_warp(item.imgs_src, item.depth_tgt.expand(2, 1, -1, -1), item.T_src_tgt,
                           item.K).img
        valid = torch.from_numpy(np.stack([derotate_valid(room.images[s].shape, room.K, rel(room, 3, s)[:3, :3])
                                           for s in (2, 4)]))[:, None].expand(2, 3, -1, -1)
        valid = valid[:, :, 4:-4, 4:-4]  # bilinear rims of the black border
        err = (img - item.img_tgt)[:, :, 4:-4, 4:-4].abs()[valid]
        assert err.mean() < 0.02
        assert item.T_src_tgt.shape == (2, 4, 4)
        torch.testing.assert_close(item.T_src_tgt[:, :3, :3], torch.eye(3).expand(2, 3, 3), atol=1e-6, rtol=0)

    def test_dataset_orb_matches_rectified_sources(self, room):
        ds = SnippetDataset(room, offset=2, rectify="orb", augment=True, seed=1)
        item = ds[0]
        assert item.imgs_src.shape == (2, 3, 128, 160) and item.T_src_tgt.shape == (2, 4, 4)
        imgs, R = rectified_sources(room, 2, (0, 4), "orb")
        assert imgs.shape == (2, 128, 160, 3) and imgs.dtype == np.uint8 and R.shape == (2, 3, 3)
        plain = SnippetDataset(room, offset=2, rectify="orb")[0]
        torch.testing.assert_close(plain.imgs_src, torch.from_numpy(imgs).permute(0, 3, 1, 2).float() / 255)

    def test_dataset_keeps_each_pair_rotation_not_its_frames(self, room, monkeypatch):
        """ORB runs once per pair; the derotated frames are rebuilt from the kept R on every
        access (so a dataset read from disk is not copied into memory), the same each time."""
        import scdepth_mini.data.rectify as rectify_mod
        calls = []
        real = rectify_mod.estimate_rotation
        monkeypatch.setattr(rectify_mod, "estimate_rotation", lambda *a, **k: calls.append(1) or real(*a, **k))
        ds = SnippetDataset(room, offset=2, rectify="orb")
        first, again = ds[0], ds[0]
        assert len(calls) == 2  # two sources, estimated on the first access only
        torch.testing.assert_close(first.imgs_src, again.imgs_src, rtol=0, atol=0)
        torch.testing.assert_close(first.content_src, again.content_src, rtol=0, atol=0)
        kept = [r for v in vars(ds).values() if isinstance(v, dict) for r in v.values()]
        assert kept and all(np.shape(r) == (2, 3, 3) for r in kept)  # rotations, no frames

    def test_gt_needs_poses(self, room):
        class NoPoses:
            images, K = room.images, room.K
        with pytest.raises(ValueError, match="T_w_c"):
            SnippetDataset(NoPoses(), rectify="gt")
        with pytest.raises(ValueError, match="rotation"):
            rectified_sources(room, 3, (2,), rotation="sift")


class TestVideoRotations:
    def test_gt_is_each_consecutive_pair(self, room):
        R = video_rotations(room.images, room.K, "gt", room.T_w_c)
        assert R.shape == (8, 3, 3) and np.array_equal(R[0], np.eye(3))
        for i in range(1, 8):
            np.testing.assert_allclose(R[i], rel(room, i, i - 1)[:3, :3], atol=1e-12)

    def test_orb_is_close_to_gt(self, room):
        R_orb = video_rotations(room.images[:4], room.K, "orb")
        R_gt = video_rotations(room.images[:4], room.K, "gt", room.T_w_c[:4])
        assert max(angle_deg(a @ b.T) for a, b in zip(R_orb, R_gt)) < 1.5  # same bound as the pairs above

    def test_bad_arguments(self, room):
        with pytest.raises(ValueError, match="rotation: expected"):
            video_rotations(room.images, room.K, "sift")
        with pytest.raises(ValueError, match="T_w_c"):
            video_rotations(room.images, room.K, "gt")


class ZeroPose(torch.nn.Module):
    """A PoseNet stand-in that sees no motion: pose vector 0 (T = I) whatever the images."""
    def __init__(self):
        super().__init__()
        self.seen = []
        self.w = torch.nn.Parameter(torch.zeros(1))

    def forward(self, tgt, src):
        self.seen.append(src.clone())
        return torch.zeros(len(tgt), 6) * self.w


class TestPredictRelativePoses:
    def test_rotations_are_put_back(self, room):
        # a network that sees no motion in the derotated pairs: the poses are exactly [R | 0]
        R = video_rotations(room.images, room.K, "gt", room.T_w_c)
        rel = predict_relative_poses(ZeroPose(), images_to_tensor(room.images), R, room.K, batch_size=3)
        assert rel.shape == (8, 4, 4) and np.array_equal(rel[0], np.eye(4))
        np.testing.assert_allclose(rel[1:, :3, :3], R[1:], atol=1e-12)
        np.testing.assert_allclose(rel[1:, :3, 3], 0.0, atol=1e-12)

    def test_sources_are_derotated_before_the_network(self, room):
        R = video_rotations(room.images, room.K, "gt", room.T_w_c)
        net = ZeroPose()
        predict_relative_poses(net, images_to_tensor(room.images), R, room.K, batch_size=16)
        src = net.seen[0]  # normalised (x - 0.45) / 0.225, sources of targets 1..7
        expect = derotate(room.images[2].astype(np.float32) / 255, room.K, R[3])  # source of target 3
        np.testing.assert_allclose(src[2].permute(1, 2, 0).numpy() * 0.225 + 0.45, expect, atol=1e-5)


def test_dataset_content_masks_mark_the_derotated_border(room):
    ds = SnippetDataset(room, offset=3, rectify="gt")
    item = ds[0]  # target 3, sources 0 and 6
    assert item.content_src.shape == (2, 1, 128, 160) and item.content_src.dtype == torch.float32
    for k, s in enumerate((0, 6)):
        R = rel(room, 3, s)[:3, :3]
        np.testing.assert_array_equal(item.content_src[k, 0].numpy() == 1, derotate_valid(room.images[s].shape, room.K, R))
    assert (item.content_src == 0).any() and item.content_src.mean() > 0.5
    assert SnippetDataset(room, offset=3)[0].content_src is None  # not rectified: every pixel is picture
    aug = SnippetDataset(room, offset=3, rectify="gt", augment=True, seed=2)[0]
    # augmented together with the images: black (0) source pixels are border, white ones picture
    black = aug.imgs_src.sum(1, keepdim=True) == 0
    assert aug.content_src.shape == (2, 1, 128, 160) and not (black & (aug.content_src == 1)).any()
    batch = collate([ds[0], ds[1]])
    assert batch.content_src.shape == (2, 2, 1, 128, 160)


def test_inference_rotations_follow_the_config_and_never_use_gt(room):
    from scdepth_mini.inference import inference_rotations
    from scdepth_mini.train import TrainConfig
    assert inference_rotations(TrainConfig(scene="room"), room.images[:3], room.K) is None
    got = inference_rotations(TrainConfig(scene="room", rectify="gt"), room.images[:3], room.K)
    np.testing.assert_array_equal(got, video_rotations(room.images[:3], room.K, "orb"))
