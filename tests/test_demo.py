"""The foundation demo (scdepth_mini.demo), its command line (cli) and the plot helpers (viz.plots)."""
import json

import matplotlib.image as mpimg
import numpy as np
import pytest
import torch
from matplotlib.figure import Figure

from scdepth_mini import cli
from scdepth_mini.demo import DemoResult, format_table, run_foundation_demo
from scdepth_mini.viz import image_grid, save_figure, to_numpy_image, training_curves

SIZE = (64, 208)
LOSS_KEYS = {"total", "photo", "geometry", "smooth"}
CASES = {"gt_clean", "gt_official", "scaled_depth", "zero_pose", "gt_no_auto_mask"}
PIXEL_KEYS = {"l1_valid_static", "kept_valid", "kept_auto_mask", "kept_loss_mask", "kept_self_mask",
              "inconsistency_moving", "inconsistency_static"}


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> DemoResult:
    return run_foundation_demo(tmp_path_factory.mktemp("demo"), height=SIZE[0], width=SIZE[1])


class TestFoundationDemo:
    def test_writes_a_png_of_the_figure_size(self, demo):
        assert demo.figure_path.name == "demo_foundation.png"
        img = mpimg.imread(demo.figure_path)
        assert img.shape[:2] == (990, 1760)  # 16 × 9 inches at 110 dpi
        assert img[..., :3].std() > 0.05     # not a blank page

    def test_json_has_every_key(self, demo):
        metrics = json.loads(demo.metrics_path.read_text())
        assert metrics == json.loads(json.dumps(demo.metrics))
        assert set(metrics["losses"]) == CASES
        for terms in metrics["losses"].values():
            assert set(terms) == LOSS_KEYS and all(np.isfinite(v) for v in terms.values())
        for profile in ("clean", "official"):
            assert set(metrics["pixels"][profile]) == PIXEL_KEYS
        assert metrics["size"] == list(SIZE)

    def test_gt_warp_explains_the_static_world(self, demo):
        # measured 0.0085 (2.2/255) at 64×208 and 0.0047 at 128×416: rounding + bilinear
        # resampling + disocclusions; a wrong pose is ~10× larger
        assert demo.metrics["pixels"]["clean"]["l1_valid_static"] < 3 / 255

    def test_scaled_depth_raises_the_geometry_term(self, demo):
        losses = demo.metrics["losses"]
        assert losses["scaled_depth"]["geometry"] > 5 * losses["gt_clean"]["geometry"]

    def test_zero_pose_raises_the_photometric_term(self, demo):
        losses = demo.metrics["losses"]
        assert losses["zero_pose"]["photo"] > 2 * losses["gt_no_auto_mask"]["photo"]
        assert losses["zero_pose"]["photo"] > losses["gt_clean"]["photo"]

    def test_self_mask_discounts_the_moving_object(self, demo):
        assert demo.metrics["moving_fraction_target"] > 0.005  # the oncoming car is in view
        px = demo.metrics["pixels"]["clean"]
        assert px["inconsistency_moving"] > 5 * px["inconsistency_static"]

    def test_table_names_every_case(self, demo):
        table = format_table(demo.metrics)
        assert all(case in table for case in CASES)

    def test_rejects_a_bad_profile(self, tmp_path):
        with pytest.raises(ValueError, match="profile"):
            run_foundation_demo(tmp_path, height=SIZE[0], width=SIZE[1], profile="paper")


class TestCli:
    def test_demo_returns_zero_and_writes_outputs(self, tmp_path, capsys):
        assert cli.main(["demo", "--out", str(tmp_path), "--size", "64x208", "--skip-model"]) == 0
        assert (tmp_path / "demo_foundation.png").is_file() and (tmp_path / "demo_metrics.json").is_file()
        assert "gt_clean" in capsys.readouterr().out

    @pytest.mark.parametrize("argv, option", [
        (["demo", "--size", "12"], "--size"),
        (["demo", "--size", "64x"], "--size"),
        (["demo", "--seed", "-3"], "--seed"),
        (["demo", "--scene", "kitti"], "--scene"),
        (["demo", "--profile", "paper"], "--profile"),
    ])
    def test_bad_values_exit_2_naming_the_option(self, argv, option, capsys):
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert f"argument {option}" in err
        if option == "--size":
            assert "expected HxW like 128x416" in err

    def test_parse_size(self):
        assert cli.parse_size("128x416") == (128, 416)
        assert cli.parse_size("64X208") == (64, 208)


class TestToNumpyImage:
    @pytest.mark.parametrize("shape, expect", [
        ((3, 4, 5), (4, 5, 3)), ((4, 5, 3), (4, 5, 3)), ((1, 4, 5), (4, 5)), ((4, 5), (4, 5)),
        ((1, 3, 4, 5), (4, 5, 3)), ((4, 5, 1), (4, 5)),
    ])
    @pytest.mark.parametrize("as_tensor", [True, False])
    def test_layouts(self, shape, expect, as_tensor):
        x = torch.rand(shape) if as_tensor else np.random.default_rng(0).random(shape)
        out = to_numpy_image(x)
        assert isinstance(out, np.ndarray) and out.shape == expect and out.dtype == np.float32

    def test_channel_first_values_move(self):
        x = torch.arange(3 * 2 * 2, dtype=torch.float32).reshape(3, 2, 2)
        assert np.array_equal(to_numpy_image(x)[..., 1], x[1].numpy())

    def test_keeps_uint8_and_detaches(self):
        assert to_numpy_image(np.zeros((2, 2, 3), np.uint8)).dtype == np.uint8
        assert to_numpy_image(torch.rand(3, 2, 2, requires_grad=True)).shape == (2, 2, 3)

    def test_bad_shape_names_x(self):
        with pytest.raises(ValueError, match=r"x: expected .*got \(2, 4, 5\)"):
            to_numpy_image(np.zeros((2, 4, 5)))


class TestImageGrid:
    def panels(self):
        img, depth = torch.rand(3, 8, 12), torch.rand(1, 8, 12) * 10 + 1
        return [("rgb", img, "rgb"), ("depth", depth, "depth"), ("mask", (depth > 5).float(), "mask"),
                ("error", img.abs(), "error", {"vmax": 0.5}), None]

    def test_one_axes_per_panel(self):
        fig = image_grid(self.panels(), ncols=2)
        assert isinstance(fig, Figure)
        assert len(fig.axes) == 4  # the None slot stays empty; colour bars are insets
        assert [ax.get_title() for ax in fig.axes] == ["rgb", "depth", "mask", "error"]
        assert sum(len(ax.child_axes) for ax in fig.axes) == 3  # depth, mask and error bars

    def test_figsize_from_panel_size(self):
        fig = image_grid(self.panels(), ncols=2, panel_size=(3, 2))
        assert tuple(fig.get_size_inches()) == (6, 6)

    def test_mask_colour_limits(self):
        fig = image_grid([("m", torch.zeros(8, 8), "mask")])
        assert fig.axes[0].images[0].get_clim() == (0.0, 1.0)

    def test_bad_kind_names_the_argument(self):
        with pytest.raises(ValueError, match=r"kind: expected one of .*'heat'"):
            image_grid([("x", torch.zeros(4, 4), "heat")])

    def test_bad_ncols(self):
        with pytest.raises(ValueError, match="ncols"):
            image_grid(self.panels(), ncols=0)

    def test_save_figure_creates_folders(self, tmp_path):
        path = save_figure(image_grid(self.panels()[:1], figsize=(2, 1), dpi=50), tmp_path / "a" / "b" / "f.png")
        assert mpimg.imread(path).shape[:2] == (50, 100)


class TestTrainingCurves:
    def test_two_axes_with_the_running_mean(self):
        history = [{"total": float(i), "photo": 1.0, "geometry": 0.5, "smooth": 0.1} for i in range(10)]
        fig = training_curves(history, [(5, {"abs_rel": 0.3, "a1": 0.6}), (10, {"abs_rel": 0.2, "a1": 0.7})], smooth=4)
        loss_ax, val_ax = fig.axes
        total = loss_ax.lines[0].get_ydata()
        assert len(total) == 7 and total[0] == pytest.approx(1.5)  # mean of 0, 1, 2, 3
        assert list(val_ax.lines[0].get_ydata()) == [0.3, 0.2]

    def test_empty_history_is_a_clear_error(self):
        with pytest.raises(ValueError, match="history: expected at least one step"):
            training_curves([])
