"""viz/rerun_log.py and viz/rerun_runs.py: recordings written to .rrd and read back."""
import os

import numpy as np
import pytest
import torch

os.environ.setdefault("CI", "1")  # rerun analytics off

from rrd_read import image, rows, views  # noqa: E402

from scdepth_mini.data import render_sequence  # noqa: E402
from scdepth_mini.viz import rerun_log as rl  # noqa: E402

H, W, N = 24, 64, 3


@pytest.fixture(scope="module")
def seq():
    return render_sequence("corridor", N, H, W, seed=0)


@pytest.fixture(scope="module")
def scene_rrd(seq, tmp_path_factory):
    path = tmp_path_factory.mktemp("rrd") / "scene.rrd"
    rec = rl.new_recording("test_scene", path=path, blueprint=rl.default_blueprint(pred=True))
    frames = rl.log_sequence(rec, seq, pred_depths=torch.from_numpy(seq.depths[:, None] * 2), points_stride=4)
    rl.close(rec)
    return path, frames


def test_sequence_entities_timelines_and_counts(scene_rrd):
    path, frames = scene_rrd
    assert frames == [0, 1, 2]
    s = rl.rrd_summary(path)
    for entity in ("world/camera", "world/camera/image/rgb", "world/camera/image/depth_gt",
                   "world/camera/image/depth_pred", "world/camera/image/moving", "world/points"):
        assert s["/" + entity]["timelines"] == {"frame"}, entity
        assert s["/" + entity]["rows"] >= N, entity
    for m in rl.MASK_NAMES:  # the pair (i <- i-1) from the second frame on
        assert s[f"/masks/{m}"]["rows"] == N - 1
    assert s["/world/camera/image"]["static"] and s["/world/trajectory/gt"]["static"]
    assert "ViewCoordinates:xyz" in s["/world"]["components"]


def test_decoded_depth_pixel_image_and_pinhole(scene_rrd, seq):
    path, _ = scene_rrd
    depth = image(path, "world/camera/image/depth_gt", "DepthImage", 1, np.float32)
    assert depth.shape == (H, W) and depth[5, 7] == seq.depths[1, 5, 7]
    pred = image(path, "world/camera/image/depth_pred", "DepthImage", 2, np.float32)
    np.testing.assert_allclose(pred, 2 * seq.depths[2], rtol=1e-6)
    rgb = image(path, "world/camera/image/rgb", "Image", 2, np.uint8)
    np.testing.assert_array_equal(rgb, seq.images[2])
    np.testing.assert_array_equal(image(path, "world/camera/image/moving", "SegmentationImage", 0, np.uint8),
                                  seq.motion_masks[0].astype(np.uint8))
    (_, K), = rows(path, "world/camera/image", "Pinhole:image_from_camera")
    np.testing.assert_allclose(np.array(K[0]).reshape(3, 3).T, seq.K, rtol=1e-6)  # column-major
    (_, res), = rows(path, "world/camera/image", "Pinhole:resolution")
    assert res[0] == [W, H]
    (_, xyz), = rows(path, "world/camera/image", "Pinhole:camera_xyz")
    assert xyz[0] == [3, 2, 5]  # Right, Down, Forward


def test_camera_pose_and_points_in_world(scene_rrd, seq):
    path, _ = scene_rrd
    t = dict(rows(path, "world/camera", "Transform3D:translation", "frame"))
    np.testing.assert_allclose(t[2][0], seq.T_w_c[2, :3, 3], atol=1e-5)
    pts = dict(rows(path, "world/points", "Points3D:positions", "frame"))[1]
    assert len(pts) == (H // 4) * (W // 4)
    # pixel (0, 0) of frame 1: depth · K⁻¹ [0, 0, 1] moved by T_w_c
    d, K, T = seq.depths[1, 0, 0], seq.K, seq.T_w_c[1]
    x_c = d * np.linalg.inv(K) @ np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(pts[0], T[:3, :3] @ x_c + T[:3, 3], rtol=1e-4, atol=1e-4)


def test_masks_decode_to_the_pair_masks(scene_rrd, seq):
    from scdepth_mini.viz.views import mask_view
    path, _ = scene_rrd
    m = mask_view(seq, 2, 1)
    auto = image(path, "masks/auto_mask", "Image", 2, np.uint8)
    np.testing.assert_array_equal(auto, (m.auto_mask * 255 + 0.5).astype(np.uint8))
    err = image(path, "masks/photo_error", "Image", 2, np.float32)
    np.testing.assert_allclose(err, m.error_map, rtol=1e-6)


def test_blueprint_is_stored(scene_rrd):
    found = views(scene_rrd[0])
    assert ("3D", "world") in found
    assert sum(1 for c, o in found if c == "2D" and o == "world/camera/image") == 3  # image, GT, predicted
    assert {o for c, o in found if c == "2D"} >= {f"masks/{m}" for m in rl.MASK_NAMES}


def test_backproject_exact():
    depth = np.full((4, 6), 2.0, np.float32)
    K = np.array([[10.0, 0, 3], [0, 10.0, 2], [0, 0, 1]])
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    img = np.zeros((4, 6, 3), np.uint8)
    img[2, 4] = (10, 20, 30)
    pts, colors = rl.backproject(depth, K, T, img, stride=2)
    assert pts.shape == (6, 3) and colors.shape == (6, 3)
    np.testing.assert_allclose(pts[5], [2 * (4 - 3) / 10 + 1, 2 * (2 - 2) / 10 + 2, 2 + 3], atol=1e-6)
    np.testing.assert_array_equal(colors[5], [10, 20, 30])
    with pytest.raises(ValueError, match="stride"):
        rl.backproject(depth, K, stride=0)


def test_training_curves_from_a_checkpoint(tmp_path):
    state = torch.load(rl.__file__.replace("viz/rerun_log.py", "assets/corridor_full.pt"), weights_only=False)
    path = tmp_path / "train.rrd"
    rec = rl.new_recording("test_train", path=path)
    written = rl.log_training(rec, state)
    rl.close(rec)
    assert "curves/loss/photo" in written and "curves/val/abs_rel" in written
    photo = rows(path, "curves/loss/photo", "Scalars:scalars", "step")
    assert [s for s, _ in photo] == list(range(1, len(state["history"]) + 1))
    assert photo[9][1] == [pytest.approx(state["history"][9]["photo"])]
    val = rows(path, "curves/val/a1", "Scalars:scalars", "step")
    assert [(s, v[0]) for s, v in val] == [(s, pytest.approx(m["a1"])) for s, m in state["validation"]]


def test_training_input_forms():
    rec = rl.new_recording("t")
    history = [{"total": 1.0, "photo": 0.9}, {"total": 0.8, "photo": 0.7}]
    assert rl.log_training(rec, history) == ["curves/loss/total", "curves/loss/photo"]
    from types import SimpleNamespace
    result = SimpleNamespace(history=history, validation=[(2, {"abs_rel": 0.2})])
    assert rl.log_training(rec, result)[-1] == "curves/val/abs_rel"
    json_form = {"history": history, "validation": [[2, {"a1": 0.5}]]}  # history.json's lists
    assert rl.log_training(rec, json_form)[-1] == "curves/val/a1"
    with pytest.raises(ValueError, match="history"):
        rl.log_training(rec, "nope")
    with pytest.raises(ValueError, match="history"):
        rl.log_training(rec, [])


def test_trajectories_and_alignment(tmp_path, seq):
    path = tmp_path / "traj.rrd"
    rec = rl.new_recording("t", path=path)
    est = seq.T_w_c.copy()
    est[:, :3, 3] = est[:, :3, 3] * 0.5 + 1.0  # a scaled, shifted copy: sim3 undoes it
    drawn = rl.log_trajectories(rec, seq.T_w_c, est, name="mono", align="sim3")
    rl.close(rec)
    np.testing.assert_allclose(drawn[:, :3, 3], seq.T_w_c[:, :3, 3], atol=1e-6)
    (_, strip), = rows(path, "world/trajectory/mono", "LineStrips3D:strips")
    np.testing.assert_allclose(np.array(strip[0]), seq.T_w_c[:, :3, 3], atol=1e-4)
    with pytest.raises(ValueError, match="name"):
        rl.log_trajectories(rec, est=est, name="a/b")
    with pytest.raises(ValueError, match="gt"):
        rl.log_trajectories(rec, est=est, align="se3")
    with pytest.raises(ValueError, match="est"):
        rl.log_trajectories(rec, est=np.zeros((3, 2, 2)))


def _slam_run(seq):
    frames = [dict(frame=i, state=s, tracked=100 - 10 * i, inliers=80 - 10 * i, keyframe=i == 0, seconds=0.01)
              for i, s in enumerate(["OK", "OK", "LOST"])]
    return {"T_w_c_est": seq.T_w_c, "T_w_c_gt": seq.T_w_c, "frames": frames,
            "map_points": np.arange(12, dtype=float).reshape(4, 3), "keyframes": [0, 2], "metrics": {"ate": 0.01}}


def test_slam_run(tmp_path, seq):
    path = tmp_path / "slam.rrd"
    rec = rl.new_recording("t", path=path)
    rl.log_slam(rec, _slam_run(seq))
    rl.close(rec)
    (_, pts), = rows(path, "world/slam/map_points", "Points3D:positions")
    np.testing.assert_allclose(pts, np.arange(12).reshape(4, 3))
    (_, labels), = rows(path, "world/slam/keyframes", "Points3D:labels")
    assert labels == ["KF 0", "KF 2"]
    tracked = rows(path, "slam/tracked", "Scalars:scalars", "frame")
    assert [(t, v[0]) for t, v in tracked] == [(0, 100.0), (1, 90.0), (2, 80.0)]
    log = [v[0] for _, v in rows(path, "slam/log", "TextLog:text", "frame")]
    assert log == ["frame 0: state OK, keyframe", "frame 2: state LOST"]
    cam = dict(rows(path, "world/slam/camera", "Transform3D:translation", "frame"))
    np.testing.assert_allclose(cam[2][0], seq.T_w_c[2, :3, 3], atol=1e-5)
    with pytest.raises(ValueError, match="T_w_c_est"):
        rl.log_slam(rec, {"frames": []})
    with pytest.raises(ValueError, match="keyframes"):
        rl.log_slam(rec, {**_slam_run(seq), "keyframes": [5]})


def test_mesh(tmp_path):
    path = tmp_path / "mesh.rrd"
    rec = rl.new_recording("t", path=path)
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    f = np.array([[0, 1, 2], [1, 3, 2]])
    rl.log_mesh(rec, v, f, np.full((4, 3), 0.5))
    rl.close(rec)
    (_, normals), = rows(path, "world/mesh", "Mesh3D:vertex_normals")
    np.testing.assert_allclose(normals, [[0, 0, 1]] * 4)
    (_, tris), = rows(path, "world/mesh", "Mesh3D:triangle_indices")
    assert tris == f.tolist()
    (_, colors), = rows(path, "world/mesh", "Mesh3D:vertex_colors")
    assert len(colors) == 4 and colors[0] == 0x808080FF  # packed RGBA, 0.5 -> 128
    with pytest.raises(ValueError, match="faces"):
        rl.log_mesh(rec, v, np.array([[0, 1, 4]]))
    with pytest.raises(ValueError, match="colors"):
        rl.log_mesh(rec, v, f, np.zeros((3, 3)))


def test_new_recording_arguments(tmp_path):
    with pytest.raises(ValueError, match="path"):
        rl.new_recording("t", path=tmp_path / "x.txt")
    with pytest.raises(ValueError, match="serve"):
        rl.new_recording("t", spawn=True, serve=True)
    with pytest.raises(ValueError, match="every"):
        rl.log_sequence(rl.new_recording("t"), render_sequence("room", 2, 8, 8), every=0)


def test_notebook_asset_defaults_to_serve_local(monkeypatch):
    monkeypatch.delenv("RERUN_NOTEBOOK_ASSET", raising=False)
    assert rl.notebook_asset() == "serve-local" == os.environ["RERUN_NOTEBOOK_ASSET"]
    monkeypatch.setenv("RERUN_NOTEBOOK_ASSET", "http://127.0.0.1:1/widget.js")
    assert rl.notebook_asset() == "http://127.0.0.1:1/widget.js"  # an explicit choice wins


def test_notebook_viewer_streams_without_embedding(tmp_path, seq, monkeypatch):
    import sys
    if "rerun_notebook" not in sys.modules:  # skip the local asset server (~15 s of gzip) in tests
        monkeypatch.setenv("RERUN_NOTEBOOK_ASSET", "http://127.0.0.1:1/widget.js")
    rec = rl.new_recording("t_nb")  # no sink: buffered until the viewer takes it
    rl.log_trajectories(rec, seq.T_w_c)
    viewer = rl.notebook_viewer(rec, width=400, height=300)
    rl.close(rec)
    widget = viewer._viewer
    assert isinstance(widget._esm, str) and len(widget._esm) < 200  # a URL, not the inline ~23 MB
    sent = [b for msg, bufs in widget._event_queue if msg == {"type": "rrd"} for b in bufs]
    assert sum(len(b) for b in sent) > 100  # the buffered data went to the viewer
    path = tmp_path / "a.rrd"
    rec2 = rl.new_recording("t_file", path=path)
    rl.close(rec2)
    from_file = rl.notebook_viewer(path)
    assert from_file._viewer._event_queue[-1][1][0] == path.read_bytes()
    with pytest.raises(ValueError, match="rec"):
        rl.notebook_viewer(tmp_path / "missing.rrd")
