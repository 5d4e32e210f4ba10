"""Checkpoints that hold their config (layer 3): save, read, restore for resuming.

A checkpoint is one ``torch.save`` dict: format version, the TrainConfig as a dict, the
step, both networks' state_dicts, the optimiser state, the loss history and validations, and
(runs with ``TrainConfig.ema``) the weight average's state under ``"average"``: the networks
it averages are the ones trained on; :func:`inference_weights` picks the averaged ones.
"""
from __future__ import annotations

from pathlib import Path

import torch

VERSION = 1
RESUMABLE_CHANGES = {"steps", "val_every", "checkpoint_every", "device", "workers"}


def save(out_dir: Path, cfg, depth_net, pose_net, optimizer, step: int, history, validation,
         average=None) -> Path:
    """Write ``step_XXXXXX.pt`` and ``last.pt`` under out_dir; returns the step file's path.
    ``average``: the run's WeightAverage (None: the run has none)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    state = {"version": VERSION, "config": cfg.to_dict(), "step": step,
             "depth_net": depth_net.state_dict(), "pose_net": pose_net.state_dict(),
             "optimizer": None if optimizer is None else optimizer.state_dict(),
             "history": history, "validation": validation}
    if average is not None:
        state["average"] = average.state_dict()
    path = out_dir / f"step_{step:06d}.pt"
    torch.save(state, path)
    torch.save(state, out_dir / "last.pt")
    return path


def read(path) -> dict:
    """The raw checkpoint dict; a clear error for a missing or foreign file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint: no such file {path}")
    state = torch.load(path, map_location="cpu", weights_only=False)
    if not isinstance(state, dict) or state.get("version") != VERSION or "config" not in state:
        raise ValueError(f"checkpoint: {path} is not a scdepth_mini checkpoint (version {VERSION})")
    return state


def load_weights(net, weights, what: str, path) -> None:
    """``net.load_state_dict(weights)`` with an error naming the checkpoint and architecture."""
    try:
        net.load_state_dict(weights)
    except RuntimeError as e:  # missing/unexpected keys or shape mismatches
        first = str(e).splitlines()[1] if len(str(e).splitlines()) > 1 else str(e)
        raise ValueError(f"checkpoint: {path} does not match the requested {what} architecture "
                         f"({first.strip()})") from None


def inference_weights(state: dict) -> tuple[dict, dict]:
    """(DepthNet, PoseNet) state_dicts a checkpoint's model is: the weight average's when the
    run kept one, else the trained networks'."""
    source = state.get("average") or state
    return source["depth_net"], source["pose_net"]


def restore(path, cfg, depth_net, pose_net, optimizer, average=None):
    """Load a checkpoint into the given networks, optimiser and WeightAverage (None: the run
    has none) to continue training.

    Returns (step, history, validation). The checkpoint's config must equal ``cfg`` except
    for the fields in RESUMABLE_CHANGES, else a ValueError lists the differences.
    """
    state = read(path)
    # through the config class, so fields added since the checkpoint was written take their defaults
    saved, wanted = type(cfg).from_dict(state["config"]).to_dict(), cfg.to_dict()
    diff = sorted(k for k in wanted if k not in RESUMABLE_CHANGES and saved.get(k) != wanted[k])
    if diff:
        details = ", ".join(f"{k}: checkpoint {saved.get(k)!r} vs requested {wanted[k]!r}" for k in diff)
        raise ValueError(f"checkpoint: {path} was trained with another configuration ({details})")
    load_weights(depth_net, state["depth_net"], f"DepthNet({cfg.encoder!r})", path)
    load_weights(pose_net, state["pose_net"], f"PoseNet({cfg.pose_encoder!r})", path)
    if optimizer is not None and state["optimizer"] is not None:
        optimizer.load_state_dict(_regrouped(state["optimizer"], optimizer))
    if average is not None:
        if "average" not in state:
            raise ValueError(f"checkpoint: {path} holds no weight average to resume (TrainConfig.ema)")
        average.load_state_dict(state["average"])
    return state["step"], list(state["history"]), list(state["validation"])


def _regrouped(saved: dict, optimizer) -> dict:
    """A saved optimiser state with one parameter group (checkpoints written before PoseNet
    had its own learning rate) split into the optimiser's groups, in parameter order; the
    per-parameter moments carry over unchanged. Other states are returned as they are."""
    groups = optimizer.state_dict()["param_groups"]
    if len(saved["param_groups"]) != 1 or len(groups) == 1:
        return saved
    ids, start, split = saved["param_groups"][0]["params"], 0, []
    for group in groups:
        n = len(group["params"])
        split.append({**saved["param_groups"][0], "lr": group["lr"], "params": ids[start:start + n]})
        start += n
    return {"state": saved["state"], "param_groups": split}
