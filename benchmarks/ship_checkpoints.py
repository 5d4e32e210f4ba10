"""Train the small checkpoints shipped in scdepth_mini/assets/ and record how they were made.

For each entry of CHECKPOINTS: run ``scdepth-mini train`` with the listed arguments, keep
only the network weights (stored as float16) and the config (no optimiser state: ≤ 5 MB),
evaluate with :func:`scdepth_mini.evaluate.evaluate_checkpoint` on a fixed held-out
sequence, and write ``assets/<name>.pt`` plus ``assets/<name>.json`` with the exact command,
seed, steps, evaluation settings and measured metrics. tests/test_assets.py re-evaluates
every shipped file and checks its recorded AbsRel.

Usage: python benchmarks/ship_checkpoints.py [NAME ...]   (default: all)
"""
from __future__ import annotations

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
# lr 5e-4 collapses the room run (depth saturates to a constant within ~150 steps); 1e-4 does not
CORRIDOR, ROOM = f"--scene corridor --size 64x224 {COMMON} --lr 5e-4", f"--scene room --size 128x160 {COMMON} --lr 1e-4"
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


def ship(name: str, args: str) -> dict:
    from scdepth_mini.evaluate import evaluate_checkpoint
    with tempfile.TemporaryDirectory() as tmp:
        cmd = ["scdepth-mini", "train", *shlex.split(args), "--out", tmp]
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "scdepth_mini", *cmd[1:]], check=True)
        minutes = (time.perf_counter() - t0) / 60
        state = torch.load(Path(tmp) / "last.pt", map_location="cpu", weights_only=False)
    state["optimizer"] = None  # keep the loss history (small) for the training-curve plots
    for net in ("depth_net", "pose_net"):  # float16 storage halves the file; loading casts back
        state[net] = {k: v.half() if v.is_floating_point() else v for k, v in state[net].items()}
    ASSETS.mkdir(parents=True, exist_ok=True)
    path = ASSETS / f"{name}.pt"
    torch.save(state, path)
    ev = evaluate_checkpoint(path, frames=EVAL["frames"], seed=EVAL["seed"])
    record = {"command": " ".join(cmd[:-2]) + " --out DIR", "seed": state["config"]["seed"],
              "steps": state["step"], "train_minutes": round(minutes, 2), "evaluation": EVAL,
              "metrics": ev.to_dict(), "size_mb": round(path.stat().st_size / 2**20, 2)}
    (ASSETS / f"{name}.json").write_text(json.dumps(record, indent=1) + "\n")
    print(name, json.dumps(record["metrics"]), flush=True)
    return record


def main(names: list[str]) -> None:
    torch.set_num_threads(2)
    unknown = sorted(set(names) - set(CHECKPOINTS))
    if unknown:
        raise SystemExit(f"unknown checkpoint names {unknown}; expected some of {sorted(CHECKPOINTS)}")
    for name in names or CHECKPOINTS:
        ship(name, CHECKPOINTS[name])


if __name__ == "__main__":
    main(sys.argv[1:])
