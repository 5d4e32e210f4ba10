"""Pseudo-RGBD SLAM on the synthetic scenes: GT depth, learned depth (full and no-L_G
checkpoints) with the motion model or PoseNet as the prior, PoseNet alone, the monocular
baseline, ORB 2000 vs 8000, throughput per stage, and TSDF with learned depth + SLAM poses.

Run from the repository root: ``python benchmarks/bench_slam.py [--frames 300] [--scenes room]``
(a subset of scenes replaces only their figures in the last outputs/bench/slam.json).
Held-out sequences (seed 1000), corridor 128×416 and room 128×160, plus the PoseNet/SLAM
ratio on 150-frame videos of seeds 1001-1003. Learned depth runs with the depth-edge filter
(pseudo_rgbd.MODEL_DEPTH_EDGE_RATIO) and local BA (MODEL_LOCAL_BA) and, for the full
checkpoint, also without each of them. ATE is
over the tracked frames, "% of the path" = RMSE / GT path length. Writes outputs/bench/slam.json.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from scdepth_mini.data import DEFAULT_SIZES, render_sequence  # noqa: E402
from scdepth_mini.demo_model import shipped_checkpoint  # noqa: E402
from scdepth_mini.inference import inference_rotations  # noqa: E402
from scdepth_mini.metrics.trajectory import umeyama_alignment  # noqa: E402
from scdepth_mini.pseudo_rgbd import network_video, run_scene, tracker_config, trajectory_metrics  # noqa: E402
from scdepth_mini.slam import run_slam  # noqa: E402
from scdepth_mini.train import load_checkpoint  # noqa: E402
from scdepth_mini.slam.mono_vo import tracked_ate  # noqa: E402
from bench_fusion import fusion_accuracy  # noqa: E402
from figures import previous_figures, write_figures  # noqa: E402

VOXEL = {"corridor": (0.2, 15.0), "room": (0.03, None)}  # (voxel m, max depth m), as bench_fusion


def slam_figures(scene, seq, depth, init, checkpoint=None, features=2000, tag=None,
                 config=None) -> "tuple[dict, object]":
    t0 = time.perf_counter()
    run = run_scene(scene, depth, init, seq=seq, checkpoint=checkpoint, n_features=features, config=config)
    r, m = run.result, run.metrics
    tag = tag or f"{depth}_{init}"
    out = {f"{tag}_ate_se3_pct": m.get("ate_se3_pct"), f"{tag}_ate_sim3_pct": m.get("ate_sim3_pct"),
           f"{tag}_lost": sum(s == "LOST" for s in r.state), f"{tag}_init_frame": int(r.initialized_at),
           f"{tag}_tracked": float(np.mean(r.tracked[np.asarray(r.state) != "INIT"])),
           f"{tag}_seconds": time.perf_counter() - t0}
    print(f"  {tag}: " + ", ".join(f"{k[len(tag) + 1:]} {v:.4g}" for k, v in out.items() if v is not None), flush=True)
    return out, run


def fusion_with_slam(seq, run, scene) -> dict:
    """TSDF of learned depth + SLAM poses, both mapped into the GT frame by one Sim(3)."""
    gt = np.linalg.inv(seq.T_w_c[0]) @ seq.T_w_c
    ok = np.isfinite(run.result.T_w_c).all(axis=(1, 2))
    R, t, s = umeyama_alignment(run.result.T_w_c[ok, :3, 3], gt[ok, :3, 3], with_scale=True)
    T = run.result.T_w_c.copy()
    T[:, :3, :3] = R @ T[:, :3, :3]
    T[:, :3, 3] = s * (T[:, :3, 3] @ R.T) + t
    T = seq.T_w_c[0] @ T  # back into the renderer's world
    voxel, max_depth = VOXEL[scene]
    frames = np.flatnonzero(ok)[::3]
    return fusion_accuracy(seq, s * run.depths, T, voxel, frames=frames, max_depth=max_depth)


def measure(scene: str, frames: int) -> dict:
    h, w = (128, 416) if scene == "corridor" else DEFAULT_SIZES[scene]
    seq = render_sequence(scene, frames, h, w, seed=1000)
    gt = np.linalg.inv(seq.T_w_c[0]) @ seq.T_w_c
    print(f"{scene} {h}x{w}, {frames} frames", flush=True)
    out, run = slam_figures(scene, seq, "gt", "motion")
    res = run.result
    out.update(gt_motion_fps=frames / float(res.seconds.sum()),
               gt_motion_extract_ms=1e3 * float(res.stage_seconds["extract"].mean()),
               gt_motion_track_ms=1e3 * float(res.stage_seconds["track"].mean()),
               path_m=run.metrics["path_m"])
    out.update(slam_figures(scene, seq, "gt", "motion", features=8000, tag="gt_motion_8000")[0])
    for variant in ("full", "no_lg"):
        ckpt = shipped_checkpoint(scene, variant)
        for init in ("motion", "posenet"):
            figs, run = slam_figures(scene, seq, "model", init, ckpt, tag=f"{variant}_{init}")
            out.update(figs)
        alone = out[f"{variant}_posenet_alone_ate_sim3_pct"] = trajectory_metrics(gt, run.posenet_T_w_c)["ate_sim3_pct"]
        out[f"{variant}_posenet_over_slam"] = alone / out[f"{variant}_posenet_ate_sim3_pct"]
        out[f"{variant}_posenet_over_slam_motion"] = alone / out[f"{variant}_motion_ate_sim3_pct"]
        if variant == "full":
            fus = fusion_with_slam(seq, run, scene)
            out["full_slam_tsdf_median_vox"] = fus["median_dist_vox"]
            for init in ("motion", "posenet"):  # without the depth-edge filter (ORB-SLAM2's keypoint depth)
                out.update(slam_figures(scene, seq, "model", init, ckpt, tag=f"full_{init}_no_edge_filter",
                                        config=tracker_config("model", depth_edge_ratio=None))[0])
                figs = slam_figures(scene, seq, "model", init, ckpt, tag=f"full_{init}_no_ba",  # without local BA
                                    config=tracker_config("model", local_ba=False))[0]
                figs[f"full_{init}_no_ba_posenet_over_slam"] = alone / figs[f"full_{init}_no_ba_ate_sim3_pct"]
                out.update(figs)
    figs, run = slam_figures(scene, seq, "none", "motion", tag="mono")
    err, length = tracked_ate(gt, run.result, align="sim3", segment=0)
    figs.update(mono_first_map_ate_sim3_pct=100 * err / length, mono_reinits=len(run.result.inits) - 1)
    out.update(figs)
    out.update(other_seeds(scene, (h, w)))
    return {f"{scene}_{k}": (round(v, 4) if isinstance(v, float) else v) for k, v in out.items() if v is not None}


def other_seeds(scene: str, size, seeds=(1001, 1002, 1003), frames: int = 150) -> dict:
    """PoseNet-alone / SLAM ATE ratios (full checkpoint, both priors) on shorter held-out videos
    of other seeds: how much the one 300-frame figure depends on its sequence."""
    depth_net, pose_net, cfg = load_checkpoint(shipped_checkpoint(scene, "full"))
    ratios: dict = {"motion": [], "posenet": []}
    for seed in seeds:  # one render and one network pass per seed, both priors on them
        seq = render_sequence(scene, frames, *size, seed=seed)
        net = network_video(depth_net, pose_net, seq.images, (cfg.height, cfg.width), 
                            rotations=inference_rotations(cfg, seq.images, seq.K), K=seq.K)
        gt = np.linalg.inv(seq.T_w_c[0]) @ seq.T_w_c
        alone = trajectory_metrics(gt, net.T_w_c)["ate_sim3_pct"]
        for init, prior in (("motion", None), ("posenet", net.rel_poses)):
            r = run_slam(seq.images, net.depths, seq.K, prior, config=tracker_config("model"))
            ratios[init].append(alone / trajectory_metrics(gt, r.T_w_c)["ate_sim3_pct"])
    out = {}
    for init, values in ratios.items():
        out[f"full_{init}_seeds_posenet_over_slam_min"] = float(min(values))
        out[f"full_{init}_seeds_posenet_over_slam_median"] = float(np.median(values))
        print(f"  seeds {seeds} x {frames} frames, {init}: PoseNet/SLAM ratios {np.round(values, 2).tolist()}", flush=True)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--scenes", default="corridor,room",
                        help="comma-separated; a subset replaces those scenes' figures in the last record")
    args = parser.parse_args()
    scenes = [s for s in args.scenes.split(",") if s]
    unknown = sorted(set(scenes) - {"corridor", "room"})
    if unknown or not scenes:
        parser.error(f"--scenes: expected corridor and/or room, got {args.scenes!r}")
    results = {k: v for k, v in previous_figures("slam").items() if not k.startswith(tuple(f"{s}_" for s in scenes))}
    for scene in scenes:
        results.update(measure(scene, args.frames))
    meta = {"title": "Pseudo-RGBD SLAM (300 held-out frames, seed 1000)",
            "units": {k: "%" for k in results if k.endswith("_pct")} | {k: "fps" for k in results if k.endswith("fps")},
            "targets": {"corridor_gt_motion_ate_se3_pct": "≤ 1", "room_gt_motion_ate_se3_pct": "≤ 1",
                        "corridor_gt_motion_lost": "0", "room_gt_motion_lost": "0",
                        "corridor_gt_motion_fps": "≥ 20", "corridor_full_posenet_over_slam": "≥ 3",
                        "room_full_posenet_over_slam": "≥ 3", "corridor_full_posenet_over_slam_motion": "≥ 3",
                        "room_full_posenet_over_slam_motion": "≥ 3"}}
    write_figures("slam", {**results, "_meta": meta}, args.out)


if __name__ == "__main__":
    main()
