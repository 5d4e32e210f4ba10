"""Rerun logging of whole runs: training curves, trajectories, SLAM runs, meshes; reading .rrd back.

Part of :mod:`scdepth_mini.viz.rerun_log` (which re-exports every name here); see its
docstring for the entity tree. Inputs are what train / slam / fusion produce, as arrays and
dicts: this module imports none of them.
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import rerun as rr

from scdepth_mini.metrics.trajectory import ATE_ALIGN, ate_result

FRAME, STEP = "frame", "step"
TRAJECTORY = "world/trajectory"
SLAM_WORLD, SLAM_PLOTS = "world/slam", "slam"
MESH = "world/mesh"
COLORS = {"gt": (40, 200, 80), "est": (255, 140, 20)}
_NAME = re.compile(r"^[A-Za-z0-9_\-]+$")


def _training_inputs(history, validation):
    """(list of per-step dicts, list of (step, metrics)) from any of the accepted forms."""
    if isinstance(history, Mapping) and "history" in history:  # checkpoint state or history.json
        validation = history.get("validation", ()) if validation is None else validation
        history = history["history"]
    elif hasattr(history, "history") and hasattr(history, "validation"):  # TrainResult
        validation = history.validation if validation is None else validation
        history = history.history
    if not isinstance(history, (list, tuple)) or not all(isinstance(h, Mapping) for h in history):
        raise ValueError("history: expected a list of {term: value} dicts (TrainResult.history), a "
                         f"TrainResult, or a dict with 'history', got {type(history).__name__}")
    return list(history), [(int(s), dict(m)) for s, m in (validation or ())]


def log_training(rec, history, validation=None) -> list[str]:
    """Whole training curves on the ``step`` timeline with ``send_columns``.

    history: TrainResult.history (one dict of loss terms per step, train.py's keys;
    entry i is step i + 1), a TrainResult, a checkpoint dict or history.json's dict (both
    carry "history" and "validation"). validation: [(step, {"abs_rel": .., "a1": ..}), ...].
    Returns the entity paths written (``curves/loss/<term>``, ``curves/val/<metric>``).
    """
    history, validation = _training_inputs(history, validation)
    written = []
    if history:
        steps = np.arange(1, len(history) + 1)
        for term in history[0]:
            values = np.array([h[term] for h in history], dtype=np.float64)
            rec.send_columns(f"curves/loss/{term}", indexes=[rr.TimeColumn(STEP, sequence=steps)],
                             columns=rr.Scalars.columns(scalars=values))
            written.append(f"curves/loss/{term}")
    if validation:
        steps = np.array([s for s, _ in validation])
        for metric in validation[0][1]:
            values = np.array([m[metric] for _, m in validation], dtype=np.float64)
            rec.send_columns(f"curves/val/{metric}", indexes=[rr.TimeColumn(STEP, sequence=steps)],
                             columns=rr.Scalars.columns(scalars=values))
            written.append(f"curves/val/{metric}")
    if not written:
        raise ValueError("history: expected at least one step or one validation, got none")
    return written


def _poses(name: str, T) -> np.ndarray:
    a = np.asarray(T.detach().cpu().numpy() if hasattr(T, "detach") else T, dtype=np.float64)
    if a.ndim != 3 or a.shape[1:] not in ((4, 4), (3, 4)) or len(a) < 1:
        raise ValueError(f"{name}: expected camera-to-world poses (N,4,4) or (N,3,4), got {a.shape}")
    if a.shape[1] == 3:
        a = np.concatenate([a, np.tile([[[0, 0, 0, 1.0]]], (len(a), 1, 1))], 1)
    return a


def log_trajectories(rec, gt=None, est=None, name: str = "est", align: str = "none") -> "np.ndarray | None":
    """GT and estimated camera paths as static LineStrips3D under ``world/trajectory``.

    gt, est: (N,4,4) or (N,3,4) camera-to-world poses (either may be None). align:
    "none", "se3" or "sim3" (Umeyama on the positions, needs gt of the same length) moves
    est onto gt first. Returns the est poses as drawn (N,4,4), or None without est.
    """
    if not _NAME.match(str(name)) or name == "gt":
        raise ValueError(f"name: expected letters, digits, _ or - (and not 'gt'), got {name!r}")
    if align not in ATE_ALIGN:
        raise ValueError(f"align: expected one of {ATE_ALIGN}, got {align!r}")
    if gt is not None:
        g = _poses("gt", gt)
        rec.log(f"{TRAJECTORY}/gt", rr.LineStrips3D([g[:, :3, 3]], colors=[COLORS["gt"]], labels=["GT"]), static=True)
    if est is None:
        return None
    e = _poses("est", est)
    if align != "none":
        if gt is None:
            raise ValueError(f"gt: expected GT poses to align est with align={align!r}, got None")
        e = ate_result(gt, e, align).est_aligned
    rec.log(f"{TRAJECTORY}/{name}", rr.LineStrips3D([e[:, :3, 3]], colors=[COLORS["est"]], labels=[name]), static=True)
    return e


def _slam_scalars(rec, frames: list) -> None:
    """tracked / inliers / seconds per frame, and a text line per state change or keyframe."""
    idx = np.array([int(f["frame"]) for f in frames])
    for key in ("tracked", "inliers", "seconds"):
        if all(key in f for f in frames):
            rec.send_columns(f"{SLAM_PLOTS}/{key}", indexes=[rr.TimeColumn(FRAME, sequence=idx)],
                             columns=rr.Scalars.columns(scalars=np.array([float(f[key]) for f in frames])))
    state = None
    for f in frames:
        notes = [f"state {f['state']}"] if f.get("state") != state else []
        notes += ["keyframe"] if f.get("keyframe") else []
        state = f.get("state")
        if notes:
            rec.set_time(FRAME, sequence=int(f["frame"]))
            level = rr.TextLogLevel.WARN if str(state).upper() == "LOST" else rr.TextLogLevel.INFO
            rec.log(f"{SLAM_PLOTS}/log", rr.TextLog(f"frame {f['frame']}: " + ", ".join(notes), level=level))


def log_slam(rec, run: Mapping, align: str = "none") -> None:
    """A SLAM run: trajectories, map points, keyframes, the estimated camera per frame, stats.

    run: {"T_w_c_est": (N,4,4), optional "T_w_c_gt": (N,4,4), "frames": [{"frame", "state",
    "tracked", "inliers", "keyframe", "seconds"}, ...], "map_points": (M,3), "keyframes":
    [frame indices], "metrics": {name: value}} (what ``scdepth-mini slam --out DIR`` writes;
    cli/viz.py reads such a folder). align: as in :func:`log_trajectories`.
    """
    if "T_w_c_est" not in run:
        raise ValueError(f"run: expected a 'T_w_c_est' entry (N,4,4), got keys {sorted(run)}")
    est = log_trajectories(rec, run.get("T_w_c_gt"), run["T_w_c_est"], "est", align)
    points = run.get("map_points")
    if points is not None and len(points):
        pts = np.asarray(points, np.float32).reshape(-1, 3)
        rec.log(f"{SLAM_WORLD}/map_points", rr.Points3D(pts, colors=[(180, 180, 255)], radii=rr.Radius.ui_points(1.5)),
                static=True)
    kf = [int(k) for k in run.get("keyframes") or [f["frame"] for f in run.get("frames", ()) if f.get("keyframe")]]
    if kf:
        if max(kf) >= len(est) or min(kf) < 0:
            raise ValueError(f"run['keyframes']: expected frame indices in [0, {len(est)}), got {min(kf)}..{max(kf)}")
        rec.log(f"{SLAM_WORLD}/keyframes", rr.Points3D(est[kf, :3, 3], colors=[(255, 60, 60)],
                                                       radii=rr.Radius.ui_points(5.0), labels=[f"KF {k}" for k in kf]), static=True)
    rec.send_columns(f"{SLAM_WORLD}/camera", indexes=[rr.TimeColumn(FRAME, sequence=np.arange(len(est)))],
                     columns=rr.Transform3D.columns(translation=est[:, :3, 3], mat3x3=est[:, :3, :3]))
    if run.get("frames"):
        _slam_scalars(rec, list(run["frames"]))
    if run.get("metrics"):
        text = "\n".join(f"{k}: {v}" for k, v in run["metrics"].items())
        rec.log(f"{SLAM_PLOTS}/metrics", rr.TextDocument(text), static=True)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit normals (V,3) of a triangle mesh (zero for unused vertices)."""
    tri = vertices[faces]  # (F,3,3)
    n_face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # (F,3), |n| = 2·area
    n = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(n, faces[:, k], n_face)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def log_mesh(rec, vertices, faces, colors=None, entity: str = MESH) -> None:
    """A triangle mesh (static): vertices (V,3) metres in the world frame, faces (F,3) int
    vertex indices, colors (V,3) uint8 or float in [0,1] (or None); normals are computed."""
    v = np.asarray(vertices, np.float32)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"vertices: expected (V,3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise ValueError(f"faces: expected integer (F,3), got {f.dtype} {f.shape}")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError(f"faces: expected vertex indices in [0, {len(v)}), got {f.min()}..{f.max()}")
    c = None
    if colors is not None:
        c = np.asarray(colors)
        if c.shape != v.shape:
            raise ValueError(f"colors: expected one RGB colour per vertex {v.shape}, got {c.shape}")
        c = c if c.dtype == np.uint8 else (np.clip(c, 0, 1) * 255 + 0.5).astype(np.uint8)
    rec.log(entity, rr.Mesh3D(vertex_positions=v, triangle_indices=f.astype(np.uint32),
                              vertex_normals=vertex_normals(v, f), vertex_colors=c), static=True)


def rrd_summary(path) -> dict:
    """What an .rrd file holds: {entity path: {"static": bool, "timelines": set, "rows": int,
    "components": set}} over the chunks of its first recording (the blueprint is not included)."""
    from rerun.chunk import RrdReader
    if not Path(path).is_file():
        raise ValueError(f"path: expected an existing .rrd file, got {str(path)!r}")
    out: dict = {}
    for chunk in RrdReader(str(path)).stream():
        e = out.setdefault(chunk.entity_path, {"static": True, "timelines": set(), "rows": 0, "components": set()})
        e["static"] &= bool(chunk.is_static)
        e["timelines"] |= set(chunk.timeline_names)
        e["rows"] += chunk.num_rows
        e["components"] |= {n for n in chunk.to_record_batch().schema.names if ":" in n}
    return out
