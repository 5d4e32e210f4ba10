"""Train the small checkpoints shipped in scdepth_mini/assets/ and record how they were made.

For each entry of CHECKPOINTS: run ``scdepth-mini train`` with the listed arguments, keep
only the network weights (stored as float16) and the config (no optimiser state: ≤ 5 MB),
evaluate with :func:`scdepth_mini.evaluate.evaluate_checkpoint` on a fixed held-out
sequence, and write ``assets/<name>.pt`` plus ``assets/<name>.json`` with the exact command,
seed, steps, evaluation settings and measured metrics. tests/test_assets.py re-evaluates
every shipped file and checks its recorded AbsRel.

Usage: python benchmarks/ship_checkpoints.py [NAME ...] [--run NAME=DIR] [--metrics-only]   (default: all)
--run ships a finished run of NAME's exact command (checked against its config) instead of training;
--metrics-only re-evaluates the shipped files and rewrites the metrics in their JSON.
"""
from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
ASSETS = ROOT / "scdepth_mini" / "assets"
EVAL = {"frames": 40, "seed": 1000}
COMMON = "--preset cpu-small --steps 800 --seed 0"
# lr 5e-4 collapses the room run (depth saturates to a constant within ~150 steps); 1e-4 does not.
# The room camera moves 3 cm and turns up to 2.7° a frame. With sources one frame away a
# constant depth explains a pair nearly as well as the true one (photometric loss 0.0191 vs
# 0.0183 with GT poses) and runs learn no depth (AbsRel no better than a constant map). Sources
# 6 frames (~18 cm) away carry the signal once the turn between them is removed (WR, Table 4):
# with the renderer's rotation (what a phone's gyroscope would give) the run learns; ORB
# rotations at 128×160 are 1.1° (median) / 4.1° (p90) off at that offset: before the content
# masks such a run collapsed to a constant depth; with them (`--rectify orb`, same command
# otherwise) it stayed constant for 600 steps and then reached AbsRel 0.096 by step 800 (one
# seed; without WR at all the run stays at the constant map's 0.1288 for all 800 steps).
# Why the corridor pair is not trained longer: better-trained networks make PoseNet alone beat the
# Pseudo-RGBD SLAM on bench_slam.py's corridor video, the SLAM chapter's setting (measured
# 2026-12-18, 300 held-out frames, Sim(3) ATE; this command's networks: PoseNet alone 2.98 %, SLAM
# with their depth 0.64 % (PoseNet prior) / 0.68 % (motion model), seed 1000 AbsRel 0.1667):
# - the same objective, --steps 1200 --train-sequences 20 --ema 0.99: alone 0.22 %, SLAM 0.47 % /
#   0.49 %, AbsRel 0.1233;
# - long_corridor.py's recipe of that day (also two loss scales, PoseNet lr 2e-3, pose cycle 0.5;
#   64x224, 1200 steps): alone 0.28 %, SLAM 0.43 % / 0.39 %, AbsRel 0.1203 (no L_G: 0.1358).
#   Its 96x320 pyramid recipes since (AbsRel 0.0986; without the auto-mask 0.1004) were not tried here.
# Chapter 11 says so; which networks the course should ship is open (issue 3's notes).
CORRIDOR = f"--scene corridor --size 64x224 {COMMON} --lr 5e-4"
ROOM = f"--scene room --size 128x160 {COMMON} --lr 1e-4 --offset 6 --rectify gt"
# "no_lg" drops L_G and with it M_s, which is computed from L_G's D_diff (the paper: "simply
# derived from L_G"). Keeping the non-detached M_s without L_G lets the photometric term fall by
# making the depths inconsistent (D_diff -> 1, M_s -> 0): such a run collapses within ~150 steps.
NO_LG = "--no-geometry --no-self-mask"
CHECKPOINTS = {
    "corridor_full": CORRIDOR,
    "corridor_no_lg": f"{CORRIDOR} {NO_LG}",
    "room_full": ROOM,
    "room_no_lg": f"{ROOM} {NO_LG}",
}


def ship(name: str, args: str, run_dir: "Path | None" = None) -> dict:
    """Train ``name`` with its command (or take ``run_dir``'s last.pt, which must hold exactly
    the config that command gives), store it under assets/ and record its metrics."""
    cmd = ["scdepth-mini", "train", *shlex.split(args), "--out", "DIR"]
    if run_dir is None:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "scdepth_mini", *cmd[1:-1], tmp], check=True)
            minutes = (time.perf_counter() - t0) / 60
            state = torch.load(Path(tmp) / "last.pt", map_location="cpu", weights_only=False)
    else:
        state = torch.load(Path(run_dir) / "last.pt", map_location="cpu", weights_only=False)
        expected = command_config(cmd)
        if state["config"] != expected:
            diff = {k: (state["config"].get(k), v) for k, v in expected.items() if state["config"].get(k) != v}
            raise SystemExit(f"{run_dir}: its config is not the one `{' '.join(cmd)}` gives: {diff}")
        minutes = json.loads((Path(run_dir) / "history.json").read_text())["seconds"] / 60  # the training loop
    state["optimizer"] = None  # keep the loss history (small) for the training-curve plots
    from scdepth_mini.checkpoint import inference_weights  # a run with TrainConfig.ema ships its average
    state["depth_net"], state["pose_net"] = inference_weights(state)
    state.pop("average", None)
    for net in ("depth_net", "pose_net"):  # float16 storage halves the file; loading casts back
        state[net] = {k: v.half() if v.is_floating_point() else v for k, v in state[net].items()}
    ASSETS.mkdir(parents=True, exist_ok=True)
    path = ASSETS / f"{name}.pt"
    torch.save(state, path)
    record = {"command": " ".join(cmd), "seed": state["config"]["seed"], "steps": state["step"],
              "train_minutes": round(minutes, 2), "evaluation": EVAL, "size_mb": round(path.stat().st_size / 2**20, 2)}
    return record_metrics(name, record)


def record_metrics(name: str, record: dict) -> dict:
    """Evaluate assets/<name>.pt on the fixed held-out sequence and write assets/<name>.json."""
    from scdepth_mini.evaluate import evaluate_checkpoint
    ev = evaluate_checkpoint(ASSETS / f"{name}.pt", frames=EVAL["frames"], seed=EVAL["seed"])
    record = {**record, "metrics": ev.to_dict()}
    (ASSETS / f"{name}.json").write_text(json.dumps(record, indent=1) + "\n")
    print(name, json.dumps(record["metrics"]), flush=True)
    return record


def command_config(cmd: "list[str]") -> dict:
    """The TrainConfig (as a dict) that ``scdepth-mini train ...`` would run."""
    from scdepth_mini.cli import build_parser
    from scdepth_mini.cli.core import _train_config
    return _train_config(build_parser().parse_args(cmd[1:])).to_dict()


def main(argv: "list[str] | None" = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("names", nargs="*", help=f"default: all of {sorted(CHECKPOINTS)}")
    parser.add_argument("--run", action="append", default=[], metavar="NAME=DIR",
                        help="ship DIR/last.pt (a finished run of NAME's exact command) instead of training")
    parser.add_argument("--metrics-only", action="store_true",
                        help="re-evaluate the shipped files and rewrite only the metrics in their JSON")
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    runs = dict(r.split("=", 1) for r in args.run)
    names = args.names or sorted(runs) or list(CHECKPOINTS)
    unknown = sorted(set(names) - set(CHECKPOINTS))
    if unknown:
        raise SystemExit(f"unknown checkpoint names {unknown}; expected some of {sorted(CHECKPOINTS)}")
    for name in names:
        if args.metrics_only:
            old = json.loads((ASSETS / f"{name}.json").read_text())
            record_metrics(name, {k: v for k, v in old.items() if k != "metrics"})
        else:
            ship(name, CHECKPOINTS[name], runs.get(name))


if __name__ == "__main__":
    main()
