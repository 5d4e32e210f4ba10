"""The bridge from the networks to the SLAM (pseudo_rgbd) and `scdepth-mini slam`."""
from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from scdepth_mini import cli
from scdepth_mini.data import render_sequence
from scdepth_mini.demo_model import shipped_checkpoint
from scdepth_mini.geometry import pose_vec_to_mat
from scdepth_mini.metrics.trajectory_io import read_trajectory
from scdepth_mini.pseudo_rgbd import MODEL_DEPTH_EDGE_RATIO, MODEL_LOCAL_BA, chain, network_video, run_scene, tracker_config, trajectory_metrics
from scdepth_mini.slam.tracking import TrackerConfig
from scdepth_mini.train import load_checkpoint


def test_chain_composes_relative_poses():
    vec = torch.tensor([[0.1, 0.0, 0.5, 0.0, 0.02, 0.0]] * 4, dtype=torch.float64)
    rel = np.concatenate([np.eye(4)[None], pose_vec_to_mat(vec).numpy()])
    T = chain(rel)
    assert np.allclose(T[0], np.eye(4))
    assert np.allclose(T[4], np.linalg.matrix_power(rel[1], 4))


def test_network_video_shapes_and_posenet_direction():
    depth_net, pose_net, cfg = load_checkpoint(shipped_checkpoint("corridor"))
    seq = render_sequence("corridor", 4, 64, 208, seed=5)
    net = network_video(depth_net, pose_net, seq.images, (cfg.height, cfg.width))
    assert net.depths.shape == (4, 64, 208) and (net.depths > 0).all()
    assert np.allclose(net.rel_poses[0], np.eye(4)) and np.allclose(net.T_w_c[2], net.rel_poses[1] @ net.rel_poses[2])
    # the camera drives forward (+z in its own frame): T_{i-1}_i moves the camera ahead
    assert (net.rel_poses[1:, 2, 3] > 0).all()
    # batching the pairs changes nothing (eval mode): one pair per call vs all three at once
    again = network_video(depth_net, pose_net, seq.images, (cfg.height, cfg.width), batch_size=1)
    assert np.allclose(again.rel_poses, net.rel_poses, atol=1e-6)


def test_trajectory_metrics_ignore_untracked_frames():
    gt = np.tile(np.eye(4), (5, 1, 1))
    gt[:, 0, 3] = np.arange(5.0)
    est = gt.copy()
    est[:, 0, 3] *= 2.0
    est[0] = np.nan
    m = trajectory_metrics(gt, est)
    assert m["tracked_fraction"] == 0.8 and m["path_m"] == pytest.approx(3.0)
    assert m["ate_sim3_m"] == pytest.approx(0.0, abs=1e-9) and m["ate_se3_m"] > 0.5


def test_run_scene_rejects_unknown_sources():
    with pytest.raises(ValueError, match="depth: expected one of"):
        run_scene("corridor", depth="lidar", frames=3)
    with pytest.raises(ValueError, match="init: expected one of"):
        run_scene("corridor", init="imu", frames=3)


@pytest.mark.parametrize("depth,init", [("gt", "motion"), ("model", "posenet"), ("none", "motion")])
def test_cli_slam_writes_a_run(tmp_path, depth, init):
    out = tmp_path / depth
    assert cli.main(["slam", "--scene", "corridor", "--depth", depth, "--init", init, "--frames", "12",
                     "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["depth"] == depth and metrics["frames"] == 12
    frames = json.loads((out / "frames.json").read_text())
    assert [f["frame"] for f in frames] == list(range(12))
    gt = read_trajectory(out / "gt_tum.txt", "tum")
    assert len(gt.T_w_c) == 12 and np.allclose(gt.T_w_c[0], np.eye(4), atol=1e-6)
    for name in ("trajectory.png", "tracking.png", "gt_kitti.txt"):
        assert (out / name).stat().st_size > 0
    if depth != "none":
        est = read_trajectory(out / "est_kitti.txt", "kitti")
        assert len(est.T_w_c) == 12 and metrics["tracked_fraction"] == 1.0
        assert np.load(out / "map_points.npy").shape[1] == 3


def test_cli_slam_depth_edge_ratio_is_recorded(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["slam", "--frames", "6", "--out", str(out)]) == 0  # GT depth: ORB-SLAM2's (no filter)
    assert json.loads((out / "metrics.json").read_text())["tracker"]["depth_edge_ratio"] is None
    assert cli.main(["slam", "--frames", "6", "--depth-edge-ratio", "1.2", "--out", str(out)]) == 0
    assert json.loads((out / "metrics.json").read_text())["tracker"]["depth_edge_ratio"] == 1.2
    for bad in ("1", "0.9", "inf", "x"):
        with pytest.raises(SystemExit):
            cli.main(["slam", "--depth-edge-ratio", bad, "--out", str(out)])
        assert "--depth-edge-ratio: expected 0 (off) or a number > 1" in capsys.readouterr().err


def test_cli_slam_local_ba_defaults_by_depth_source(tmp_path):
    out = tmp_path / "run"
    tracker = lambda: json.loads((out / "metrics.json").read_text())["tracker"]  # noqa: E731
    assert cli.main(["slam", "--frames", "4", "--out", str(out)]) == 0
    assert tracker()["local_ba"] is False  # GT depth: off unless asked
    assert cli.main(["slam", "--frames", "4", "--local-ba", "--out", str(out)]) == 0
    assert tracker()["local_ba"] is True
    assert cli.main(["slam", "--frames", "4", "--depth", "model", "--out", str(out)]) == 0
    assert tracker()["local_ba"] is True  # network depth: on unless turned off
    assert cli.main(["slam", "--frames", "4", "--depth", "model", "--no-local-ba", "--out", str(out)]) == 0
    assert tracker()["local_ba"] is False


def test_tracker_config_filters_depth_edges_and_runs_local_ba_for_network_depth_only():
    assert tracker_config("model").depth_edge_ratio == MODEL_DEPTH_EDGE_RATIO > 1
    assert tracker_config("model").local_ba is MODEL_LOCAL_BA is True
    assert tracker_config("gt") == tracker_config("none") == TrackerConfig()  # ORB-SLAM2's settings as they are
    assert tracker_config("model", depth_edge_ratio=None, local_ba=False) == TrackerConfig()
    with pytest.raises(ValueError, match="depth: expected one of"):
        tracker_config("lidar")


def test_cli_slam_bad_frames(capsys):
    assert cli.main(["slam", "--frames", "2", "--out", "/tmp/never"]) == 2
    assert "--frames: expected at least 3" in capsys.readouterr().err


@pytest.mark.parametrize("depth", ["model", "none"])
def test_cli_slam_on_your_frames_equals_the_rendered_run(tmp_path, depth, capsys):
    """`slam --data FOLDER` on a rendered video's frames written as PNG with its K in cam.txt
    tracks exactly as run_scene does on the video itself (the same images, K, networks and
    tracker), and writes the run without ground-truth files."""
    import cv2
    seq = render_sequence("corridor", 12, 128, 416, seed=1000)
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, img in enumerate(seq.images):
        cv2.imwrite(str(folder / f"{i:06d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    (folder / "cam.txt").write_text("\n".join(" ".join(f"{v:.17g}" for v in row) for row in seq.K))
    out = tmp_path / "run"
    assert cli.main(["slam", "--data", str(folder), "--depth", depth, "--init", "posenet", "--out", str(out)]) == 0
    assert "zero-shot" in capsys.readouterr().out  # no --checkpoint: the shipped corridor_full
    reference = run_scene("corridor", depth, "posenet", seq=seq, config=tracker_config(depth))
    est = read_trajectory(out / "est_tum.txt", "tum").T_w_c
    ok = np.isfinite(reference.result.T_w_c).all(axis=(1, 2))
    np.testing.assert_allclose(est, reference.result.T_w_c[ok], atol=1e-6)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["tracked_fraction"] == reference.metrics["tracked_fraction"] and "ate_se3_m" not in metrics
    assert not (out / "gt_tum.txt").exists() and (out / "trajectory.png").stat().st_size > 0
    assert cli.main(["slam", "--data", str(folder), "--depth", "gt", "--out", str(out)]) == 2
    assert "no ground-truth depth" in capsys.readouterr().err
