"""data/snippets.py: snippet layout, augmentation with intrinsics, reproducibility."""
import numpy as np
import pytest
import torch

from scdepth_mini import inverse_warp
from scdepth_mini.data import render_sequence
from scdepth_mini.data.snippets import MIRROR, SnippetDataset, augment, collate


@pytest.fixture(scope="module")
def corridor():
    return render_sequence("corridor", 6, 128, 416, seed=2, num_moving=0)


def reconstruction_error(s, j, T=None):
    """Mean |target − warped source j| (0-255 units) on valid pixels, GT depth and pose."""
    r = inverse_warp(s.imgs_src[j:j + 1], s.depth_tgt[None], s.T_src_tgt[j:j + 1] if T is None else T, s.K)
    v = r.valid[0, 0] > 0
    return 255 * (r.img[0] - s.img_tgt).abs().mean(0)[v].mean().item()


def test_layout(corridor):
    ds = SnippetDataset(corridor, offset=2)
    assert len(ds) == 2 and ds[0].index == 2
    s = ds[0]
    assert torch.equal(s.imgs_src[0], torch.from_numpy(corridor.images[0]).permute(2, 0, 1).float() / 255)
    assert torch.equal(s.imgs_src[1], torch.from_numpy(corridor.images[4]).permute(2, 0, 1).float() / 255)
    expected = np.linalg.inv(corridor.T_w_c[0]) @ corridor.T_w_c[2]
    assert np.allclose(s.T_src_tgt[0].numpy(), expected, atol=1e-6)
    batch = collate([ds[0], ds[1]])
    assert batch.img_tgt.shape == (2, 3, 128, 416) and batch.imgs_src.shape == (2, 2, 3, 128, 416)
    assert batch.K.shape == (2, 3, 3) and batch.index.tolist() == [2, 3]


@pytest.mark.parametrize("profile", ["clean", "official"])
def test_augmented_snippet_still_reconstructs(corridor, profile):
    flips = {np.random.default_rng([seed, 0, 2]).random() < 0.5 for seed in range(6)}
    assert flips == {True, False}  # the six draws include flipped and unflipped snippets
    for seed in range(6):
        s = SnippetDataset(corridor, augment=True, profile=profile, seed=seed)[2]
        for j in range(2):
            assert reconstruction_error(s, j) < 1.5
        assert s.img_tgt.shape == (3, 128, 416) and s.depth_tgt.shape == (1, 128, 416)


def test_flip_mirrors_pose_and_intrinsics(corridor):
    rng_seed = next(seed for seed in range(50) if np.random.default_rng([seed, 0, 2]).random() < 0.5)
    s = SnippetDataset(corridor, augment=True, seed=rng_seed)[2]
    good = reconstruction_error(s, 1)
    unmirrored = MIRROR.float() @ s.T_src_tgt[1:2] @ MIRROR.float()
    assert reconstruction_error(s, 1, unmirrored) > 3 * good  # the mirror is needed


def test_augment_intrinsics_exact_for_clean_crop():
    # a flip-free draw: check K against the resize ratio and crop offset by hand
    frames = np.zeros((3, 20, 40, 3), np.uint8)
    K = np.array([[30.0, 0, 19.5], [0, 30.0, 9.5], [0, 0, 1]])
    seed = next(s for s in range(50) if np.random.default_rng(s).random() >= 0.5)
    rng = np.random.default_rng(seed)
    rng.random()
    xs, ys = rng.uniform(1, 1.15, size=2)
    nh, nw = int(20 * ys), int(40 * xs)
    top, left = int(rng.integers(0, nh - 20 + 1)), int(rng.integers(0, nw - 40 + 1))
    out, K2, _, flipped = augment(frames, K, np.random.default_rng(seed), "clean")
    assert not flipped and out.shape == frames.shape
    sx, sy = nw / 40, nh / 20
    assert np.allclose(K2, [[30 * sx, 0, (19.5 + 0.5) * sx - 0.5 - left], [0, 30 * sy, (9.5 + 0.5) * sy - 0.5 - top], [0, 0, 1]])


def test_reproducible_per_item_and_epoch(corridor):
    a = SnippetDataset(corridor, augment=True, seed=7)
    b = SnippetDataset(corridor, augment=True, seed=7)
    assert torch.equal(a[1].img_tgt, b[1].img_tgt) and torch.equal(a[1].K, b[1].K)
    b.epoch = 1
    assert not torch.equal(a[1].K, b[1].K)


def test_bad_input(corridor):
    with pytest.raises(ValueError, match="offset: expected an int ≥ 1, got 0"):
        SnippetDataset(corridor, offset=0)
    with pytest.raises(ValueError, match="sequence: expected at least 7 frames for offset 3, got 6"):
        SnippetDataset(corridor, offset=3)
    with pytest.raises(ValueError, match="profile: expected one of"):
        SnippetDataset(corridor, profile="paper")


def test_several_videos_never_mix_frames():
    a = render_sequence("corridor", 4, 64, 96, seed=0, num_moving=0)
    b = render_sequence("corridor", 5, 64, 96, seed=1, num_moving=0)
    ds = SnippetDataset([a, b])
    assert len(ds) == 2 + 3 and [(s.video, s.index) for s in (ds[0], ds[2], ds[4])] == [(0, 1), (1, 1), (1, 3)]
    s = ds[3]  # video 1, target 2: sources are frames 1 and 3 of video b
    assert torch.equal(s.imgs_src[1], torch.from_numpy(b.images[3]).permute(2, 0, 1).float() / 255)
    assert np.allclose(s.T_src_tgt[0].numpy(), np.linalg.inv(b.T_w_c[1]) @ b.T_w_c[2], atol=1e-6)
    assert collate([ds[0], ds[4]]).video.tolist() == [0, 1]
    with pytest.raises(ValueError, match=r"sequence\[1\]: expected at least 3 frames"):
        SnippetDataset([a, render_sequence("corridor", 2, 64, 96, seed=1)])
