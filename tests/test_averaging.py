"""averaging.WeightAverage and TrainConfig.ema: the recurrence, buffers, checkpoints, resume."""
import math

import pytest
import torch

from scdepth_mini.averaging import WeightAverage
from scdepth_mini.train import TrainConfig, load_checkpoint, train


def small_net():
    torch.manual_seed(0)
    return torch.nn.Sequential(torch.nn.Linear(3, 2), torch.nn.BatchNorm1d(2))


def fill(net, value: float):
    with torch.no_grad():
        for p in net.parameters():
            p.fill_(value)
        net[1].running_mean.fill_(value)
        net[1].num_batches_tracked.fill_(7)


def test_average_follows_the_warmed_up_recurrence():
    """From θ̄₀ = 0 with θ = 1 at every update, θ̄ₙ = 1 − Π_k d_k, d_k = min(d, (1 + k) / (10 + k))
    for the k-th update (k = 0, 1, …): 1 − 1/10 after one, 1 − (1/10)(2/11) after two, …"""
    net = small_net()
    fill(net, 0.0)
    avg = WeightAverage({"net": net}, 0.5)
    fill(net, 1.0)
    product = 1.0
    for k in range(10):  # (1 + k) / (10 + k) reaches 0.5 at k = 8
        d_k = min(0.5, (1 + k) / (10 + k))
        assert avg.current_decay() == pytest.approx(d_k)
        avg.update({"net": net})
        product *= d_k
        for p in avg.nets["net"].parameters():
            assert torch.allclose(p, torch.full_like(p, 1 - product), atol=1e-6)
    assert avg.current_decay() == 0.5 and avg.updates == 10
    bn = avg.nets["net"][1]
    assert torch.allclose(bn.running_mean, torch.full((2,), 1 - product), atol=1e-6)  # floats averaged
    assert bn.running_var.tolist() == [1.0, 1.0]  # equal on both sides: stays
    assert int(bn.num_batches_tracked) == 7  # integers copied
    assert not avg.nets["net"].training and not any(p.requires_grad for p in avg.nets["net"].parameters())


def test_average_of_a_constant_is_that_constant_and_the_source_is_untouched():
    net = small_net()
    before = {k: v.clone() for k, v in net.state_dict().items()}
    avg = WeightAverage({"net": net}, 0.99)
    for _ in range(3):
        avg.update({"net": net})
    for k, v in avg.nets["net"].state_dict().items():
        assert torch.equal(v, before[k])
    assert all(torch.equal(v, before[k]) for k, v in net.state_dict().items())


def test_average_errors_and_state_round_trip():
    net = small_net()
    for bad in (0.0, 1.0, 1.5, "0.9", 1):
        with pytest.raises(ValueError, match=r"WeightAverage.decay: expected a float in \(0, 1\)"):
            WeightAverage({"net": net}, bad)
    avg = WeightAverage({"net": net}, 0.9)
    with pytest.raises(ValueError, match=r"expected networks \['net'\], got \['other'\]"):
        avg.update({"other": net})
    fill(net, 2.0)
    avg.update({"net": net})
    again = WeightAverage({"net": small_net()}, 0.9)
    again.load_state_dict(avg.state_dict())
    assert again.updates == 1 and all(torch.equal(a, b) for a, b in zip(
        again.nets["net"].state_dict().values(), avg.nets["net"].state_dict().values()))
    with pytest.raises(ValueError, match=r"the saved state has no \['other'\]"):
        WeightAverage({"other": small_net()}, 0.9).load_state_dict(avg.state_dict())
    with pytest.raises(ValueError, match="decay 0.9 saved, 0.5 requested"):
        WeightAverage({"net": net}, 0.5).load_state_dict(avg.state_dict())


def tiny(**kw):
    from test_train import tiny as train_tiny  # test_train's tiny run, with a weight average
    return train_tiny(**{"ema": 0.9, **kw})


def test_config_rejects_bad_decays():
    for bad in (1.0, -0.1, 0.9j, math.nan):
        with pytest.raises(ValueError, match=r"TrainConfig.ema: expected a float in \[0, 1\)"):
            TrainConfig(ema=bad)
    assert TrainConfig().ema == 0.0  # off by default, as the authors


def test_training_delivers_the_average_and_resumes_bit_for_bit(tmp_path):
    straight = train(tiny(), out_dir=tmp_path / "s", progress=False)
    plain = train(tiny(ema=0.0), progress=False)  # the same run without the average
    raw = torch.load(tmp_path / "s" / "last.pt", weights_only=False)
    # the trained (raw) networks are those of the run without an average: averaging does not steer training
    assert all(torch.equal(raw["depth_net"][k], v) for k, v in plain.depth_net.state_dict().items())
    assert raw["average"]["updates"] == 4 and raw["average"]["decay"] == 0.9
    result = straight.depth_net.state_dict()
    assert all(torch.equal(raw["average"]["depth_net"][k], v) for k, v in result.items())
    assert any(not torch.equal(raw["depth_net"][k], v) for k, v in result.items())
    loaded, _, cfg = load_checkpoint(tmp_path / "s" / "last.pt")
    assert cfg.ema == 0.9 and all(torch.equal(v, result[k]) for k, v in loaded.state_dict().items())
    train(tiny(steps=2), out_dir=tmp_path / "a", progress=False)
    resumed = train(tiny(), resume=tmp_path / "a" / "last.pt", progress=False)
    for a, b in ((straight.depth_net, resumed.depth_net), (straight.pose_net, resumed.pose_net)):
        assert all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values()))
    with pytest.raises(ValueError, match="trained with another configuration.*ema: checkpoint 0.9 vs requested 0.0"):
        train(tiny(ema=0.0), resume=tmp_path / "a" / "last.pt", progress=False)


def test_cli_ema(tmp_path):
    from scdepth_mini import cli
    assert cli.main(["train", "--preset", "cpu-tiny", "--out", str(tmp_path), "--size", "64x96", "--steps", "1",
                     "--ema", "0.95"]) == 0
    assert load_checkpoint(tmp_path / "last.pt")[2].ema == 0.95


def test_shipping_an_averaged_run_stores_the_average(tmp_path, monkeypatch):
    """benchmarks/ship_checkpoints.py keeps only the weights a checkpoint's model is (float16)."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import ship_checkpoints
    from scdepth_mini import cli
    args = "--preset cpu-tiny --size 64x96 --steps 2 --ema 0.9"
    assert cli.main(["train", *args.split(), "--out", str(tmp_path / "run")]) == 0
    monkeypatch.setattr(ship_checkpoints, "ASSETS", tmp_path / "assets")
    monkeypatch.setattr(ship_checkpoints, "record_metrics", lambda name, record: record)
    ship_checkpoints.ship("tiny_avg", args, run_dir=tmp_path / "run")
    shipped = torch.load(tmp_path / "assets" / "tiny_avg.pt", weights_only=False)
    run = torch.load(tmp_path / "run" / "last.pt", weights_only=False)
    assert "average" not in shipped
    for k, v in run["average"]["depth_net"].items():
        expected = v.half() if v.is_floating_point() else v
        assert torch.equal(shipped["depth_net"][k], expected)
