"""viz/views.py (the logic) and viz/widgets.py (the apps, driven by setting .value)."""
import numpy as np
import pytest

from scdepth_mini.data import render_sequence
from scdepth_mini.viz import views, widgets

PNG = b"\x89PNG"


@pytest.fixture(scope="module")
def seq():
    return render_sequence("corridor", 3, 32, 96, seed=0)


class TestWarpView:
    def test_gt_pose_beats_zero_pose_and_wrong_depth(self, seq):
        args = (seq.images[1], seq.images[0], seq.depths[1], seq.K)
        gt = widgets.gt_pose_vec(seq, 1, 0)
        good = views.warp_view(*args, gt)
        assert good.warped.shape == (32, 96, 3) and good.valid.shape == good.error_map.shape == (32, 96)
        assert good.loss < 0.5 * views.warp_view(*args, np.zeros(6)).loss
        assert good.loss < views.warp_view(*args, gt, depth_scale=1.5).loss
        assert np.all(good.error_map[good.valid == 0] == 0)
        np.testing.assert_allclose(good.T_src_tgt, np.linalg.inv(seq.T_w_c[0]) @ seq.T_w_c[1], atol=1e-5)

    def test_identity_warp_of_one_image_is_exact(self, seq):
        v = views.warp_view(seq.images[0], seq.images[0], seq.depths[0], seq.K, np.zeros(6))
        assert v.loss == pytest.approx(0.0, abs=1e-6) and v.valid.all()
        np.testing.assert_allclose(v.warped, seq.images[0] / 255, atol=1e-5)

    def test_errors_name_the_argument(self, seq):
        args = (seq.images[1], seq.images[0], seq.depths[1], seq.K)
        with pytest.raises(ValueError, match="pose_vec"):
            views.warp_view(*args, np.zeros(5))
        with pytest.raises(ValueError, match="depth_scale"):
            views.warp_view(*args, np.zeros(6), depth_scale=0)
        with pytest.raises(ValueError, match="img_src"):
            views.warp_view(seq.images[1], seq.images[0][:, :10], seq.depths[1], seq.K, np.zeros(6))
        with pytest.raises(ValueError, match="depth_tgt"):
            views.warp_view(seq.images[1], seq.images[0], -seq.depths[1], seq.K, np.zeros(6))
        with pytest.raises(ValueError, match="K"):
            views.warp_view(*args[:3], np.eye(2), np.zeros(6))


class TestMaskView:
    def test_static_camera_empties_the_auto_mask(self):
        moving = render_sequence("corridor", 3, 32, 96, seed=0)
        still = render_sequence("corridor", 3, 32, 96, seed=0, static_spans=[(1, 3)])
        m, s = views.mask_view(moving, 2), views.mask_view(still, 2)
        assert not m.static and s.static
        assert m.kept["auto_mask"] > 0.5 and s.kept["auto_mask"] < 0.05
        assert 0.9 < m.kept["self_mask"] <= 1 and m.auto_mask.shape == (32, 96)

    def test_self_mask_is_low_on_the_moving_car(self):
        seq = render_sequence("corridor", 3, 32, 96, seed=0, num_moving=1)
        m = views.mask_view(seq, 2)
        on_car, static = m.moving > 0, (m.moving == 0) & (m.valid > 0)
        assert on_car.any() and m.self_mask[on_car].mean() < m.self_mask[static].mean()

    def test_frame_errors(self, seq):
        with pytest.raises(ValueError, match="tgt"):
            views.mask_view(seq, 5)
        with pytest.raises(ValueError, match="src"):
            views.mask_view(seq, 1, 1)


class TestLossWeights:
    def test_wrong_depth_raises_geometry_and_weights_recombine(self, seq):
        exact, wrong = views.snippet_terms(seq, 1, 1.0), views.snippet_terms(seq, 1, 1.1)
        assert wrong["geometry"] > 5 * exact["geometry"]
        v = views.weigh_terms(wrong, 1.0, 0.2, 0.0)
        assert v.contributions["geometry"] == 0 and v.contributions["smooth"] == pytest.approx(0.2 * wrong["smooth"])
        assert v.total == pytest.approx(wrong["photo"] + 0.2 * wrong["smooth"])
        with pytest.raises(ValueError, match="w_smooth"):
            views.weigh_terms(wrong, 1.0, -1.0, 0.5)
        with pytest.raises(ValueError, match="tgt"):
            views.snippet_terms(seq, 0)


def test_warp_explorer_starts_at_gt_and_reacts(seq):
    app = widgets.warp_explorer(seq, tgt=1, src=0)
    gt = widgets.gt_pose_vec(seq, 1, 0)
    assert [app.controls[n].value for n in widgets.POSE_NAMES] == pytest.approx(gt.tolist(), abs=1e-6)
    assert bytes(app.image.value).startswith(PNG) and app.children[-1] is app.image
    start, png = app.result.loss, app.image.value
    app.controls["tz"].value = 0.0
    assert app.result.loss > start and app.image.value != png
    assert f"{app.result.loss:.4f}" in app.label.value
    app.controls["depth_scale"].value = 1.5
    assert app.result.T_src_tgt[2, 3] == pytest.approx(0.0, abs=1e-6)


def test_mask_explorer_static_span(seq):
    app = widgets.mask_explorer("corridor", num_frames=4)
    assert app.result[1].kept["auto_mask"] > 0.5 and "did not move" not in app.label.value
    app.controls["static_span"].value = 3  # frames 1..3 stand still: pair 2 <- 1 is static
    assert app.result[1].static and app.result[1].kept["auto_mask"] < 0.05
    assert "did not move" in app.label.value
    app.controls["num_moving"].value = 0
    assert app.result[1].moving.sum() == 0


def test_mask_explorer_object_speed():
    app = widgets.mask_explorer("corridor", num_frames=4)
    app.controls["static_span"].value = 3  # the camera stands still from frame 1 on
    seq_moving = app.result[0]
    app.controls["object_speed"].value = 0.0  # ... and now the car is parked too
    parked = app.result[0]
    assert parked.params["object_speed"] == 0.0 and seq_moving.params["object_speed"] == 1.0
    assert np.array_equal(parked.images[1], parked.images[2])  # nothing moves at all
    assert not np.array_equal(seq_moving.images[1], seq_moving.images[2])  # the car moved


def test_loss_weights_explorer(seq):
    app = widgets.loss_weights_explorer(seq)
    base = app.result
    app.controls["w_geometry"].value = 0.0
    assert app.result.total == pytest.approx(base.total - base.contributions["geometry"])
    app.controls["depth_scale"].value = 1.0
    assert app.result.terms["geometry"] < base.terms["geometry"]
    assert f"{app.result.total:.4f}" in app.label.value


def test_slam_scrubber(seq):
    stats = [dict(frame=i, state="OK", tracked=30 - i, inliers=20 - i, keyframe=i == 0) for i in range(3)]
    app = widgets.slam_scrubber(seq.images, stats, seq.T_w_c, seq.T_w_c)
    assert "keyframe" in app.label.value and "30 tracked" in app.label.value
    app.controls["frame"].value = 2
    assert app.result == 2 and app.label.value == "frame 2: OK, 28 tracked, 18 inliers"
    fig = widgets.slam_frame_figure(seq.images, stats, seq.T_w_c, None, 1)
    line = fig.axes[1].get_lines()[0]
    np.testing.assert_allclose(line.get_xdata(), seq.T_w_c[:2, 0, 3])  # up to frame 1
    with pytest.raises(ValueError, match="T_w_c_est"):
        widgets.slam_scrubber(seq.images, stats, seq.T_w_c[:2])


def test_figure_app_redraws_on_change_and_closes_pyplot_figures():
    import ipywidgets as W
    import matplotlib.pyplot as plt

    calls = []

    def draw(k=1.0, n=2):
        calls.append((k, n))
        fig, ax = plt.subplots()
        ax.plot(np.arange(n) * k)
        return fig

    app = widgets.figure_app(draw, k=W.FloatSlider(value=1.0, min=0, max=3), n=W.IntSlider(value=2, min=2, max=9))
    assert calls == [(1.0, 2)] and bytes(app.image.value).startswith(PNG)
    first = bytes(app.image.value)
    app.controls["n"].value = 7
    assert calls[-1] == (1.0, 7) and bytes(app.image.value) != first
    assert plt.get_fignums() == []  # drawn into the Image only: the inline backend has nothing left to show
    with pytest.raises(TypeError, match="k: expected an ipywidgets control"):
        widgets.figure_app(draw, k=1.0)
