"""demo_model.py: the model demo with a shipped checkpoint and with a short fresh run."""
import json

import matplotlib.image
import pytest

from scdepth_mini.demo_model import run_model_demo, shipped_checkpoint


def test_model_demo_with_the_shipped_checkpoint(tmp_path):
    res = run_model_demo(tmp_path, scene="corridor", progress=False)
    record = json.loads(shipped_checkpoint("corridor").with_suffix(".json").read_text())
    assert abs(res.metrics["abs_rel"] - record["metrics"]["abs_rel"]) <= 1e-4  # the same evaluation
    for path in (res.depth_figure, res.curves_figure):
        assert matplotlib.image.imread(path).shape[2] in (3, 4)
    assert json.loads(res.metrics_path.read_text())["source"] == "shipped corridor_full.pt"


def test_model_demo_with_a_short_run(tmp_path):
    res = run_model_demo(tmp_path, scene="room", train_steps=2, progress=False)
    assert res.metrics["source"] == "trained now" and res.metrics["config"]["steps"] == 2
    assert 0 <= res.metrics["a1"] <= 1 and (tmp_path / "demo_run" / "last.pt").is_file()


def test_unknown_shipped_checkpoint():
    with pytest.raises(FileNotFoundError, match="no shipped checkpoint corridor_huge.pt"):
        shipped_checkpoint("corridor", "huge")
