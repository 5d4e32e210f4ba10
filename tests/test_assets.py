"""scdepth_mini/assets: every shipped checkpoint loads, is small, and reproduces its record."""
import json
from pathlib import Path

import pytest

import scdepth_mini
from scdepth_mini.evaluate import evaluate_checkpoint
from scdepth_mini.train import load_checkpoint

ASSETS = Path(scdepth_mini.__file__).parent / "assets"
SHIPPED = sorted(ASSETS.glob("*.pt"))
EXPECTED = {"corridor_full", "corridor_no_lg", "room_full", "room_no_lg"}


def test_the_expected_checkpoints_are_shipped():
    assert EXPECTED <= {p.stem for p in SHIPPED}


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_checkpoint_reproduces_its_recorded_metrics(path):
    record = json.loads(path.with_suffix(".json").read_text())
    assert path.stat().st_size <= 5 * 2**20
    assert record["command"].startswith("scdepth-mini train") and record["steps"] > 0
    depth_net, pose_net, cfg = load_checkpoint(path)
    assert cfg.steps == record["steps"] and cfg.seed == record["seed"]
    assert (cfg.loss.w_geometry == 0) == ("--no-geometry" in record["command"])
    assert cfg.loss.use_self_mask == ("--no-self-mask" not in record["command"])
    ev = evaluate_checkpoint(path, frames=record["evaluation"]["frames"], seed=record["evaluation"]["seed"])
    assert abs(ev.errors["abs_rel"] - record["metrics"]["abs_rel"]) <= 1e-4
    assert ev.beats_flat, f"{path.stem}: AbsRel {ev.errors['abs_rel']:.4f} vs a flat map's {ev.flat_abs_rel:.4f}"


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_recorded_command_gives_the_checkpoints_config(path):
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from ship_checkpoints import command_config
    record = json.loads(path.with_suffix(".json").read_text())
    assert command_config(record["command"].split()) == load_checkpoint(path)[2].to_dict()
