"""Tests for data/sources.py and training on your own frames (TrainConfig.data, --data)."""
import cv2
import numpy as np
import pytest
import torch

from scdepth_mini.data import VideoFrames, load_prepared_folder, load_training_data, moving_runs, render_sequence
from scdepth_mini.data.scenes import intrinsics
from scdepth_mini.train import TrainConfig, load_checkpoint, train

SIZE = (64, 96)  # the training size; the files are written at 96x144 (1.5x), so every loader resizes


def write_frames(folder, images):
    folder.mkdir(parents=True, exist_ok=True)
    for i, img in enumerate(images):
        cv2.imwrite(str(folder / f"{i:06d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))


def write_cam(folder, K):
    (folder / "cam.txt").write_text("\n".join(" ".join(f"{v:.17g}" for v in row) for row in K) + "\n")


@pytest.fixture(scope="module")
def clips():
    """Two corridor layouts at 96x144 (7 and 5 frames) and a room clip whose camera stops for frames 4-6."""
    stop = render_sequence("room", 10, 96, 144, seed=2, static_spans=[(4, 7)])
    return render_sequence("corridor", 7, 96, 144, seed=0), render_sequence("corridor", 5, 96, 144, seed=1), stop


@pytest.fixture
def prepared(tmp_path, clips):
    """root/ in the SC-Depth layout: scenes a, b for training, v for validation."""
    for name, seq in zip("abv", (clips[0], clips[2], clips[1])):
        write_frames(tmp_path / name, seq.images)
        write_cam(tmp_path / name, seq.K)
    (tmp_path / "train.txt").write_text("a\nb\n")
    (tmp_path / "val.txt").write_text("v\n")
    return tmp_path


def frames_of(seq, name="clip"):
    return VideoFrames(seq.images, seq.K, name, "-", tuple(range(len(seq.images))), "given")


class TestMovingRuns:
    def test_cut_at_the_stop(self, clips):
        """The room camera stands still for frames 4-6 (render_sequence's static span (4, 7)):
        the runs are frames 0-3 and 7-9, with the frame indices they came from."""
        runs = moving_runs(frames_of(clips[2]))
        assert [r.name for r in runs] == ["clip[0:4]", "clip[7:10]"]
        assert runs[1].frame_indices == (7, 8, 9) and np.array_equal(runs[1].images, clips[2].images[7:])
        assert [r.name for r in moving_runs(frames_of(clips[2]), min_frames=4)] == ["clip[0:4]"]

    def test_a_clip_that_never_stops_is_kept_whole(self, clips):
        video = frames_of(clips[0])
        assert moving_runs(video) == [video]

    def test_still_clip_has_no_run(self, clips):
        still = VideoFrames(np.repeat(clips[0].images[:1], 5, 0), clips[0].K, "still", "-", tuple(range(5)), "given")
        assert moving_runs(still) == []


class TestLoadTrainingData:
    def test_prepared_folder(self, prepared, clips):
        data = load_training_data(prepared, SIZE)
        assert data.kind == "prepared"
        assert [v.name for v in data.train] == ["a", "b[0:4]", "b[7:10]"] and [v.name for v in data.val] == ["v"]
        assert all(v.images.shape[1:3] == SIZE for v in data.train + data.val)
        # K follows the 1.5x downscale exactly: the scene's own K at the training size (pixel centres at integers)
        np.testing.assert_allclose(data.train[0].K, intrinsics("corridor", *SIZE), atol=1e-9)
        np.testing.assert_allclose(data.train[1].K, intrinsics("room", *SIZE), atol=1e-9)
        assert "14 in 3 moving run(s)" in data.note and "cam.txt" in data.note and "1 run(s) from val.txt" in data.note
        # frames stay on disk (FrameFiles) and read back as the eager loader's pixels
        from scdepth_mini.data.folders import FrameFiles
        assert all(isinstance(v.images, FrameFiles) for v in data.train + data.val)
        (eager,) = load_prepared_folder(prepared, "val", resize=SIZE)
        np.testing.assert_array_equal(np.asarray(data.val[0].images), eager.images)

    def test_step(self, prepared):
        data = load_training_data(prepared, SIZE, step=2)
        assert data.train[0].frame_indices == (0, 2, 4, 6)  # scene a, 7 frames
        assert "every 2" in data.note

    def test_frame_folder_with_and_without_cam_txt(self, tmp_path, clips):
        write_frames(tmp_path / "f", clips[0].images)
        guess = load_training_data(tmp_path / "f", SIZE)
        assert guess.kind == "folder" and guess.val == () and "60° horizontal field-of-view guess" in guess.note
        assert guess.train[0].K[0, 0] == pytest.approx((SIZE[1] / 2) / np.tan(np.radians(30)))
        assert "validation: none" in guess.note
        fov = load_training_data(tmp_path / "f", SIZE, fov_deg=90.0)
        assert fov.train[0].K[0, 0] == pytest.approx(SIZE[1] / 2)
        write_cam(tmp_path / "f", clips[0].K)
        calibrated = load_training_data(tmp_path / "f", SIZE)
        np.testing.assert_allclose(calibrated.train[0].K, intrinsics("corridor", *SIZE), atol=1e-9)
        assert str(tmp_path / "f" / "cam.txt") in calibrated.note
        with pytest.raises(ValueError, match="data_fov: .*cam.txt gives the folder's K"):
            load_training_data(tmp_path / "f", SIZE, fov_deg=60.0)

    def test_video_file(self, tmp_path, clips):
        path = tmp_path / "clip.avi"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (144, 96))
        if not writer.isOpened():
            pytest.skip("this OpenCV build cannot write MJPG .avi files (no video encoder)")
        for img in clips[0].images:
            writer.write(cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        writer.release()
        data = load_training_data(path, SIZE, fov_deg=70.0)
        assert data.kind == "video" and len(data.train) == 1 and data.train[0].images.shape == (7, *SIZE, 3)
        assert "70° horizontal field of view" in data.note

    def test_errors_name_the_input(self, tmp_path, prepared, clips):
        with pytest.raises(FileNotFoundError, match="data: .*nowhere not found"):
            load_training_data(tmp_path / "nowhere", SIZE)
        with pytest.raises(ValueError, match="data_fov: .*prepared folder"):
            load_training_data(prepared, SIZE, fov_deg=60.0)
        with pytest.raises(ValueError, match="data_step: expected an int ≥ 1"):
            load_training_data(prepared, SIZE, step=0)
        with pytest.raises(ValueError, match="data_fov: expected .* got 180"):
            load_training_data(prepared, SIZE, fov_deg=180)
        with pytest.raises(ValueError, match="no moving stretch of at least 9 frames"):  # offset 4: all runs shorter
            load_training_data(prepared, SIZE, min_frames=9)
        (tmp_path / "b" / "cam.txt").unlink()
        with pytest.raises(FileNotFoundError, match="b/cam.txt: missing"):
            load_training_data(prepared, SIZE)
        write_frames(tmp_path / "still", np.repeat(clips[0].images[:1], 6, 0))
        with pytest.raises(ValueError, match="still has no moving stretch of at least 3 frames.*camera must move"):
            load_training_data(tmp_path / "still", SIZE)


def test_train_on_a_prepared_folder(prepared):
    """Two steps on the folder; the validation figures are Eq. 1's terms on the val.txt scene's
    snippets (no ground truth, no augmentation): snippet_loss on those 3 snippets, computed here
    with the result's networks in eval mode. The checkpoint keeps the data path, and evaluating
    it needs a named synthetic scene."""
    from scdepth_mini.data import normalize
    from scdepth_mini.data.snippets import SnippetDataset, collate
    from scdepth_mini.evaluate import evaluate_networks
    from scdepth_mini.objective import snippet_loss
    cfg = TrainConfig.preset("cpu-tiny", height=SIZE[0], width=SIZE[1], steps=2, batch_size=4, data=str(prepared))
    res = train(cfg, out_dir=prepared / "run", progress=False)
    (step, figures), = res.validation
    assert step == 2 and set(figures) == {"val_total", "val_photo", "val_geometry", "val_smooth"}
    items = SnippetDataset(list(load_training_data(prepared, SIZE).val), 1, False, "clean", 0)
    batch = collate([items[i] for i in range(len(items))])  # the 3 snippets of scene v: one batch of ≤ 4
    tgt, srcs = normalize(batch.img_tgt), [normalize(x) for x in batch.imgs_src.unbind(1)]
    d, p = res.depth_net, res.pose_net
    with torch.no_grad():
        terms = snippet_loss(tgt, srcs, d(tgt), [d(s) for s in srcs], [p(tgt, s) for s in srcs],
                             [p(s, tgt) for s in srcs], batch.K, cfg.loss)
    for k in ("total", "photo", "geometry", "smooth"):
        assert figures[f"val_{k}"] == pytest.approx(float(getattr(terms, k)), rel=1e-6), k
    _, _, saved = load_checkpoint(res.checkpoint)
    assert saved.data == str(prepared) and saved.data_step == 1
    with pytest.raises(ValueError, match="trained on data=.*no ground truth.*name a synthetic scene"):
        evaluate_networks(res.depth_net, res.pose_net, saved, frames=3)
    assert evaluate_networks(res.depth_net, res.pose_net, saved, "corridor", frames=3).frames == 3


def test_config_refuses_ground_truth_options_with_data():
    with pytest.raises(ValueError, match="TrainConfig.rectify: 'gt' needs ground-truth poses"):
        TrainConfig(data="clip.mp4", rectify="gt")
    with pytest.raises(ValueError, match="TrainConfig.pose_source: 'gt'"):
        TrainConfig(data="clip.mp4", pose_source="gt")
    with pytest.raises(ValueError, match="TrainConfig.data: expected a path"):
        TrainConfig(data="")
    with pytest.raises(ValueError, match="data_step"):
        TrainConfig(data_step=0)


def test_cli_train_on_data(tmp_path, clips, capsys):
    from scdepth_mini import cli
    write_frames(tmp_path / "frames", clips[0].images)
    args = ["train", "--preset", "cpu-tiny", "--out", str(tmp_path / "run"), "--size", "64x96", "--steps", "1",
            "--data", str(tmp_path / "frames"), "--data-step", "2", "--fov", "75"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "no validation (only a prepared folder's val.txt gives one)" in out
    assert "4 in 1 moving run(s)" in out and "K from a 75° horizontal field of view" in out  # 7 frames, step 2
    _, _, cfg = load_checkpoint(tmp_path / "run" / "last.pt")
    assert cfg.data == str(tmp_path / "frames") and cfg.data_step == 2 and cfg.data_fov == 75
    assert cli.main(["eval", "--checkpoint", str(tmp_path / "run" / "last.pt"), "--frames", "3"]) == 2
    assert "name a synthetic scene" in capsys.readouterr().err
    viz = ["viz", "train", "--checkpoint", str(tmp_path / "run" / "last.pt"), "--rrd", str(tmp_path / "r.rrd")]
    assert cli.main(viz) == 2
    assert "no ground truth to draw" in capsys.readouterr().err and not (tmp_path / "r.rrd").exists()
    assert cli.main(args[:-2] + ["--fov", "0"]) == 2
    assert "data_fov" in capsys.readouterr().err



@pytest.mark.parametrize("chunk", [64, 3])
def test_cli_predict_writes_depth_maps(tmp_path, clips, capsys, monkeypatch, chunk):
    """The shipped corridor checkpoint on a folder of 96x144 frames (every 2nd): the .npy files
    are its prediction on the frames resized to 64x224 (predict_depths on load_image_folder's
    output), named by the original frame index, whether the 4 frames go through in one chunk
    or in chunks of 3 and 1; the PNGs are colour images of that size."""
    from scdepth_mini import cli
    from scdepth_mini.cli import core
    monkeypatch.setattr(core, "PREDICT_CHUNK", chunk)
    from scdepth_mini.data import images_to_tensor, load_image_folder
    from scdepth_mini.demo_model import shipped_checkpoint
    from scdepth_mini.inference import predict_depths
    write_frames(tmp_path / "frames", clips[0].images)
    ckpt = shipped_checkpoint("corridor", "full")
    assert cli.main(["predict", "--checkpoint", str(ckpt), "--data", str(tmp_path / "frames"), "--data-step", "2",
                     "--out", str(tmp_path / "out")]) == 0
    assert "4 frames of frames at 64x224" in capsys.readouterr().out
    depth_net, _, _ = load_checkpoint(ckpt)
    video = load_image_folder(tmp_path / "frames", step=2, resize=(64, 224))
    expected = predict_depths(depth_net, images_to_tensor(video.images))[:, 0].numpy()
    for k, i in enumerate((0, 2, 4, 6)):
        np.testing.assert_allclose(np.load(tmp_path / "out" / "depth" / f"{i:06d}.npy"), expected[k], rtol=1e-5)
        assert cv2.imread(str(tmp_path / "out" / "vis" / f"{i:06d}.png")).shape == (64, 224, 3)
    assert cli.main(["predict", "--checkpoint", str(ckpt), "--data", str(tmp_path / "none.mp4"),
                     "--out", str(tmp_path / "x")]) == 2
    assert "none.mp4 not found (expected a folder of frames or a video file)" in capsys.readouterr().err


@pytest.mark.parametrize("gt_batch", [64, 2])
def test_eval_on_your_frames_with_ground_truth(tmp_path, clips, capsys, monkeypatch, gt_batch):
    """scdepth-mini eval --data --gt: the shipped corridor model on 96x144 corridor frames
    with their rendered depth as NAME.npy; AbsRel equals depth_errors of predict_depths on the
    frames resized to 64x224 against that depth (paper protocol, KITTI crop and cap), whether
    the 7 maps are read in one batch or two at a time."""
    import json
    from scdepth_mini import cli, evaluate
    monkeypatch.setattr(evaluate, "GT_BATCH", gt_batch)
    from scdepth_mini.data import images_to_tensor, load_image_folder
    from scdepth_mini.demo_model import shipped_checkpoint
    from scdepth_mini.inference import predict_depths
    from scdepth_mini.metrics import depth_errors
    seq = clips[0]
    write_frames(tmp_path / "frames", seq.images)
    (tmp_path / "gt").mkdir()
    for i, d in enumerate(seq.depths):
        np.save(tmp_path / "gt" / f"{i:06d}.npy", d)
    ckpt = shipped_checkpoint("corridor", "full")
    args = ["eval", "--checkpoint", str(ckpt), "--data", str(tmp_path / "frames"), "--gt", str(tmp_path / "gt"),
            "--json", str(tmp_path / "ev.json")]
    assert cli.main(args) == 0
    assert f"7 frames (against {tmp_path / 'gt'})" in capsys.readouterr().out
    depth_net, _, _ = load_checkpoint(ckpt)
    frames = load_image_folder(tmp_path / "frames", resize=(64, 224)).images
    expected = depth_errors(torch.from_numpy(seq.depths)[:, None], predict_depths(depth_net, images_to_tensor(frames)),
                            "kitti", "paper")
    figures = json.loads((tmp_path / "ev.json").read_text())
    assert figures["abs_rel"] == pytest.approx(expected.abs_rel, rel=1e-9) and figures["frames"] == 7
    assert 0 <= figures["fitness"] <= 1 and figures["seed"] is None
    np.save(tmp_path / "gt" / "000005.npy", seq.depths[5][:-1])
    assert cli.main(args) == 2
    assert "000005.npy holds an array of shape (95, 144); expected (H, W) like the first, (96, 144)" in \
        capsys.readouterr().err
    (tmp_path / "gt" / "000003.npy").unlink()
    assert cli.main(args) == 2
    assert "gt: " in (err := capsys.readouterr().err) and "000003.npy missing" in err
    assert cli.main(args[:5]) == 2  # --data without --gt
    assert "give both" in capsys.readouterr().err
