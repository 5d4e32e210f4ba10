"""train.py / checkpoint.py: config checks, batch order, bit-for-bit resume, checkpoint errors."""
import pytest
import torch

from scdepth_mini.train import TrainConfig, batch_indices, load_checkpoint, resolve_device, train


def tiny(**kw):
    base = dict(height=64, width=96, train_frames=8, val_frames=4, steps=4, batch_size=2,
                val_every=0, num_moving=0)
    return TrainConfig.preset("cpu-tiny", **{**base, **kw})


def weights(net):
    return {k: v.clone() for k, v in net.state_dict().items()}


def test_config_checks_and_presets():
    assert TrainConfig.preset("paper").encoder == "resnet18" and TrainConfig.preset("paper").loss.profile == "official"
    assert TrainConfig.preset("cpu-tiny", steps=3).steps == 3
    with pytest.raises(ValueError, match="preset: expected one of"):
        TrainConfig.preset("gpu-huge")
    with pytest.raises(ValueError, match="TrainConfig.height: expected a multiple of 32"):
        TrainConfig(height=100)
    with pytest.raises(ValueError, match="TrainConfig.scene: expected one of"):
        TrainConfig(scene="kitti")
    with pytest.raises(ValueError, match=r"TrainConfig.pose_source: expected one of \['net', 'gt'\], got 'orb'"):
        TrainConfig(pose_source="orb")
    with pytest.raises(ValueError, match="TrainConfig.pose_lr: expected a positive float, got -0.001"):
        TrainConfig(pose_lr=-1e-3)
    cfg = tiny()
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg


def test_batch_order_is_a_permutation_per_epoch():
    seen = sum((batch_indices(10, 2, seed=3, step=s) for s in range(5)), [])
    assert sorted(seen) == list(range(10))
    assert batch_indices(10, 2, 3, 7) == batch_indices(10, 2, 3, 7)
    assert batch_indices(10, 2, 3, 5) != batch_indices(10, 2, 4, 5)


def test_resume_is_bit_for_bit(tmp_path):
    straight = train(tiny(), progress=False)
    train(tiny(steps=2), out_dir=tmp_path / "a", progress=False)
    resumed = train(tiny(), out_dir=tmp_path / "b", resume=tmp_path / "a" / "last.pt", progress=False)
    for a, b in ((straight.depth_net, resumed.depth_net), (straight.pose_net, resumed.pose_net)):
        wa, wb = weights(a), weights(b)
        assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert [h["total"] for h in straight.history] == [h["total"] for h in resumed.history]
    assert straight.validation[-1][0] == 4 and "abs_rel" in straight.validation[-1][1]


def test_checkpoint_round_trip_and_mismatch(tmp_path):
    res = train(tiny(steps=1), out_dir=tmp_path, progress=False)
    depth_net, pose_net, cfg = load_checkpoint(res.checkpoint)
    assert cfg == tiny(steps=1) and not depth_net.training
    assert all(torch.equal(a, b) for a, b in zip(depth_net.state_dict().values(), res.depth_net.state_dict().values()))
    with pytest.raises(ValueError, match="encoder 'tiny', not the requested 'resnet18'"):
        load_checkpoint(res.checkpoint, encoder="resnet18")
    with pytest.raises(ValueError, match="trained with another configuration.*encoder"):
        train(tiny(encoder="resnet18", steps=2), resume=res.checkpoint, progress=False)
    with pytest.raises(FileNotFoundError, match="checkpoint: no such file"):
        load_checkpoint(tmp_path / "missing.pt")


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the no-GPU message")
def test_cuda_without_gpu_is_a_clear_error():
    with pytest.raises(ValueError, match="no CUDA device is available"):
        resolve_device("cuda")
    assert resolve_device("auto").type == "cpu"


def test_cli_train_then_eval(tmp_path, capsys):
    from scdepth_mini import cli
    args = ["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "2",
            "--no-geometry", "--ncc", "--seed", "1", "--pose-source", "gt", "--pose-lr", "0.002",
            "--pose-cycle", "0.5", "--num-scales", "2", "--pyramid"]
    assert cli.main(args) == 0
    _, _, cfg = load_checkpoint(tmp_path / "last.pt")
    assert cfg.loss.w_geometry == 0 and cfg.loss.structure == "ncc" and cfg.steps == 2 and cfg.seed == 1
    assert cfg.pose_source == "gt" and cfg.pose_lr == 0.002 and cfg.loss.w_pose_cycle == 0.5
    assert cfg.loss.num_scales == 2 and cfg.loss.pyramid
    assert "abs_rel" in capsys.readouterr().out
    out_json = tmp_path / "eval.json"
    assert cli.main(["eval", "--checkpoint", str(tmp_path / "last.pt"), "--frames", "4", "--json", str(out_json)]) == 0
    import json
    figures = json.loads(out_json.read_text())
    assert 0 < figures["abs_rel"] < 10 and 0 <= figures["a1"] <= 1 and figures["frames"] == 4
    assert cli.main(["train", "--out", str(tmp_path), "--size", "50x96"]) == 2
    assert "multiple of 32" in capsys.readouterr().err


def test_gt_pose_source_warps_with_the_true_poses():
    """pose_source="gt": step 0's loss is Eq. 1 with the snippet's true T_src_tgt (not PoseNet's),
    its translation in units of half the depth cap (80 m / 2 on the corridor), and PoseNet is
    never run, so it keeps its initial weights."""
    from scdepth_mini.data import normalize
    from scdepth_mini.data.snippets import collate
    from scdepth_mini.geometry import inverse_pose
    from scdepth_mini.objective import snippet_loss
    from scdepth_mini.train import build_networks, gt_pose_unit, training_datasets
    cfg = tiny(pose_source="gt", steps=2)
    depth_net, pose_net = build_networks(cfg, torch.device("cpu"))
    initial_pose = weights(pose_net)
    data, _ = training_datasets(cfg)
    batch = collate([data[i] for i in batch_indices(len(data), cfg.batch_size, cfg.seed, 0)])
    tgt, srcs = normalize(batch.img_tgt), [normalize(batch.imgs_src[:, s]) for s in range(2)]
    assert gt_pose_unit("corridor") == 40.0 and gt_pose_unit("room") == 5.0
    T = [batch.T_src_tgt[:, s].clone() for s in range(2)]
    for t in T:
        t[:, :3, 3] /= 40.0
    with torch.no_grad():
        expected = snippet_loss(tgt, srcs, depth_net(tgt), [depth_net(s) for s in srcs], T,
                                [inverse_pose(t) for t in T], batch.K, cfg.loss).total
    res = train(cfg, progress=False)
    assert res.history[0]["total"] == pytest.approx(float(expected), rel=1e-5)
    net = train(tiny(steps=2), progress=False)  # PoseNet's poses give another loss
    assert net.history[0]["total"] != pytest.approx(float(expected), rel=1e-3)
    # true poses are exact inverses of each other; PoseNet's two passes are not
    assert res.history[0]["pose_cycle"] < 1e-6 < net.history[0]["pose_cycle"]
    assert all(torch.equal(initial_pose[k], v) for k, v in res.pose_net.state_dict().items())
    assert not all(torch.equal(initial_pose[k], v) for k, v in net.pose_net.state_dict().items())


def test_pose_lr_sets_posenet_step_size():
    """Adam's first step moves every parameter by lr·g/(|g|+ε) ≈ ±lr, so the largest change of
    each network's parameters after one step is its own learning rate (DepthNet ``lr``,
    PoseNet ``pose_lr``); without pose_lr both move by ``lr``."""
    def largest_moves(cfg):
        from scdepth_mini.train import build_networks
        start = [{k: v.detach().clone() for k, v in net.named_parameters()} for net in build_networks(cfg, torch.device("cpu"))]
        res = train(cfg, progress=False)
        return [max(float((p.detach() - s[k]).abs().max()) for k, p in net.named_parameters())
                for net, s in zip((res.depth_net, res.pose_net), start)]
    assert largest_moves(tiny(steps=1, lr=1e-4, pose_lr=3e-3)) == pytest.approx([1e-4, 3e-3], rel=1e-3)
    assert largest_moves(tiny(steps=1, lr=1e-4)) == pytest.approx([1e-4, 1e-4], rel=1e-3)


def test_optimizer_is_fused_adam_with_the_for_loop_adams_steps():
    """build_optimizer uses PyTorch's fused Adam on a CPU; three steps on the same gradients move
    every parameter as the per-tensor (for-loop) Adam with the same groups does."""
    import copy
    from scdepth_mini.train import build_networks, build_optimizer
    cfg = tiny(lr=1e-3, pose_lr=3e-3)
    nets = build_networks(cfg, torch.device("cpu"))
    twins, start = copy.deepcopy(nets), copy.deepcopy(nets)
    fused = build_optimizer(cfg, *nets)
    assert fused.defaults["fused"] is True and [g["lr"] for g in fused.param_groups] == [1e-3, 3e-3]
    loop = torch.optim.Adam([{"params": list(twins[0].parameters()), "lr": 1e-3},
                             {"params": list(twins[1].parameters()), "lr": 3e-3}], betas=(0.9, 0.999), foreach=False)
    g = torch.Generator().manual_seed(0)
    for _ in range(3):
        for a, b in zip([*nets[0].parameters(), *nets[1].parameters()], [*twins[0].parameters(), *twins[1].parameters()]):
            a.grad = torch.randn(a.shape, generator=g)
            b.grad = a.grad.clone()
        fused.step()
        loop.step()
    for a, b in zip([*nets[0].parameters(), *nets[1].parameters()], [*twins[0].parameters(), *twins[1].parameters()]):
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)
    assert all((a - b).abs().max() > 1e-4 for a, b in zip(nets[0].parameters(), start[0].parameters()))  # they moved


def test_init_depth_reaches_the_networks_and_the_checkpoint(tmp_path):
    """TrainConfig.init_depth sets the fresh DepthNet's disparity biases (models.depth_to_logit);
    out of range it is a clear error naming the field; the CLI's --init-depth lands in the
    checkpoint's config."""
    from scdepth_mini import cli
    from scdepth_mini.models import depth_to_logit
    from scdepth_mini.train import build_networks
    depth_net, _ = build_networks(tiny(init_depth=0.55), torch.device("cpu"))
    assert depth_net.decoder.convs["dispconv_0"][1].bias.item() == pytest.approx(depth_to_logit(0.55), rel=1e-6)
    for bad in (0.05, 100.0, 0):
        with pytest.raises(ValueError, match=f"TrainConfig.init_depth: expected a number strictly between .*got {bad}"):
            tiny(init_depth=bad)
    assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "1",
                     "--init-depth", "0.55"]) == 0
    assert load_checkpoint(tmp_path / "last.pt")[2].init_depth == 0.55


def test_half_res_decoder_reaches_the_networks_and_the_checkpoint(tmp_path):
    """TrainConfig.half_res_decoder builds DepthNet without its level-0 convs; the CLI's
    --half-res-decoder lands in the checkpoint, whose DepthNet loads (strictly: no level-0 keys)."""
    from scdepth_mini import cli
    from scdepth_mini.train import build_networks
    depth_net, _ = build_networks(tiny(half_res_decoder=True), torch.device("cpu"))
    assert "upconv_0_1" not in depth_net.decoder.convs and "dispconv_1" in depth_net.decoder.convs
    with pytest.raises(ValueError, match="TrainConfig.half_res_decoder: expected True or False, got 'no'"):
        tiny(half_res_decoder="no")
    assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "1",
                     "--half-res-decoder"]) == 0
    loaded, _, cfg = load_checkpoint(tmp_path / "last.pt")
    assert cfg.half_res_decoder is True and loaded.decoder.first_level == 1


def test_antialias_renders_the_training_and_held_out_videos_area_sampled(tmp_path):
    """TrainConfig.antialias reaches every render of a run (training layouts, validation, the
    evaluation's held-out video) through data.render_for; the CLI's --antialias lands in the
    checkpoint; a config saved before the field existed reads as point-sampled."""
    import numpy as np

    from scdepth_mini import cli
    from scdepth_mini.data import render_for, render_sequence, training_datasets
    cfg = tiny(antialias=True, train_frames=6, train_sequences=2, num_moving=1)
    train_set, val_seq = training_datasets(cfg)
    for seq, seed, n in [(train_set.videos[1], 1, 3), (val_seq, 1000, 4)]:
        assert seq.params["antialias"] is True
        np.testing.assert_array_equal(seq.images, render_sequence("corridor", n, 64, 96, seed, antialias=True).images)
    point = render_for(tiny(num_moving=1), 4, 1000)
    assert point.params["antialias"] is False and not np.array_equal(point.images, val_seq.images)
    np.testing.assert_array_equal(point.depths, val_seq.depths)
    with pytest.raises(ValueError, match="TrainConfig.antialias: expected True or False, got 1"):
        tiny(antialias=1)
    with pytest.raises(ValueError, match="TrainConfig.antialias: renders the synthetic scenes' pixels; data="):
        tiny(antialias=True, data=str(tmp_path))
    old = {k: v for k, v in tiny().to_dict().items() if k != "antialias"}
    assert TrainConfig.from_dict(old).antialias is False
    assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "1",
                     "--antialias"]) == 0
    assert load_checkpoint(tmp_path / "last.pt")[2].antialias is True


def test_resume_splits_a_one_group_optimizer_state():
    """A checkpoint's Adam state from before PoseNet had its own group (one group over DepthNet's
    then PoseNet's parameters) loads into the two-group optimiser: the same moments per
    parameter, each group at its configured rate."""
    from scdepth_mini.checkpoint import _regrouped
    a, b = torch.nn.Linear(3, 2), torch.nn.Linear(2, 1)
    old = torch.optim.Adam(list(a.parameters()) + list(b.parameters()), lr=1e-3)
    b(a(torch.randn(4, 3))).sum().backward()
    old.step()
    new = torch.optim.Adam([{"params": list(a.parameters()), "lr": 1e-3}, {"params": list(b.parameters()), "lr": 5e-3}])
    new.load_state_dict(_regrouped(old.state_dict(), new))
    assert [g["lr"] for g in new.param_groups] == [1e-3, 5e-3]
    for p in list(a.parameters()) + list(b.parameters()):
        assert torch.equal(new.state[p]["exp_avg"], old.state[p]["exp_avg"]) and new.state[p]["step"] == 1


def test_step_batches_are_the_steps_items_with_their_epochs_augmentation():
    """step_batches(…, range(3, 7)) yields, for step s, the items batch_indices(…, s) drawn with
    the augmentation of epoch s // (len // batch) (4 snippets, batch 2: epochs 1, 1, 2, 2), in
    this process or in two worker processes alike."""
    from scdepth_mini.data import render_sequence
    from scdepth_mini.data.snippets import SnippetDataset, collate, step_batches
    data = SnippetDataset(render_sequence("corridor", 6, 64, 96, seed=0), augment=True, seed=5)
    expected = []
    for s in range(3, 7):
        data.epoch = s // 2
        expected.append(collate([data[i] for i in batch_indices(4, 2, 5, s)]))
    for workers in (0, 2):
        got = list(step_batches(data, 2, 5, range(3, 7), workers=workers))
        assert len(got) == 4
        for a, b in zip(got, expected):
            assert torch.equal(a.img_tgt, b.img_tgt) and torch.equal(a.imgs_src, b.imgs_src) and torch.equal(a.K, b.K)
    with pytest.raises(ValueError, match="workers: expected an int ≥ 0"):
        step_batches(data, 2, 5, range(2), workers=-1)


def test_workers_train_the_same_weights():
    a, b = train(tiny(steps=3), progress=False), train(tiny(steps=3, workers=2), progress=False)
    for x, y in ((a.depth_net, b.depth_net), (a.pose_net, b.pose_net)):
        wx, wy = weights(x), weights(y)
        assert all(torch.equal(wx[k], wy[k]) for k in wx)
    with pytest.raises(ValueError, match="TrainConfig.workers: expected an int ≥ 0"):
        TrainConfig(workers=-2)


@pytest.mark.parametrize("num_scales", [1, 3])
def test_stacked_frames_give_the_separate_calls_outputs_in_eval_mode(num_scales):
    """SnippetModel(stack_frames=True) runs each network once on the frames / pairs stacked; in
    eval mode (BatchNorm's running statistics, so each image's output depends on it alone) that
    is the separate calls' depths (every scale) and both PoseNet passes, in the same order; with
    pose_net None its poses are None as the separate path's."""
    from scdepth_mini.models import DepthNet, PoseNet
    from scdepth_mini.train import SnippetModel
    torch.manual_seed(0)
    depth_net, pose_net = DepthNet("tiny", num_scales=num_scales).eval(), PoseNet("tiny").eval()
    tgt, srcs = torch.randn(2, 3, 64, 96), [torch.randn(2, 3, 64, 96) for _ in range(2)]
    with torch.no_grad():
        apart = SnippetModel(depth_net, pose_net)(tgt, srcs)
        stacked = SnippetModel(depth_net, pose_net, stack_frames=True)(tgt, srcs)
        no_pose = SnippetModel(depth_net, None, stack_frames=True)(tgt, srcs)
    flat = lambda d: d if isinstance(d, list) else [d]
    for a, b in zip([apart[0], *apart[1]], [stacked[0], *stacked[1]]):
        assert len(flat(a)) == len(flat(b)) == num_scales
        for x, y in zip(flat(a), flat(b)):
            torch.testing.assert_close(y, x, rtol=1e-5, atol=1e-6)
    for a, b in zip(apart[2] + apart[3], stacked[2] + stacked[3]):
        assert b.shape == (2, 6)
        torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-7)
    assert no_pose[2] is None and no_pose[3] is None and len(no_pose[1]) == 2


def test_stack_frames_trains_as_the_separate_calls_and_reaches_the_checkpoint(tmp_path):
    """In training mode too the stacked calls normalise each frame's slice with its own batch
    statistics (FrameBatchNorm2d under frames_apart): the same depths, poses, gradients and
    BatchNorm running statistics as the separate calls, where one plain call on the stack
    (statistics over all 3·B frames) differs; a bad value is a clear error; the CLI's
    --stack-frames lands in the checkpoint's config."""
    import copy
    from scdepth_mini import cli
    from scdepth_mini.models import DepthNet, PoseNet
    from scdepth_mini.train import SnippetModel
    torch.manual_seed(0)
    nets = DepthNet("tiny", num_scales=2).train(), PoseNet("tiny").train()
    twins = [copy.deepcopy(n) for n in nets]
    tgt, srcs = torch.randn(2, 3, 64, 96), [torch.randn(2, 3, 64, 96) + k for k in (1, 2)]
    outs = []
    for depth_net, pose_net, stack in ((*nets, False), (*twins, True)):
        dt, ds, P, Pi = SnippetModel(depth_net, pose_net, stack_frames=stack)(tgt, srcs)
        flat = [*dt, *(d for scales in ds for d in scales), *P, *Pi]
        sum((f * torch.linspace(-1, 2, f.numel()).reshape(f.shape)).sum() for f in flat).backward()
        outs.append(flat)
    for a, b in zip(*outs):
        torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-6)
    for net, twin in zip(nets, twins):
        for (name, a), b in zip(net.named_parameters(), twin.parameters()):
            scale = float(a.grad.abs().max())  # float32 sums in another order: relative to the gradient's size
            torch.testing.assert_close(b.grad, a.grad, rtol=1e-3, atol=1e-5 * scale, msg=name)
        for (name, a), b in zip(net.named_buffers(), twin.buffers()):
            torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-6, msg=name)
    assert int(nets[0].encoder.bn1.num_batches_tracked) == 3 and int(nets[1].encoder.bn1.num_batches_tracked) == 4
    with torch.no_grad():  # one plain call on the stack is not the same
        pooled = copy.deepcopy(twins[0])(torch.cat([tgt, *srcs]))[0][:2]
    assert (pooled - outs[1][0]).abs().max() > 1e-3
    depth_net = nets[0]
    with pytest.raises(ValueError, match="TrainConfig.stack_frames: expected True or False, got 1"):
        tiny(stack_frames=1)
    with pytest.raises(ValueError, match="stack_frames: expected True or False, got 'yes'"):
        SnippetModel(depth_net, None, stack_frames="yes")
    assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "1",
                     "--stack-frames"]) == 0
    assert load_checkpoint(tmp_path / "last.pt")[2].stack_frames is True


@pytest.mark.parametrize("stack", [False, True])
def test_one_pose_pass_runs_posenet_once_a_pair_and_inverts_it(stack, tmp_path):
    """SnippetModel(pose_passes=1): PoseNet sees each pair once, target then source (S calls,
    or one call of S·B rows when stacked), the forward poses are those of the two-pass model
    and each reverse pose is the exact inverse of its forward one, T_tgt_src · T_src_tgt = I,
    so the pose cycle is 0; gradients reach PoseNet through both; bad values are clear errors;
    the CLI's --pose-passes 1 lands in the checkpoint's config."""
    from scdepth_mini import cli
    from scdepth_mini.geometry import pose_vec_to_mat
    from scdepth_mini.models import DepthNet, PoseNet
    from scdepth_mini.objective import pose_cycle
    from scdepth_mini.train import SnippetModel
    torch.manual_seed(0)
    depth_net, pose_net = DepthNet("tiny").eval(), PoseNet("tiny").eval()
    tgt, srcs = torch.randn(2, 3, 64, 96), [torch.randn(2, 3, 64, 96) for _ in range(2)]
    rows = []
    pose_net.register_forward_hook(lambda m, args, out: rows.append(args[0].shape[0]))
    one = SnippetModel(depth_net, pose_net, stack_frames=stack, pose_passes=1)(tgt, srcs)
    assert rows == ([4] if stack else [2, 2])
    with torch.no_grad():
        two = SnippetModel(depth_net, pose_net, stack_frames=stack)(tgt, srcs)
    for P, P2, Pi in zip(one[2], two[2], one[3]):
        torch.testing.assert_close(P.detach(), P2, rtol=1e-5, atol=1e-7)
        assert Pi.shape == (2, 4, 4)
        torch.testing.assert_close(Pi @ pose_vec_to_mat(P), torch.eye(4).expand(2, 4, 4), rtol=0, atol=1e-6)
        assert float(pose_cycle(P.detach(), Pi.detach())) < 1e-10
    sum(Pi[:, :3, 3].sum() for Pi in one[3]).backward()  # the reverse poses alone carry gradient to PoseNet
    assert any(p.grad is not None and float(p.grad.abs().sum()) > 0 for p in pose_net.parameters())
    for bad in (0, 3, True, "1", 1.0):
        with pytest.raises(ValueError, match=f"pose_passes: expected 1 .* or 2 .*, got {bad!r}"):
            SnippetModel(depth_net, pose_net, pose_passes=bad)
    with pytest.raises(ValueError, match="TrainConfig.pose_passes: expected 1"):
        tiny(pose_passes=3)
    if stack:
        assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "1",
                         "--pose-passes", "1"]) == 0
        assert load_checkpoint(tmp_path / "last.pt")[2].pose_passes == 1


def test_floating_mask_starts_at_its_step_and_reaches_the_checkpoint(tmp_path):
    """snippet_terms(floating=False), the steps before TrainConfig.floating_start, give the loss
    without the floating mask; with it the loss differs where pixels float; the CLI's
    --floating-mask / --floating-start land in the checkpoint's config; bad starts are errors.
    The ground-contact term (LossConfig.w_contact) follows the same start, and --contact too."""
    import dataclasses
    from scdepth_mini import cli
    from scdepth_mini.data.snippets import step_batches
    from scdepth_mini.data.sources import training_datasets
    from scdepth_mini.train import SnippetModel, build_networks, snippet_terms
    cfg = tiny(num_moving=1)
    cfg = dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, floating_margin=0.01, w_contact=1.0))
    plain = dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, floating_margin=None, w_contact=0.0))
    depth_net, pose_net = build_networks(cfg, torch.device("cpu"))
    model = SnippetModel(depth_net, pose_net).eval()
    batch = next(iter(step_batches(training_datasets(cfg)[0], 2, 0, range(1))))
    with torch.no_grad():
        before = snippet_terms(model, batch, cfg, "cpu", floating=False)
        without = snippet_terms(model, batch, plain, "cpu")
        with_mask = snippet_terms(model, batch, cfg, "cpu")
    assert torch.equal(before.total, without.total) and float(before.contact) == 0.0
    assert float(with_mask.contact) > 0
    masked = sum(float((p.mask == 0).sum()) for p in with_mask.pairs) - sum(float((p.mask == 0).sum()) for p in without.pairs)
    assert masked > 0 and not torch.equal(with_mask.photo, without.photo)
    with pytest.raises(ValueError, match="TrainConfig.floating_start: expected an int ≥ 0"):
        tiny(floating_start=-1)
    assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "1",
                     "--floating-mask", "0.15", "--floating-start", "0", "--contact", "2"]) == 0
    saved = load_checkpoint(tmp_path / "last.pt")[2]
    assert saved.loss.floating_margin == 0.15 and saved.floating_start == 0 and saved.loss.w_contact == 2.0
    assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path / "x"), "--steps", "1",
                     "--contact", "1"]) != 0  # without --floating-mask: an error, nothing trained
    assert not (tmp_path / "x" / "last.pt").exists()


def test_train_drops_floating_pixels_from_floating_start_on(monkeypatch):
    """train() applies the floating mask at steps ≥ TrainConfig.floating_start only: over 3 steps the
    mask is computed 3 times as often from start 0 as from start 2, and never from start 3."""
    import dataclasses
    from scdepth_mini import masks
    calls = []
    real = masks.floating_mask
    monkeypatch.setattr(masks, "floating_mask", lambda *a: calls.append(1) or real(*a))
    counts = {}
    for start in (0, 2, 3):
        cfg = tiny(steps=3, floating_start=start)
        calls.clear()
        train(dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, floating_margin=0.15)), progress=False)
        counts[start] = len(calls)
    assert counts[3] == 0 and counts[2] > 0 and counts[0] == 3 * counts[2], counts


def test_late_ssim_weight_sets_eq2s_mix_from_its_step_on(monkeypatch, tmp_path):
    """snippet_terms(late=True), the steps from TrainConfig.late_ssim_start on, give each pair's
    photometric map as ((1 − w)·clamp(|I_t − I'_t|, 0, 1) + w·SSIM map)·M_s with w =
    late_ssim_weight (0: the clamped L1 alone), the other terms unchanged; train() uses w at exactly
    those steps (of 3 steps, from start 2: a third of the steps' photometric maps, the final
    validation keeps 0.85); the CLI's flags reach the checkpoint; bad values are errors."""
    import dataclasses
    from scdepth_mini import cli, losses
    from scdepth_mini.data import normalize
    from scdepth_mini.data.snippets import step_batches
    from scdepth_mini.data.sources import training_datasets
    from scdepth_mini.train import SnippetModel, build_networks, snippet_terms
    cfg = tiny()
    model = SnippetModel(*build_networks(cfg, torch.device("cpu"))).eval()
    batch = next(iter(step_batches(training_datasets(cfg)[0], 2, 0, range(1))))
    with torch.no_grad():
        mixed = snippet_terms(model, batch, cfg, "cpu")
        for w in (0.0, 0.5):
            late = snippet_terms(model, batch, dataclasses.replace(cfg, late_ssim_weight=w), "cpu", late=True)
            first = late.pairs[0]  # target ← source 0
            tgt = normalize(batch.img_tgt)
            eq2 = (1 - w) * (tgt - first.warp.img).abs().clamp(0, 1) + w * losses.ssim_loss_map(tgt, first.warp.img)
            assert torch.allclose(first.photo_map, eq2 * first.self_mask, atol=1e-6)
            assert not torch.allclose(mixed.pairs[0].photo_map, first.photo_map, atol=1e-3)
            assert torch.equal(late.geometry, mixed.geometry) and torch.equal(late.smooth, mixed.smooth)
    weights = []
    real = losses.photometric_map
    monkeypatch.setattr(losses, "photometric_map", lambda a, b, w=0.85, st="ssim": weights.append(w) or real(a, b, w, st))
    train(tiny(steps=3, late_ssim_start=2, late_ssim_weight=0.3), progress=False)
    at_late, at_paper = weights.count(0.3), weights.count(0.85)
    assert at_late > 0 and at_late + at_paper == len(weights), weights
    weights.clear()
    train(tiny(steps=3), progress=False)  # without: 3 steps' maps and the validation's, all at 0.85
    assert set(weights) == {0.85} and len(weights) - at_paper == at_late  # exactly one step's maps were late
    for name, bad in (("late_ssim_start", -1), ("late_ssim_start", 1.5), ("late_ssim_weight", 1.5),
                      ("late_ssim_weight", True)):
        with pytest.raises(ValueError, match=f"TrainConfig.{name}: expected"):
            tiny(**{name: bad})
    assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "1",
                     "--late-ssim-start", "0", "--late-ssim-weight", "0.25"]) == 0
    saved = load_checkpoint(tmp_path / "last.pt")[2]
    assert (saved.late_ssim_start, saved.late_ssim_weight) == (0, 0.25)
