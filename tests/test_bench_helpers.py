"""The measuring helpers of benchmarks/ that compute a figure themselves (not the runs)."""
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import heldout  # noqa: E402
import long_supervised_bound as bound  # noqa: E402


def test_scale_invariant_loss_ignores_a_global_scale_as_eigen_defines_it():
    gt = torch.rand(2, 1, 8, 8) * 50 + 1
    assert float(bound.scale_invariant_loss(gt, gt)) == pytest.approx(0.0, abs=1e-7)
    # a constant log offset c: mean(d²) − λ mean(d)² = (1 − λ) c²
    c = math.log(3.0)
    assert float(bound.scale_invariant_loss(3.0 * gt, gt)) == pytest.approx((1 - bound.LAMBDA) * c * c, rel=1e-5)
    far = gt.clone()
    far[0, 0, 0, 0] = 90.0  # beyond the 80 m cap: not counted
    pred = far.clone()
    pred[0, 0, 0, 0] = 1.0
    assert float(bound.scale_invariant_loss(pred, far)) == pytest.approx(0.0, abs=1e-7)


def test_mover_share_puts_each_error_where_it_is():
    gt = np.full((2, 10, 10), 10.0)
    motion = np.zeros_like(gt, dtype=bool)
    motion[:, :2, :2] = True  # 4 of 100 pixels per frame, too few to move the median
    pred = gt.copy()
    pred[motion] = 20.0
    assert heldout.mover_share(pred, gt, motion) == pytest.approx(1.0)
    pred = gt.copy()
    pred[:, 5:7, 5:7] = 20.0  # the same error on static pixels
    assert heldout.mover_share(pred, gt, motion) == pytest.approx(0.0)
    pred[motion] = 20.0
    assert heldout.mover_share(pred, gt, motion) == pytest.approx(0.5)


def test_ablation_log_round_trip_and_settings_guard(tmp_path):
    import long_ablation as abl
    header = "long_ablation settings: steps=800 size=64x224 eval_videos=3"
    r = {"abs_rel": 0.1409, "a1": 0.8373, "scale_std": 0.067, "fitness": 0.58, "minutes": 5.5}
    line = "  full, NCC seed 1: " + "  ".join(f"{k} {v:.4f}" for k, v in r.items())  # as run() prints it
    log = tmp_path / "a.log"
    log.write_text(f"{header}\n{line}\nfull               AbsRel 0.1 ±0.0  δ1 0.8\n", encoding="utf-8")
    assert abl.read_log(log, header) == {("full, NCC", 1): r}
    with pytest.raises(SystemExit, match="steps=400"):
        abl.read_log(log, header.replace("800", "400"))
    fig = abl.summary({"full": [r, r], "full, NCC": [r]}, 2, "t", header)
    assert fig["full abs_rel"] == 0.1409 and "full, NCC abs_rel" not in fig  # only variants with every seed
    assert fig["_meta"]["details"] == {"settings": header, "runs": {"full": [r, r], "full, NCC": [r]}}


def test_bound_partial_rerun_keeps_other_rows_of_the_same_budget(tmp_path, monkeypatch):
    """--kinds/--train-sequences re-run some rows: the last record's other rows stay when its
    steps and videos are the same, and are dropped when they are not."""
    import figures
    monkeypatch.setattr(figures, "BENCH_DIR", tmp_path)
    value = {"supervised": 0.1, "gt poses": 0.2, "posenet": 0.3}
    monkeypatch.setattr(bound, "KINDS", {k: (lambda k: lambda steps, n: (value[k] * n, None, 1.0))(k) for k in value})
    monkeypatch.setattr(bound, "score", lambda net, cfg, videos: {"abs_rel": net})
    monkeypatch.setattr(bound, "seed1000_surfaces", lambda net, cfg: [{"surface": "road", "abs_rel": net}])
    read = lambda: json.loads((tmp_path / "supervised_bound.json").read_text())
    bound.main(["--kinds", "supervised", "posenet", "--train-sequences", "1"])
    value["posenet"] = 0.4
    bound.main(["--kinds", "posenet", "--train-sequences", "1", "10"])
    rows = {k: v for k, v in read().items() if k.endswith("abs_rel")}
    assert rows == {"supervised 1 layouts abs_rel": 0.1, "posenet 1 layouts abs_rel": 0.4, "posenet 10 layouts abs_rel": 4.0}
    surfaces = {k: v[0]["abs_rel"] for k, v in read()["_meta"]["details"].items()}  # kept and replaced alike
    assert surfaces == {"supervised 1 layouts seed1000_surfaces": 0.1, "posenet 1 layouts seed1000_surfaces": 0.4,
                        "posenet 10 layouts seed1000_surfaces": 4.0}
    bound.main(["--steps", "10", "--kinds", "gt poses", "--train-sequences", "1"])
    assert {k for k in read() if k.endswith("abs_rel")} == {"gt poses 1 layouts abs_rel"}
    assert list(read()["_meta"]["details"]) == ["gt poses 1 layouts seed1000_surfaces"]
    assert read()["_meta"]["title"].endswith("10 steps at 96x320, means over 3 held-out videos")


RECIPE_FLOATING, RECIPE_CONTACT = 0.05, 2.0  # the benchmark recipe's floating-mask margin, ground-contact weight (ch. 9)


def test_recipe_config_maps_every_recipe_key_and_the_command_line_defaults_give_the_recipe(monkeypatch):
    import long_corridor
    cfg = long_corridor.recipe_config(size=(64, 224), pose_cycle=0.0, auto_mask=True, pyramid=False, num_scales=2,
                                      seed=3, pose_source="gt")
    assert (cfg.height, cfg.width, cfg.seed, cfg.pose_source) == (64, 224, 3, "gt")
    assert (cfg.loss.w_pose_cycle, cfg.loss.use_auto_mask, cfg.loss.pyramid, cfg.loss.num_scales) == (0.0, True, False, 2)
    assert long_corridor.recipe_config() == long_corridor.recipe_config(**long_corridor.RECIPE)
    seen = {}
    monkeypatch.setattr(long_corridor, "corridor_run", lambda **o: seen.update(o) or ({}, {}))
    monkeypatch.setattr(long_corridor, "write_figures", lambda *a: None)
    long_corridor.main([])
    assert long_corridor.recipe_config(**seen) == long_corridor.recipe_config()
    long_corridor.main(["--pose-lr", "0", "--no-pyramid", "--size", "64x224", "--pose-refine", "3"])
    assert seen["pose_lr"] is None and seen["pyramid"] is False and seen["size"] == (64, 224)
    assert long_corridor.recipe_config(**seen).pose_refine == 3
    line = long_corridor.setting(long_corridor.recipe_config(**seen))
    assert "64x224" in line and "poses refined (3 Gauss-Newton steps at pixel stride 2 from step 300)" in line
    long_corridor.main(["--pose-refine-stride", "1"])
    assert long_corridor.recipe_config(**seen).pose_refine_stride == 1
    assert "poses refined (1 Gauss-Newton step from step 300)" in long_corridor.setting(
        long_corridor.recipe_config(**seen))
    long_corridor.main(["--pose-refine", "0"])
    assert "poses refined" not in long_corridor.setting(long_corridor.recipe_config(**seen))
    assert long_corridor.recipe_config(**seen).stack_frames is True
    assert "frames stacked" in long_corridor.setting(long_corridor.recipe_config(**seen))
    long_corridor.main(["--no-stack-frames"])
    assert long_corridor.recipe_config(**seen).stack_frames is False
    assert "frames stacked" not in long_corridor.setting(long_corridor.recipe_config(**seen))
    assert long_corridor.recipe_config(**seen).pose_passes == 2
    long_corridor.main(["--pose-passes", "1"])
    assert long_corridor.recipe_config(**seen).pose_passes == 1
    assert "one PoseNet pass per pair" in long_corridor.setting(long_corridor.recipe_config(**seen))
    long_corridor.main([])
    cfg = long_corridor.recipe_config(**seen)
    assert (cfg.loss.floating_margin, cfg.floating_start, cfg.loss.w_contact) == (RECIPE_FLOATING, 500, RECIPE_CONTACT)
    assert (f"floating pixels dropped and pulled onto the ground (margin {RECIPE_FLOATING}, weight {RECIPE_CONTACT}, "
            "from step 500)") in long_corridor.setting(cfg)
    long_corridor.main(["--contact", "0"])
    assert long_corridor.recipe_config(**seen).loss.w_contact == 0.0
    assert f"floating pixels dropped (margin {RECIPE_FLOATING} from step 500)" in long_corridor.setting(
        long_corridor.recipe_config(**seen))
    long_corridor.main(["--floating-mask", "0"])  # the ground-contact term goes with it
    assert long_corridor.recipe_config(**seen).loss.floating_margin is None
    assert long_corridor.recipe_config(**seen).loss.w_contact == 0.0
    assert "floating" not in long_corridor.setting(long_corridor.recipe_config(**seen))
    long_corridor.main(["--floating-mask", "0.3", "--floating-start", "0", "--contact", "0"])
    assert "floating pixels dropped (margin 0.3 from step 0)" in long_corridor.setting(long_corridor.recipe_config(**seen))
    long_corridor.main([])
    cfg = long_corridor.recipe_config(**seen)
    assert (cfg.late_ssim_start, cfg.late_ssim_weight) == (1700, 0.5)
    assert "SSIM weight 0.5 from step 1700" in long_corridor.setting(cfg)
    long_corridor.main(["--late-ssim-start", "-1"])
    assert long_corridor.recipe_config(**seen).late_ssim_start is None
    assert "SSIM weight" not in long_corridor.setting(long_corridor.recipe_config(**seen))
    long_corridor.main(["--late-ssim-weight", "0"])
    assert long_corridor.recipe_config(**seen).late_ssim_weight == 0.0


def test_bound_runs_train_the_benchmark_recipe_and_return_its_averaged_networks():
    """Both training kinds of the bounds run on the benchmark's recipe (recipe_config) with the
    changes given, and deliver the weight average in eval mode."""
    import long_corridor
    small = dict(size=(64, 96), train_frames=6, val_frames=3)
    net, cfg, minutes = bound.train_supervised(3, 1, **small)
    assert (cfg.height, cfg.width, cfg.steps, cfg.ema) == (64, 96, 3, long_corridor.RECIPE["ema"])
    assert cfg.half_res_decoder and cfg.loss.pyramid and not cfg.loss.use_auto_mask  # the recipe's settings
    assert not net.training and not any(p.requires_grad for p in net.parameters())  # the average's copy
    from scdepth_mini.train import build_networks
    fresh, _ = build_networks(cfg, torch.device("cpu"))
    assert any(not torch.equal(a, b) for a, b in zip(net.state_dict().values(), fresh.state_dict().values()))
    with torch.no_grad():
        depth = net(torch.zeros(1, 3, 64, 96))
    depth = depth if isinstance(depth, torch.Tensor) else depth[0]
    assert depth.shape == (1, 1, 64, 96) and bool((depth > 0).all()) and minutes > 0
    net, cfg, _ = bound.train_self_supervised(2, 1, pose_source="gt", **small)
    assert cfg.pose_source == "gt" and not net.training


def test_error_split_parts_add_up_to_depth_errors_abs_rel_and_sit_where_the_error_is():
    from scdepth_mini.metrics import depth_errors
    from scdepth_mini.metrics.depth import valid_mask
    gt = np.full((2, 64, 224), 7.0, dtype=np.float32)
    gt[:, :, 150:] = 30.0  # a static 20-40 m region (a third of the columns)
    motion = np.zeros(gt.shape, dtype=bool)
    motion[:, 40:46, 60:70] = True  # inside the Garg crop, too few pixels to move the median
    pred = gt.copy()
    pred[motion] *= 2.0  # the mover twice too far: |rel| 1, log ratio ln 2
    pred[:, :, 150:] *= 1.1  # the far region 10 % too far
    split = heldout.error_split(torch.from_numpy(pred)[:, None], gt, motion)
    # rel 1e-3 below: the paper protocol resizes through 1/(1/D + 1e-6) even at equal size, which
    # shortens 33 m by 3.6e-5 of itself, i.e. moves a 0.1 error by 3.6e-4 of itself
    n_valid = float(valid_mask(torch.from_numpy(gt)[:, None]).sum()) / 2  # per frame
    far = float((valid_mask(torch.from_numpy(gt)[:, None])[:, 0] & torch.from_numpy(gt == 30.0)).sum()) / 2
    parts = {p["region"]: p for p in split["parts"]}
    assert parts["mover"]["part"] == pytest.approx(60 / n_valid, rel=1e-3)
    assert parts["mover"]["log_bias"] == pytest.approx(math.log(2.0), rel=1e-3)
    assert parts["static 20-40 m"]["part"] == pytest.approx(0.1 * far / n_valid, rel=1e-3)
    assert parts["static 20-40 m"]["abs_rel"] == pytest.approx(0.1, rel=1e-3)
    assert parts["static 5-10 m"]["part"] == pytest.approx(0.0, abs=1e-7)
    expected = depth_errors(torch.from_numpy(gt)[:, None], torch.from_numpy(pred)[:, None]).abs_rel
    assert sum(p["part"] for p in split["parts"]) == pytest.approx(expected, rel=1e-6)
    assert split["abs_rel"] == pytest.approx(expected, rel=1e-6)
    assert [f["mover_pixels"] for f in split["frames"]] == pytest.approx([60 / n_valid] * 2, rel=1e-9)
    with pytest.raises(ValueError, match="motion of gt's shape"):
        heldout.error_split(torch.from_numpy(pred)[:, None], gt, motion[:, :10])


@pytest.mark.parametrize("object_speed", [0.0, 1.0])
def test_mover_landscape_finds_a_parked_car_at_its_depth_and_an_oncoming_one_nearer(object_speed):
    """True depth and poses: a parked car's photometric error is least at f = 1; an oncoming car's
    (v m/frame towards a camera driving c m/frame) near c/(c + v), the nearer static depth whose
    parallax equals the car's image motion (the book's argument; the road curves gently, so only
    the nearest grid factor is asserted)."""
    from scdepth_mini.data.scenes import DEFAULT_SPEED, build_layout
    from scdepth_mini.data import render_sequence
    from scdepth_mini.objective import LossConfig
    seq = render_sequence("corridor", 24, 64, 224, seed=1000, num_moving=1, object_speed=object_speed)
    res = heldout.mover_landscape(*heldout.true_networks(seq), seq, LossConfig())
    assert res["frames"] and res["true_factor"] == pytest.approx(1.0, abs=1e-3)
    c, v = DEFAULT_SPEED["corridor"], object_speed * build_layout("corridor", 1000, 1)[1][0].rate
    best = res["factors"][int(np.argmin(res["error"]))]
    assert best == min(res["factors"], key=lambda f: abs(f - c / (c + v)))  # 1.0 parked; 0.6 for v = 0.36


def test_a_near_parked_cars_basin_is_narrow_at_full_size_and_wider_coarse():
    """True depth and poses, the parked car's pixels 0-4 m away: the error is least at f = 1 at
    every size; at full size 1.5x too far is as bad as any wrong depth (the photometric basin is
    ~±15 % wide, a displacement of a few pixels), at a quarter of the size the displacement shrinks
    4x and the error at 1.5 lies between f = 1's and the plateau: a gradient towards the truth."""
    from scdepth_mini.data import render_sequence
    from scdepth_mini.objective import LossConfig
    seq = render_sequence("corridor", 40, 64, 224, seed=1000, num_moving=1, object_speed=0.0)  # it is passed at ~30
    factors = (0.5, 1.0, 1.5, 3.0)
    full, quarter = (heldout.mover_landscape(*heldout.true_networks(seq), seq, LossConfig(), factors, 0.02,
                                             image_scale=k, depth_range=(0.0, 4.0)) for k in (1, 4))
    assert full["frames"] and full["frames"] == quarter["frames"]
    for res in (full, quarter):
        assert int(np.argmin(res["error"])) == 1
    plateau = lambda r: min(r["error"][0], r["error"][3])  # noqa: E731
    assert full["error"][2] > 0.8 * plateau(full)
    assert quarter["error"][1] < quarter["error"][2] < 0.8 * plateau(quarter)
    none = heldout.mover_landscape(*heldout.true_networks(seq), seq, LossConfig(), factors, 0.02, depth_range=(0.0, 0.1))
    assert none["frames"] == [] and none["true_factor"] is None


def test_mover_bias_by_depth_reads_a_planted_factor_per_range():
    """The mover's pixels at 2-3 m predicted 2x too far and those at 12 m 0.5x, the static pixels
    exact (they set the median scale to 1): log 2 and log 0.5 in their ranges, nothing elsewhere."""
    gt = np.full((2, 32, 64), 30.0, np.float32)
    motion = np.zeros(gt.shape, bool)
    motion[:, 20:26, 10:20], motion[:, 20:26, 40:50] = True, True
    gt[:, 20:26, 10:20], gt[:, 20:26, 40:50] = 2.5, 12.0
    pred = gt.copy()
    pred[:, 20:26, 10:20] *= 2.0
    pred[:, 20:26, 40:50] *= 0.5
    rows = heldout.mover_bias_by_depth(torch.from_numpy(pred)[:, None], gt, motion)
    assert [r["range"] for r in rows] == [(0.0, 3.0), (10.0, 15.0)]
    assert [r["pixels"] for r in rows] == [120, 120]  # inside the crop, both frames
    assert [r["log_bias"] for r in rows] == pytest.approx([math.log(2.0), math.log(0.5)], abs=1e-4)  # float32 arithmetic
    with pytest.raises(ValueError, match="motion of gt's shape"):
        heldout.mover_bias_by_depth(torch.from_numpy(pred)[:, None], gt, motion[:, :10])


def test_mover_depth_by_frame_reads_a_constant_face():
    """A mover at 2, 3, 4 m (frames 0-2, none in frame 3) predicted at 6 m in every frame, the
    static pixels exact at 30 m (they set the median scale to 1): true 2 / 3 / 4 m, predicted 6 m
    each time; the frame without the mover is left out."""
    gt = np.full((4, 32, 64), 30.0, np.float32)
    motion = np.zeros(gt.shape, bool)
    motion[:3, 20:26, 10:20] = True
    for f, d in enumerate((2.0, 3.0, 4.0)):
        gt[f][motion[f]] = d
    pred = gt.copy()
    pred[motion] = 6.0
    rows = heldout.mover_depth_by_frame(torch.from_numpy(pred)[:, None], gt, motion)
    assert [r["frame"] for r in rows] == [0, 1, 2] and all(r["pixels"] == 60 for r in rows)
    assert [r["true_m"] for r in rows] == pytest.approx([2.0, 3.0, 4.0])
    assert [r["pred_m"] for r in rows] == pytest.approx([6.0] * 3, rel=1e-4)  # float32 log and exp
    half = heldout.mover_depth_by_frame(torch.from_numpy(pred * 0.5)[:, None], gt, motion)  # the frame's median scale undoes it
    assert [r["pred_m"] for r in half] == pytest.approx([6.0] * 3, rel=1e-4)
    pred[motion] *= 2.0  # the static median is unchanged: the mover reads 12 m
    assert heldout.mover_depth_by_frame(torch.from_numpy(pred)[:, None], gt, motion)[0]["pred_m"] == pytest.approx(12.0, rel=1e-4)
    with pytest.raises(ValueError, match="mover_depth_by_frame"):
        heldout.mover_depth_by_frame(torch.from_numpy(pred)[:, None], gt, motion[:, :10])


def test_surface_labels_name_what_each_ray_hits():
    import surfaces
    from scdepth_mini.data import render_sequence
    from scdepth_mini.data.scenes import RING_CENTRE_XZ, RING_RADIUS, ROAD_Y, SKY_Y, WALL_ELL
    seq = render_sequence("corridor", 3, 32, 96, seed=2)  # a layout with all seven surfaces in view
    lab = surfaces.surface_labels(seq)
    assert lab.shape == seq.depths.shape and lab.dtype == np.int8
    assert np.array_equal(lab == surfaces.SURFACES.index("mover"), seq.motion_masks)
    # independent check: the world height of each pixel's 3-D point (z-depth along K^-1 [u, v, 1])
    u, v = np.meshgrid(np.arange(96), np.arange(32))
    rays = np.stack([(u - seq.K[0, 2]) / seq.K[0, 0], (v - seq.K[1, 2]) / seq.K[1, 1], np.ones(u.shape)], -1)
    p_w = np.stack([(rays * d[..., None]) @ T[:3, :3].T + T[:3, 3] for d, T in zip(seq.depths, seq.T_w_c)])
    radius = np.hypot(p_w[..., 0] - RING_CENTRE_XZ[0], p_w[..., 2] - RING_CENTRE_XZ[1])
    for name, coord, value in (("road", p_w[..., 1], ROAD_Y), ("sky", p_w[..., 1], SKY_Y),
                               ("right wall", radius, RING_RADIUS - WALL_ELL), ("left wall", radius, RING_RADIUS + WALL_ELL)):
        sel = lab == surfaces.SURFACES.index(name)
        assert sel.any() and np.allclose(coord[sel], value, rtol=1e-4, atol=1e-3), name
    assert set(np.unique(lab)) == set(range(len(surfaces.SURFACES)))
    height = ROAD_Y - p_w[..., 1]  # metres above the road (y is down)
    assert height[lab == surfaces.SURFACES.index("parked car")].max() < 1.61  # parked cars are at most 1.6 m high
    assert height[lab == surfaces.SURFACES.index("building")].max() > 3.0  # buildings at least 3 m
    with pytest.raises(ValueError, match="expected a corridor Sequence"):
        surfaces.surface_labels(render_sequence("room", 1, 32, 32, seed=0))


def test_surface_split_parts_add_up_and_sit_on_their_surface():
    import surfaces
    from scdepth_mini.metrics import depth_errors
    from scdepth_mini.data import render_sequence
    seq = render_sequence("corridor", 2, 64, 224, seed=4)
    lab = surfaces.surface_labels(seq)
    road = lab == surfaces.SURFACES.index("road")
    pred = seq.depths.copy()
    pred[road] *= 1.2  # only the road wrong, everything else exact
    rows = {r["surface"]: r for r in surfaces.surface_split(torch.from_numpy(pred)[:, None], seq, lab)}
    expected = float(depth_errors(torch.from_numpy(seq.depths)[:, None], torch.from_numpy(pred)[:, None]).abs_rel)
    assert sum(r["part"] for r in rows.values()) == pytest.approx(expected, rel=1e-6)
    assert sum(r["pixels"] for r in rows.values()) == pytest.approx(1.0, rel=1e-9)
    # the median scale moves every pixel alike, so the exact surfaces share one error and bias
    others = [r for name, r in rows.items() if name != "road"]
    assert all(r["log_bias"] == pytest.approx(others[0]["log_bias"], abs=1e-3) for r in others)
    assert rows["road"]["log_bias"] - others[0]["log_bias"] == pytest.approx(math.log(1.2), abs=1e-3)
    assert surfaces.surface_split(torch.from_numpy(seq.depths)[:, None], seq, lab)[0]["abs_rel"] < 1e-3


def test_depth_floor_share_counts_the_pixels_at_depthnets_least_depth():
    import surfaces
    from scdepth_mini.models.depth_net import disp_to_depth
    floor = float(disp_to_depth(torch.tensor(1.0)))  # sigmoid at 1: the largest disparity
    pred = torch.full((1, 1, 4, 4), 2.0)
    pred[0, 0, 0, :2] = floor
    mask = np.zeros((1, 4, 4), bool)
    mask[0, 0] = True  # 4 pixels, 2 of them at the floor
    assert surfaces.depth_floor_share(pred, mask) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="of one size"):
        surfaces.depth_floor_share(pred, mask[:, :2])


def test_scale_slopes_scales_depth_and_translation_together():
    """benchmarks/scale_slopes.py: with PoseNet's poses the paper's terms have no slope along its
    scale (so its wrapper scales every depth and translation alike), the pose cycle's is > 0."""
    import scale_slopes
    from scdepth_mini.train import TrainConfig, build_networks
    cfg = scale_slopes.recipe_loss(TrainConfig.preset("cpu-tiny", height=64, width=96, train_frames=12, train_sequences=2))
    torch.manual_seed(0)
    depth_net, pose_net = build_networks(cfg, "cpu")
    from scdepth_mini.data.sources import training_datasets
    got = scale_slopes.slopes(depth_net, pose_net, cfg, training_datasets(cfg)[0], 2, refine=False)
    for name in ("photo", "geometry", "smooth"):
        assert abs(got[name][0]) < 1e-5, (name, got[name])
    assert got["pose_cycle"][0] > 0
