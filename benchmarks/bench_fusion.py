"""TSDF fusion on the synthetic scenes: accuracy against the true surfaces, speed, voxel counts.

Run from the repository root: ``python benchmarks/bench_fusion.py [--frames 300] [--every 3]``.
For the corridor and the room (seed 1000, held out from the shipped checkpoints) it renders
``--frames`` frames, fuses every ``--every``-th frame with GT poses and measures the
distance of the mesh vertices to the scene's true STATIC surfaces (the analytic primitives,
``data.raycast.surface_distance``), in voxels. Depth sources:

- ``gt``: the rendered z-depth at the scene's default size;
- ``learned_frame``: the shipped ``<scene>_full.pt`` DepthNet at its training size, each map
  scaled by its own median ratio to GT (static pixels within the fusion range);
- ``learned_global``: the same maps with ONE scale, the median of those per-frame ratios
  (SC-Depth's claim: the scale is consistent across frames).

Moving objects are masked out of every depth map (their pixels count as no measurement).
Writes outputs/bench/fusion.json. ``fusion_accuracy`` is the reusable part (e.g. SLAM poses).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from figures import write_figures  # noqa: E402  benchmarks/figures.py (the script's own folder)
from scdepth_mini.data import images_to_tensor, render_sequence  # noqa: E402
from scdepth_mini.data.raycast import surface_distance  # noqa: E402
from scdepth_mini.data.scenes import static_primitives  # noqa: E402
from scdepth_mini.fusion import TSDFVolume, frustum_bounds  # noqa: E402

SETTINGS = {"corridor": dict(voxel=0.2, max_depth=15.0), "room": dict(voxel=0.03, max_depth=None)}
SEED = 1000
MAX_POINTS = 200_000  # vertices measured per mesh (a fixed random subset beyond that)


def fusion_accuracy(seq, depths, T_w_c, voxel: float, frames=None, max_depth: "float | None" = None) -> dict:
    """Fuse ``depths`` with poses ``T_w_c`` and measure the mesh against ``seq``'s static surfaces.

    Args:
        seq: the rendered Sequence (scene, seed and motion masks are used).
        depths: (N,H,W) metres at the size of ``seq`` (GT, scaled network output, ...); the
            pixels of ``seq.motion_masks`` are dropped.
        T_w_c: (N,4,4) camera-to-world poses in the GT world frame (align SLAM poses first).
        voxel: voxel size, metres; frames: the indices fused (default all);
        max_depth: ignore depths beyond it, metres.
    Returns: dict of median / p90 vertex distance in voxels, fusion ms per frame, voxel counts.
    """
    if np.shape(depths) != seq.depths.shape:
        raise ValueError(f"depths: expected {seq.depths.shape} like seq.depths, got {np.shape(depths)}")
    frames = np.arange(len(depths)) if frames is None else np.asarray(frames)
    d = np.where(seq.motion_masks[frames], 0.0, depths[frames]).astype(np.float32)
    T, K = np.asarray(T_w_c, np.float64)[frames], seq.K
    lo, hi = frustum_bounds(d, K, T, max_depth, margin=5 * voxel)
    vol = TSDFVolume.from_bounds(lo, hi, voxel, color=False)
    t0 = time.perf_counter()
    for depth, T_i in zip(d, T):
        vol.integrate(depth, None, K, T_i, max_depth)
    ms = 1e3 * (time.perf_counter() - t0) / len(frames)
    mesh = vol.extract_mesh()
    pts = mesh.vertices
    if len(pts) > MAX_POINTS:
        pts = pts[np.random.default_rng(0).choice(len(pts), MAX_POINTS, replace=False)]
    dist = surface_distance(static_primitives(seq.scene, seq.seed), pts) / voxel
    return {"median_dist_vox": float(np.median(dist)), "p90_dist_vox": float(np.percentile(dist, 90)),
            "median_dist_m": float(np.median(dist)) * voxel,
            "fuse_ms_per_frame": ms, "voxels": int(np.prod(vol.shape)), "observed_voxels": vol.num_observed,
            "vertices": len(mesh.vertices), "frames_fused": len(frames)}


def learned_depths(seq, scene: str, max_depth: "float | None") -> tuple[np.ndarray, np.ndarray]:
    """(per-frame median-scaled, globally scaled) DepthNet depths (N,H,W) of ``seq`` (rendered at
    the checkpoint's size) from the shipped ``<scene>_full.pt``."""
    from scdepth_mini.inference import predict_depths
    from scdepth_mini.train import load_checkpoint
    depth_net, _, cfg = load_checkpoint(ROOT / "scdepth_mini" / "assets" / f"{scene}_full.pt")
    if (cfg.height, cfg.width) != seq.depths.shape[1:]:
        raise ValueError(f"seq: expected frames of {cfg.height}x{cfg.width} (the checkpoint's size), "
                         f"got {seq.depths.shape[1:]}")
    with torch.no_grad():
        pred = predict_depths(depth_net, images_to_tensor(seq.images))[:, 0].numpy()  # (N,H,W)
    valid = ~seq.motion_masks & (seq.depths <= (max_depth or np.inf))
    ratios = np.array([np.median(g[m] / p[m]) for g, p, m in zip(seq.depths, pred, valid)])
    return pred * ratios[:, None, None], pred * np.median(ratios)


def run_scene(scene: str, frames: int, every: int) -> dict:
    """Figures of one scene: GT depth at the default size, learned depth at the model's size."""
    from scdepth_mini.data import DEFAULT_SIZES
    from scdepth_mini.train import load_checkpoint
    s = SETTINGS[scene]
    idx = np.arange(0, frames, every)
    out = {}
    seq = render_sequence(scene, frames, *DEFAULT_SIZES[scene], seed=SEED)
    res = fusion_accuracy(seq, seq.depths, seq.T_w_c, s["voxel"], idx, s["max_depth"])
    out.update({f"{scene}_gt_{k}": v for k, v in res.items()})
    cfg = load_checkpoint(ROOT / "scdepth_mini" / "assets" / f"{scene}_full.pt")[2]
    if (cfg.height, cfg.width) != DEFAULT_SIZES[scene]:
        seq = render_sequence(scene, frames, cfg.height, cfg.width, seed=SEED)
        res = fusion_accuracy(seq, seq.depths, seq.T_w_c, s["voxel"], idx, s["max_depth"])
        out[f"{scene}_gt_model_size_median_dist_vox"] = res["median_dist_vox"]
    per_frame, global_scale = learned_depths(seq, scene, s["max_depth"])
    for name, depths in (("learned_frame", per_frame), ("learned_global", global_scale)):
        res = fusion_accuracy(seq, depths, seq.T_w_c, s["voxel"], idx, s["max_depth"])
        out[f"{scene}_{name}_median_dist_vox"] = res["median_dist_vox"]
        out[f"{scene}_{name}_p90_dist_vox"] = res["p90_dist_vox"]
        out[f"{scene}_{name}_median_dist_m"] = res["median_dist_m"]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--every", type=int, default=3, help="fuse every k-th frame")
    ap.add_argument("--out", type=Path, default=ROOT / "outputs" / "bench" / "fusion.json")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    figures = {}
    for scene in ("corridor", "room"):
        res = run_scene(scene, args.frames, args.every)
        for key, value in res.items():
            value = float(f"{value:.4g}") if isinstance(value, float) else value
            figures[key] = value
            print(f"{key:42s} {value}")
    units = {k: ("voxels" if "dist_vox" in k else "m" if k.endswith("_m") else "ms" if k.endswith("_ms_per_frame")
                 else "")
             for k in figures}
    figures["_meta"] = {
        "title": (f"TSDF fusion, {args.frames} frames rendered, 1 in {args.every} fused, GT poses; "
                  f"corridor {SETTINGS['corridor']['voxel']} m voxels ≤ {SETTINGS['corridor']['max_depth']} m, "
                  f"room {SETTINGS['room']['voxel']} m voxels; learned depth scaled per frame / globally"),
        "units": {k: u for k, u in units.items() if u},
        "targets": {f"{s}_gt_median_dist_vox": "≤ 1" for s in SETTINGS}}
    write_figures("fusion", figures, args.out)


if __name__ == "__main__":
    main()
