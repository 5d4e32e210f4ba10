"""Tests for data/folders.py: prepared folders, image folders, videos, motion checks."""
import math

import cv2
import numpy as np
import pytest
import torch

from scdepth_mini.data import render_sequence
from scdepth_mini.data.folders import (FrameFiles, VideoFrames, check_motion, describe, fov_intrinsics,
                                       frame_differences, load_image_folder, load_prepared_folder, load_video,
                                       static_spans)
from scdepth_mini.data.snippets import SnippetDataset

H, W = 64, 96


@pytest.fixture(scope="module")
def seqs():
    return [render_sequence("room", 5, H, W, seed=s) for s in (0, 1)]


def write_frames(folder, images, ext=".png"):
    folder.mkdir(parents=True, exist_ok=True)
    for i, img in enumerate(images):
        cv2.imwrite(str(folder / f"{i:06d}{ext}"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))


def write_cam(folder, K):
    (folder / "cam.txt").write_text("\n".join(" ".join(f"{v:.17g}" for v in row) for row in K) + "\n")


@pytest.fixture
def prepared(tmp_path, seqs):
    """root/ with scenes a (train) and b (val), written as PNG + cam.txt."""
    for name, seq in zip("ab", seqs):
        write_frames(tmp_path / name, seq.images)
        write_cam(tmp_path / name, seq.K)
    (tmp_path / "train.txt").write_text("a\n")
    (tmp_path / "val.txt").write_text("b\n")
    return tmp_path


class TestPreparedFolder:
    def test_loads_exact_pixels_and_K(self, prepared, seqs):
        for split, seq in (("train", seqs[0]), ("val", seqs[1])):
            (video,) = load_prepared_folder(prepared, split)
            assert isinstance(video, VideoFrames)
            assert video.images.dtype == np.uint8 and video.images.shape == (5, H, W, 3)
            np.testing.assert_array_equal(video.images, seq.images)
            np.testing.assert_allclose(video.K, seq.K, rtol=0, atol=1e-12)
            assert video.frame_indices == tuple(range(5)) and "cam.txt" in video.intrinsics_note
            assert video.depths is None and video.T_w_c is None

    def test_missing_split_list(self, prepared):
        (prepared / "val.txt").unlink()
        with pytest.raises(FileNotFoundError, match="val.txt"):
            load_prepared_folder(prepared, "val")

    def test_missing_scene_folder(self, prepared):
        (prepared / "train.txt").write_text("a\nnowhere\n")
        with pytest.raises(FileNotFoundError, match="nowhere"):
            load_prepared_folder(prepared)

    def test_missing_cam_txt(self, prepared):
        (prepared / "a" / "cam.txt").unlink()
        with pytest.raises(FileNotFoundError, match=r"a/cam.txt: missing; the SC-Depth prepared format needs"):
            load_prepared_folder(prepared)

    @pytest.mark.parametrize("text", ["1 0 2\n0 1 2\n", "1 0 2 0 1 2 0 0 x", "1 0 2 0 1 2 0 0 5", "-5 0 2 0 5 2 0 0 1"])
    def test_malformed_cam_txt(self, prepared, text):
        (prepared / "a" / "cam.txt").write_text(text)
        with pytest.raises(ValueError, match="cam.txt"):
            load_prepared_folder(prepared)

    def test_corrupt_frame_names_the_file(self, prepared):
        (prepared / "a" / "000002.png").write_bytes(b"not a png at all \x00\x01\x02")
        with pytest.raises(ValueError, match="000002.png"):
            load_prepared_folder(prepared)

    def test_too_few_frames(self, prepared):
        for i in (2, 3, 4):
            (prepared / "a" / f"{i:06d}.png").unlink()
        with pytest.raises(ValueError, match=r"/a: .*found 2"):
            load_prepared_folder(prepared)


class TestImageFolder:
    def test_fov_guess(self, tmp_path, seqs):
        write_frames(tmp_path / "f", seqs[0].images, ".jpg")
        video = load_image_folder(tmp_path / "f", step=2)
        f = (W / 2) / math.tan(math.radians(60) / 2)
        np.testing.assert_allclose(video.K, [[f, 0, (W - 1) / 2], [0, f, (H - 1) / 2], [0, 0, 1]])
        assert "60° horizontal field-of-view guess" in video.intrinsics_note and "K=" in video.intrinsics_note
        assert video.frame_indices == (0, 2, 4) and video.images.shape == (3, H, W, 3)
        assert np.abs(video.images.astype(float) - seqs[0].images[::2]).mean() < 5  # JPEG loss

    def test_given_K_and_resize(self, tmp_path, seqs):
        write_frames(tmp_path / "f", seqs[0].images)
        video = load_image_folder(tmp_path / "f", K=seqs[0].K, resize=(32, 48))
        assert video.images.shape == (5, 32, 48, 3)
        K = seqs[0].K
        np.testing.assert_allclose(video.K[0], [K[0, 0] / 2, 0, (K[0, 2] + 0.5) / 2 - 0.5])
        np.testing.assert_allclose(video.K[1], [0, K[1, 1] / 2, (K[1, 2] + 0.5) / 2 - 0.5])
        # a resized FOV guess equals the guess made at the new size
        guessed = load_image_folder(tmp_path / "f", fov_deg=70, resize=(32, 48))
        np.testing.assert_allclose(guessed.K, fov_intrinsics(32, 48, 70))

    def test_K_and_fov_together_refused(self, tmp_path, seqs):
        write_frames(tmp_path / "f", seqs[0].images)
        with pytest.raises(ValueError, match="fov_deg"):
            load_image_folder(tmp_path / "f", K=seqs[0].K, fov_deg=60)


def test_video_round_trip(tmp_path, seqs):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (W, H))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG .avi files (no video encoder)")
    images = np.concatenate([s.images for s in seqs])  # 10 frames
    for img in images:
        writer.write(cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    writer.release()
    video = load_video(path, step=2)
    assert video.frame_indices == (0, 2, 4, 6, 8) and video.images.shape == (5, H, W, 3)
    assert np.abs(video.images.astype(float) - images[::2]).mean() < 10  # codec loss
    assert len(load_video(path, step=3, max_frames=2)) == 2
    with pytest.raises(FileNotFoundError, match="missing.avi"):
        load_video(tmp_path / "missing.avi")
    (tmp_path / "junk.avi").write_bytes(b"\x00" * 100)
    with pytest.raises(ValueError, match="junk.avi"):
        load_video(tmp_path / "junk.avi")


class TestMotion:
    def test_finds_rendered_static_span(self):
        seq = render_sequence("room", 10, H, W, seed=0, static_spans=[(3, 7)])  # a moving ball keeps moving
        assert static_spans(seq.images) == [(3, 7)]
        report = check_motion(seq)
        assert report.num_frames == 10 and report.static_spans == ((3, 7),)
        assert report.fraction_static == pytest.approx(4 / 9)

    def test_all_static_refused(self, seqs):
        clip = VideoFrames(np.repeat(seqs[0].images[:1], 4, 0), seqs[0].K, "still", "-", (0, 1, 2, 3), "given")
        with pytest.raises(ValueError, match="still: the whole clip is static"):
            check_motion(clip)

    def test_describe(self, seqs):
        video = VideoFrames(seqs[0].images, fov_intrinsics(H, W), "clip", "x.mp4", tuple(range(5)), "a guess")
        text = describe(video)
        assert "5 frames" in text and f"{H}x{W}" in text and "a guess" in text and "static spans" in text


def test_snippet_dataset_accepts_video_frames(prepared):
    (video,) = load_prepared_folder(prepared)
    item = SnippetDataset(video)[0]
    assert item.img_tgt.shape == (3, H, W) and item.imgs_src.shape == (2, 3, H, W)
    assert item.depth_tgt is None and item.T_src_tgt is None and item.index == 1


class TestFrameFiles:
    """Lazy frames (FrameFiles): the same pixels and K as the eager loaders, read on access."""

    def test_same_frames_and_K_as_eager(self, tmp_path, seqs):
        write_frames(tmp_path / "f", seqs[0].images)
        eager = load_image_folder(tmp_path / "f", fov_deg=70, resize=(32, 64))
        lazy = load_image_folder(tmp_path / "f", fov_deg=70, resize=(32, 64), lazy=True)
        assert isinstance(lazy.images, FrameFiles) and lazy.images.shape == eager.images.shape == (5, 32, 64, 3)
        np.testing.assert_array_equal(lazy.K, eager.K)
        np.testing.assert_array_equal(np.asarray(lazy.images), eager.images)
        part = lazy.images[1:5:2]
        assert isinstance(part, FrameFiles) and len(part) == 2
        np.testing.assert_array_equal(part[1], eager.images[3])
        np.testing.assert_array_equal(lazy.images[-1], eager.images[-1])
        np.testing.assert_array_equal(frame_differences(lazy.images), frame_differences(eager.images))

    def test_prepared_folder_lazy(self, prepared):
        (eager,), (lazy,) = load_prepared_folder(prepared, step=2), load_prepared_folder(prepared, step=2, lazy=True)
        assert isinstance(lazy.images, FrameFiles) and lazy.frame_indices == eager.frame_indices == (0, 2, 4)
        np.testing.assert_array_equal(np.asarray(lazy.images), eager.images)
        a, b = SnippetDataset(lazy, augment=True, seed=3)[0], SnippetDataset(eager, augment=True, seed=3)[0]
        assert torch.equal(a.img_tgt, b.img_tgt) and torch.equal(a.imgs_src, b.imgs_src) and torch.equal(a.K, b.K)

    def test_a_frame_of_another_size_names_its_file(self, tmp_path, seqs):
        write_frames(tmp_path / "f", seqs[0].images)
        cv2.imwrite(str(tmp_path / "f" / "000003.png"), np.zeros((10, 12, 3), np.uint8))
        files = load_image_folder(tmp_path / "f", lazy=True).images
        files[2]  # the others read fine
        with pytest.raises(ValueError, match="000003.png: frame size \\(10, 12\\) differs"):
            files[3]
        with pytest.raises(ValueError, match="paths: expected at least one frame file"):
            FrameFiles([])
