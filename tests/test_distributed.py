"""distributed.py: a tiny training run in 2 CPU processes launched by torchrun (gloo)."""
import subprocess
import sys

import pytest
import torch

from scdepth_mini.distributed import World, shard, wrap
from scdepth_mini.train import load_checkpoint


def test_shard_and_single_process_wrap():
    assert shard([5, 6, 7, 8], World(rank=1, size=2)) == [6, 8]
    with pytest.raises(ValueError, match="batch_size: expected a multiple of the 2 processes, got 3"):
        shard([1, 2, 3], World(rank=0, size=2))
    net = torch.nn.Linear(2, 2)
    assert wrap(net, World(), torch.device("cpu")) is net


def test_torchrun_two_cpu_processes(tmp_path):
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           "-m", "scdepth_mini", "train", "--preset", "cpu-tiny", "--size", "64x96", "--steps", "2",
           "--batch-size", "2", "--out", str(tmp_path)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                         env={**__import__("os").environ, "OMP_NUM_THREADS": "1"})
    assert res.returncode == 0, res.stderr[-3000:]
    depth_net, _, cfg = load_checkpoint(tmp_path / "last.pt")
    assert cfg.steps == 2 and res.stdout.count("step 2:") == 1  # only rank 0 reports
