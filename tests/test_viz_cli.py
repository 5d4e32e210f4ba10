"""cli/viz.py: `scdepth-mini viz scene | train | slam` write .rrd files whose contents we decode."""
import json
import os

import numpy as np
import pytest

os.environ.setdefault("CI", "1")  # rerun analytics off

from rrd_read import image, rows, views  # noqa: E402

from scdepth_mini.cli import SUBCOMMAND_MODULES, main  # noqa: E402
from scdepth_mini.cli.viz import read_slam_run, scaled_prediction  # noqa: E402
from scdepth_mini.data import render_sequence  # noqa: E402
from scdepth_mini.metrics.trajectory_io import write_trajectory  # noqa: E402
from scdepth_mini.viz.rerun_log import rrd_summary  # noqa: E402

ASSET = os.path.join(os.path.dirname(__file__), "..", "scdepth_mini", "assets", "room_full.pt")


def test_viz_is_registered():
    assert "viz" in SUBCOMMAND_MODULES


def test_viz_scene(tmp_path, capsys):
    out = tmp_path / "scene.rrd"
    assert main(["viz", "scene", "--scene", "room", "--frames", "3", "--size", "16x24", "--seed", "2",
                 "--points-stride", "2", "--rrd", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    seq = render_sequence("room", 3, 16, 24, seed=2)
    depth = image(out, "world/camera/image/depth_gt", "DepthImage", 2, np.float32)
    np.testing.assert_array_equal(depth, seq.depths[2])
    (_, K), = rows(out, "world/camera/image", "Pinhole:image_from_camera")
    np.testing.assert_allclose(np.array(K[0]).reshape(3, 3).T, seq.K, rtol=1e-6)
    pts = dict(rows(out, "world/points", "Points3D:positions", "frame"))
    assert sorted(pts) == [0, 1, 2] and len(pts[0]) == 8 * 12
    assert rrd_summary(out)["/masks/self_mask"]["rows"] == 2


def test_viz_train(tmp_path, capsys):
    out = tmp_path / "train.rrd"
    assert main(["viz", "train", "--checkpoint", ASSET, "--frames", "2", "--rrd", str(out)]) == 0
    assert "one median scale" in capsys.readouterr().out
    s = rrd_summary(out)
    assert s["/curves/loss/total"]["rows"] == 800 and s["/curves/loss/total"]["timelines"] == {"step"}
    assert s["/curves/val/abs_rel"]["rows"] == 8
    gt = image(out, "world/camera/image/depth_gt", "DepthImage", 1, np.float32)
    pred = image(out, "world/camera/image/depth_pred", "DepthImage", 1, np.float32)
    assert pred.shape == gt.shape == (128, 160)
    assert 0.5 < np.median(pred) / np.median(gt) < 2  # scaled to GT by one median ratio
    assert ("TimeSeries", "curves/loss") in views(out)


def test_scaled_prediction_uses_one_scale():
    gt = np.stack([np.full((2, 2), 2.0), np.full((2, 2), 4.0), np.full((2, 2), 6.0)])
    pred, s = scaled_prediction(gt / 3, gt)
    assert s == pytest.approx(3.0) and np.allclose(pred, gt)


def _write_run(folder, seq, map_points=True):
    folder.mkdir()
    write_trajectory(folder / "gt_tum.txt", seq.T_w_c, "tum")
    est = seq.T_w_c.copy()
    est[:, :3, 3] += 0.1
    write_trajectory(folder / "est_tum.txt", est, "tum")
    (folder / "metrics.json").write_text(json.dumps({"ate": 0.1, "frames": len(seq)}))
    frames = [dict(frame=i, state="OK", tracked=50 + i, inliers=40 + i, keyframe=i == 0, seconds=0.02)
              for i in range(len(seq))]
    (folder / "frames.json").write_text(json.dumps(frames))
    if map_points:
        np.save(folder / "map_points.npy", np.ones((7, 3)))
        (folder / "keyframes.json").write_text(json.dumps([0, 3]))
    return est


def test_viz_slam(tmp_path):
    seq = render_sequence("room", 4, 8, 8)
    est = _write_run(tmp_path / "run", seq)
    run = read_slam_run(tmp_path / "run")
    assert set(run) == {"T_w_c_est", "T_w_c_gt", "frames", "metrics", "map_points", "keyframes"}
    out = tmp_path / "slam.rrd"
    assert main(["viz", "slam", "--run", str(tmp_path / "run"), "--rrd", str(out)]) == 0
    (_, strip), = rows(out, "world/trajectory/est", "LineStrips3D:strips")
    np.testing.assert_allclose(np.array(strip[0]), est[:, :3, 3], atol=1e-5)
    (_, pts), = rows(out, "world/slam/map_points", "Points3D:positions")
    assert len(pts) == 7
    (_, labels), = rows(out, "world/slam/keyframes", "Points3D:labels")
    assert labels == ["KF 0", "KF 3"]
    inliers = rows(out, "slam/inliers", "Scalars:scalars", "frame")
    assert [v[0] for _, v in inliers] == [40, 41, 42, 43]
    (_, text), = rows(out, "slam/metrics", "TextDocument:text")
    assert "ate: 0.1" in text[0]
    assert ("TimeSeries", "slam") in views(out)


def test_viz_slam_aligned_and_minimal(tmp_path):
    seq = render_sequence("room", 4, 8, 8)
    _write_run(tmp_path / "run", seq, map_points=False)
    out = tmp_path / "slam.rrd"
    assert main(["viz", "slam", "--run", str(tmp_path / "run"), "--align", "se3", "--rrd", str(out)]) == 0
    (_, strip), = rows(out, "world/trajectory/est", "LineStrips3D:strips")
    np.testing.assert_allclose(np.array(strip[0]), seq.T_w_c[:, :3, 3], atol=1e-5)  # the offset is undone
    (_, labels), = rows(out, "world/slam/keyframes", "Points3D:labels")
    assert labels == ["KF 0"]  # from frames.json when keyframes.json is absent


def test_errors_exit_2(tmp_path, capsys):
    assert main(["viz", "slam", "--run", str(tmp_path), "--rrd", str(tmp_path / "x.rrd")]) == 2
    assert "not a slam output folder" in capsys.readouterr().err
    assert main(["viz", "scene", "--frames", "2"]) == 2
    assert "--rrd" in capsys.readouterr().err
    assert main(["viz", "train", "--checkpoint", str(tmp_path / "no.pt"), "--rrd", str(tmp_path / "x.rrd")]) == 2
    assert "no such file" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["viz", "scene", "--scene", "mars", "--rrd", "x.rrd"])
