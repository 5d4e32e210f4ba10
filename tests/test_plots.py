"""viz/plots.py additions for the book: error map, trajectory top view, tracking plot, ablation bars."""
import numpy as np
import pytest
from matplotlib.image import AxesImage

from scdepth_mini.viz import ablation_bars, error_map, tracked_keypoints, trajectory_top_view


def _poses(n, scale=1.0):
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3] = np.arange(n) * scale
    T[:, 2, 3] = np.arange(n) ** 2 * scale
    return T


def test_error_map_has_image_and_colour_bar():
    err = np.linspace(0, 2, 12).reshape(3, 4)
    fig = error_map(err, "photometric error", vmax=1.0)
    images = [a for ax in fig.axes for a in ax.get_images() if isinstance(a, AxesImage)]
    assert len(fig.axes) == 1 and len(images) == 1
    assert len(fig.axes[0].child_axes) == 1  # the colour bar, an inset beside the map
    assert images[0].get_clim() == (0.0, 1.0)
    np.testing.assert_allclose(images[0].get_array(), err)
    assert fig.axes[0].get_title() == "photometric error"


def test_trajectory_top_view_plots_x_against_z():
    gt, est = _poses(5), _poses(5, 1.1)
    fig = trajectory_top_view(gt, est)
    lines = fig.axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == ["GT", "estimate"]
    np.testing.assert_allclose(lines[1].get_xdata(), est[:, 0, 3])
    np.testing.assert_allclose(lines[1].get_ydata(), est[:, 2, 3])
    partial = trajectory_top_view(gt, est, upto=2).axes[0].get_lines()
    assert len(partial) == 4 and len(partial[0].get_xdata()) == 3  # each path + its current dot
    np.testing.assert_allclose(partial[3].get_xdata(), [est[2, 0, 3]])
    with pytest.raises(ValueError, match="gt"):
        trajectory_top_view()
    with pytest.raises(ValueError, match="est"):
        trajectory_top_view(gt, np.zeros((3, 3)))


def test_tracked_keypoints_marks_keyframes_and_lost_frames():
    frames = [dict(frame=i, tracked=100 - i, inliers=80 - i, keyframe=i in (0, 3), state="LOST" if i == 4 else "OK")
              for i in range(6)]
    ax = tracked_keypoints(frames).axes[0]
    tracked, inliers = ax.get_lines()
    np.testing.assert_array_equal(tracked.get_ydata(), [100, 99, 98, 97, 96, 95])
    np.testing.assert_array_equal(inliers.get_ydata(), [80, 79, 78, 77, 76, 75])
    keyframes = ax.collections[0]
    assert len(keyframes.get_segments()) == 2
    assert len(ax.patches) == 1  # the shaded LOST frame
    with pytest.raises(ValueError, match="frames"):
        tracked_keypoints([{"frame": 0}])


def test_ablation_bars_one_axes_per_metric():
    results = {"full": {"abs_rel": 0.15, "a1": 0.8}, "no L_G": {"abs_rel": 0.2, "a1": 0.7}}
    fig = ablation_bars(results)
    assert len(fig.axes) == 2
    heights = [p.get_height() for p in fig.axes[0].patches]
    assert heights == pytest.approx([0.15, 0.2])
    assert [t.get_text() for t in fig.axes[1].get_xticklabels()] == ["full", "no L_G"]
    with pytest.raises(ValueError, match="no L_G"):
        ablation_bars({"no L_G": {"abs_rel": 0.2}})
