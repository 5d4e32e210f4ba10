"""Write book/11_pseudo_rgbd_slam.ipynb: no outputs, nbformat 4.5, stable cell ids.

Run from anywhere: ``.venv/bin/python book/_build/make_ch11.py``. ``--check`` only compares. The
notebook is the generated artefact; edit this script, not the notebook.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402  (book/_build/nbgen.py: render() and main() shared by the chapters)

CH = nbgen.Chapter("11", "11_pseudo_rgbd_slam.ipynb")
md, code = CH.md, CH.code


md("""
# 11 · Pseudo-RGBD SLAM: learned depth inside a classical tracker

The paper's §4 (pipeline in Fig. 5) plugs SC-Depth into ORB-SLAM2's **RGB-D** mode: the
predicted depth plays the depth sensor, PoseNet's relative pose replaces the
constant-velocity guess (Eq. 11), and the tracker's geometric optimisation cleans up what
the networks get wrong. This chapter runs `scdepth_mini.slam`, a trimmed ORB-SLAM2-style
tracker, piece by piece and then whole:

* ORB features, a depth per keypoint and the **virtual right coordinate** $u_R = u - bf/d$;
* the **3-dof reprojection residual** (the paper's $E_{3D}$, Eq. 10) and its robust
  optimisation by **IRLS with a Huber kernel**;
* **initialisation at frame 0** from depth, against a monocular baseline that has to wait
  for parallax (§4.3, "advantages");
* runs with GT depth, learned depth with the motion model or the PoseNet prior, the
  checkpoint trained **without $L_G$**, and the monocular baseline — trajectories, tracked
  keypoints per frame (the paper's **Fig. 9** in miniature), and a comparison table in the
  spirit of **Tables 6 and 7**.
""")

code("""
%matplotlib inline
import os
import tempfile
import time
from pathlib import Path

FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import display
from tqdm.auto import tqdm

from scdepth_mini.data import DEFAULT_SIZES, render_sequence
from scdepth_mini.demo_model import shipped_checkpoint
from scdepth_mini.metrics.trajectory import ate_result
from scdepth_mini.pseudo_rgbd import MODEL_DEPTH_EDGE_RATIO, network_video, run_scene, tracker_config, trajectory_metrics
from scdepth_mini.slam import run_slam
from scdepth_mini.slam.frame import extract_orb, keypoint_depth, make_orb, right_coordinate
from scdepth_mini.slam.mono_vo import tracked_ate
from scdepth_mini.slam.optimize import CHI2_2DOF, CHI2_3DOF, chi2_of, huber_weight, optimize_pose, residuals
from scdepth_mini.slam.system import BASELINE_OF_MEDIAN, CLOSE_OF_BASELINE
from scdepth_mini.train import load_checkpoint
from scdepth_mini.viz import rerun_log
from scdepth_mini.viz import widgets as apps
from scdepth_mini.viz.plots import tracked_keypoints, trajectory_top_view
from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

torch.set_num_threads(2)
T_START = time.perf_counter()
print("fast mode:", FAST)
""")

md("""
## 1 · ORB features, depth per keypoint, and the virtual stereo camera

The video is a held-out corridor (seed 1000) at the SLAM's size, 128×416. ORB keypoints
come from OpenCV with ORB-SLAM2's pyramid (8 levels, factor 1.2); each keypoint's
`octave` sets its weight $1.2^{-2\\,\\text{octave}}$ (coarser level, less precise).

ORB-SLAM2's RGB-D mode turns a depth $d$ into the column where a **stereo** camera with
baseline $b$ would see the point in its right image: $u_R = u - bf/d$ with $bf = b\\cdot f_x$.
From then on RGB-D and stereo frames are handled by the same code. $u_R$ carries the depth
as a *disparity* $bf/d$, which is why the paper writes its third error term in inverse depth.
With predicted depth there is no physical baseline; `PseudoRGBDSLAM` sets
$b = 0.04\\times$ the first frame's median depth (and calls points nearer than $35\\,b$
"close"), so multiplying every depth map by a constant scales the trajectory and nothing else.
""")

code("""
FRAMES = 30 if FAST else 300
H, W = DEFAULT_SIZES["corridor"]
seq = render_sequence("corridor", FRAMES, H, W, seed=1000, progress=not FAST)
gt = np.linalg.inv(seq.T_w_c[0]) @ seq.T_w_c                 # frame 0 = world, as the tracker's
K = seq.K
feats = extract_orb(seq.images[0], make_orb(2000))
d0 = keypoint_depth(seq.depths[0], feats.uv)                  # (N,) nearest-pixel depth, 0 = none
bf = K[0, 0] * BASELINE_OF_MEDIAN * float(np.median(seq.depths[0]))
u_r = right_coordinate(feats.uv[:, 0], d0, bf)
print(f"frame 0: {len(feats)} ORB keypoints, {int((d0 > 0).sum())} with depth; octaves {np.bincount(feats.octave)}")
print(f"bf = {bf:.1f} px·m (baseline {bf / K[0, 0]:.3f} m), close points: d < {CLOSE_OF_BASELINE * bf / K[0, 0]:.1f} m")

fig, axes = plt.subplots(2, 1, figsize=(10, 5.2), layout="constrained")
axes[0].imshow(seq.images[0])
sc = axes[0].scatter(feats.uv[:, 0], feats.uv[:, 1], c=d0, s=4 + 3 * feats.octave, cmap="turbo_r")
fig.colorbar(sc, ax=axes[0], label="depth (m)")
axes[0].set_title("ORB keypoints of frame 0 (size = pyramid level), coloured by depth")
pick = np.flatnonzero(d0 > 0)[::12]
axes[1].imshow(seq.images[0])
for i in pick:
    axes[1].annotate("", (u_r[i], feats.uv[i, 1]), (feats.uv[i, 0], feats.uv[i, 1]),
                     arrowprops=dict(arrowstyle="->", color="yellow", lw=0.8))
axes[1].set_title("u → u_R = u − bf/d: near points shift far (large disparity), far points barely move")
for ax in axes:
    ax.set_axis_off()
plt.show()
""")

md("""
## 2 · The 3-dof residual and IRLS Huber

A map point $X_w$ seen in the current frame at $(u, v, u_R)$ is compared with its
projection under the pose $T_{cw}$: with $X_c = T_{cw}X_w = (X, Y, Z)$,

$$e = \\begin{pmatrix}u\\\\ v\\\\ u_R\\end{pmatrix} - \\begin{pmatrix} f_x X/Z + c_x\\\\ f_y Y/Z + c_y\\\\ f_x X/Z + c_x - bf/Z\\end{pmatrix},
\\qquad \\chi^2 = 1.2^{-2\\,\\text{octave}}\\,\\lVert e\\rVert^2 .$$

The first two rows are the paper's $E_{2D}$; the third makes it $E_{3D}$ (Eq. 10): a depth
that disagrees with the map costs as much as a pixel offset. A keypoint without depth gives
a 2-dof edge. ORB-SLAM2 minimises $\\sum\\rho(\\chi^2)$ with a **Huber** kernel on each
edge's whole $\\chi^2$ ($\\delta^2$ = 7.815 for 3 dof, 5.991 for 2 dof: the 95 % points of
$\\chi^2$). The library solves it as iteratively re-weighted least squares: each edge gets the
weight $\\min(1, \\delta/\\sqrt{\\chi^2})$ and Levenberg–Marquardt steps the pose; after each of
4 rounds every edge is re-classified (inlier iff $\\chi^2 \\le \\delta^2$), outliers sit out
the next round, and the last round drops the kernel.

The experiment below uses known ground truth: frame 0's keypoints back-projected with GT
depth are the map, their exact projections into frame 1 (plus 0.5 px noise) the
observations, and a fraction of them are replaced by wrong matches. The optimiser starts
from frame 0's pose (no motion). The library's `optimize_pose` with 4 rounds against 1
round (plain least squares, no kernel, no re-classification):
""")

code("""
fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
ok = d0 > 0
uv0, z0 = feats.uv[ok], d0[ok]
points_w = np.stack([(uv0[:, 0] - cx) * z0 / fx, (uv0[:, 1] - cy) * z0 / fy, z0], axis=1)   # (M,3), world = camera 0
inv_s2 = feats.inv_sigma2[ok]
T1_c_w = np.linalg.inv(gt[1])
p1 = points_w @ T1_c_w[:3, :3].T + T1_c_w[:3, 3]
uv1 = np.stack([fx * p1[:, 0] / p1[:, 2] + cx, fy * p1[:, 1] / p1[:, 2] + cy], axis=1)
ur1 = uv1[:, 0] - bf / p1[:, 2]


def pose_error(T_c_w):
    E = np.linalg.inv(T_c_w) @ T1_c_w                        # identity for the right pose
    return float(np.linalg.norm(E[:3, 3])), float(np.degrees(np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1))))


def robustness(outliers=0.3, noise_px=0.5, seed=0):
    rng = np.random.default_rng(seed)
    obs_uv = uv1 + rng.normal(0, noise_px, uv1.shape)
    obs_ur = ur1 + rng.normal(0, noise_px, ur1.shape)
    bad = rng.random(len(obs_uv)) < outliers
    jump = rng.uniform(10, 40, (bad.sum(), 1)) * rng.normal(size=(bad.sum(), 2))
    obs_uv[bad] += jump / np.linalg.norm(jump, axis=1, keepdims=True) * np.abs(jump[:, :1])
    obs_ur[bad] = obs_uv[bad, 0] - bf / p1[bad, 2] * rng.uniform(0.5, 2.0, bad.sum())
    robust = optimize_pose(np.eye(4), points_w, obs_uv, obs_ur, inv_s2, K, bf)
    plain = optimize_pose(np.eye(4), points_w, obs_uv, obs_ur, inv_s2, K, bf, rounds=1)
    e, _, _ = residuals(robust.T_c_w, points_w, obs_uv, obs_ur, K, bf)
    chi2 = chi2_of(e, inv_s2)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3), layout="constrained")
    bins = np.logspace(-3, 4, 60)
    axes[0].hist([chi2[~bad], chi2[bad]], bins=bins, stacked=True, color=["C0", "C3"], label=["true matches", "wrong matches"])
    axes[0].axvline(CHI2_3DOF, color="k", ls="--", label=f"δ² = {CHI2_3DOF}")
    axes[0].set(xscale="log", xlabel="χ² at the robust solution", ylabel="edges")
    axes[0].legend(fontsize=8)
    x = np.logspace(-2, 4, 200)
    axes[1].semilogx(x, huber_weight(x, np.full_like(x, CHI2_3DOF)), "C1")
    axes[1].set(xlabel="χ²", ylabel="IRLS weight", title="Huber weight min(1, δ/√χ²)")
    t_r, r_r = pose_error(robust.T_c_w)
    t_p, r_p = pose_error(plain.T_c_w)
    caught = (~robust.inlier & bad).sum() / max(bad.sum(), 1)
    fig.suptitle(f"{bad.mean():.0%} wrong matches: robust (4 rounds) error {100 * t_r:.1f} cm, {r_r:.2f}°, "
                 f"{caught:.0%} of wrong matches rejected  |  plain LS {100 * t_p:.1f} cm, {r_p:.2f}°", fontsize=9)
    return fig


print(f"{len(points_w)} edges; GT motion frame 0 → 1: {100 * np.linalg.norm(gt[1][:3, 3]):.1f} cm")
robust_widget = figure_app(robustness,
                                    outliers=widgets.FloatSlider(value=0.3, min=0.0, max=0.7, step=0.05, description="wrong"),
                                    noise_px=widgets.FloatSlider(value=0.5, min=0.0, max=3.0, step=0.25, description="noise px"))
display(robust_widget)
robust_widget.controls["outliers"].value = 0.5      # set once in code: half the matches wrong
""")

md("""
## 3 · Initialisation: depth at frame 0, or wait for parallax

With a depth map, frame 0 alone makes a map: one 3-D point per keypoint with depth, at
the identity pose. A monocular system knows no depth; it must wait until the camera has
moved enough for **triangulation** (here: a median ORB parallax of 5 px, then an essential
matrix), and the length of that first baseline is unobservable — it is set to 1, and every
later step inherits it. `slam.mono_vo` is such a baseline (no bundle adjustment, re-starts
with a *new* scale when lost).

Now the whole system on the video. The learned-depth runs need the networks' depth and
relative poses for every frame: `pseudo_rgbd.network_video` runs DepthNet on every frame and
PoseNet on batches of consecutive pairs.
""")

code("""
net = {}
for v in tqdm(("full", "no_lg"), desc="networks"):
    depth_net, pose_net, cfg = load_checkpoint(shipped_checkpoint("corridor", v))
    net[v] = network_video(depth_net, pose_net, seq.images, (cfg.height, cfg.width))   # batched PoseNet

d_net = net["full"].depths[0]
plain = keypoint_depth(d_net, feats.uv)                                   # ORB-SLAM2: every depth
kept = keypoint_depth(d_net, feats.uv, edge_ratio=MODEL_DEPTH_EDGE_RATIO)  # off depth edges only
edge = (plain > 0) & (kept == 0)
gt_kp = keypoint_depth(seq.depths[0], feats.uv)
valid = (plain > 0) & (gt_kp > 0)
s0 = np.median(gt_kp[valid] / plain[valid])                              # median scaling, as in chapter 09
rel_err = lambda sel: np.median(np.abs(s0 * plain[sel & valid] - gt_kp[sel & valid]) / gt_kp[sel & valid])
print(f"frame 0: {edge.sum()} of {len(feats)} keypoints sit on a depth edge of the network's depth "
      f"({edge.mean():.0%}); median relative depth error there {rel_err(edge):.1%}, elsewhere {rel_err(~edge):.1%}")
fig, ax = plt.subplots(figsize=(10, 2.8), layout="constrained")
ax.imshow(d_net, cmap="turbo_r")
ax.scatter(feats.uv[~edge, 0], feats.uv[~edge, 1], s=5, c="white", label="keeps its depth (3-dof)")
ax.scatter(feats.uv[edge, 0], feats.uv[edge, 1], s=7, c="black", label="on a depth edge: 2-dof")
ax.legend(loc="lower right", fontsize=8)
ax.set_title(f"network depth of frame 0 and its ORB keypoints (edge: max/min over 3×3 > {MODEL_DEPTH_EDGE_RATIO})")
ax.set_axis_off()
plt.show()
""")

md("""
### Depth at an edge belongs to nobody

ORB corners like occlusion boundaries, and there a network's depth — predicted at 64×224,
upsampled to 128×416, smooth by construction — is a blend of the near and the far surface.
A keypoint with such a depth gets a confident but wrong $u_R$. `pseudo_rgbd.tracker_config("model")`
therefore drops the depth of keypoints whose 3×3 neighbourhood spans a depth ratio above
`MODEL_DEPTH_EDGE_RATIO` (they stay in the optimisation as 2-dof edges); ground-truth runs keep
ORB-SLAM2's rule of using every depth. The runs below use it for learned depth, and the
full run compares it with the unfiltered tracker.
""")

code("""
RUNS = {                        # name: (depth maps, relative-pose prior or None = constant velocity, tracker settings)
    "GT depth, motion model": (seq.depths, None, tracker_config("gt")),
    "learned (full), motion model": (net["full"].depths, None, tracker_config("model")),
    "learned (full), PoseNet prior": (net["full"].depths, net["full"].rel_poses, tracker_config("model")),
    "learned (no L_G), PoseNet prior": (net["no_lg"].depths, net["no_lg"].rel_poses, tracker_config("model")),
}
if not FAST:
    RUNS["learned (no L_G), motion model"] = (net["no_lg"].depths, None, tracker_config("model"))
    RUNS["learned (full), PoseNet, no edge filter"] = (net["full"].depths, net["full"].rel_poses,
                                                      tracker_config("model", depth_edge_ratio=None))
results = {}
for name, (depths, prior, config) in tqdm(RUNS.items(), desc="SLAM runs"):
    results[name] = run_slam(seq.images, depths, K, prior, config=config)
mono = run_scene("corridor", "none", seq=seq)            # the monocular baseline (scale 1 from the first pair)
results["monocular baseline"] = mono.result
for name, r in results.items():
    print(f"{name:<34} initialised at frame {r.initialized_at}, tracked keypoints in frames 0-4: {r.tracked[:5].tolist()}")
""")

md("""
### The comparison table

ATE over the tracked frames, as % of the GT path, after SE(3) and Sim(3) alignment; for
the learned runs also PoseNet's chained trajectory alone (chapter 10), which the SLAM should
improve on. The monocular baseline's maps after a re-initialisation have a new scale, so its
ATE is given over all tracked frames and over its first map only. Every number is computed
here, on this run.
""")

code("""
rows = {}
for name, r in results.items():
    m = trajectory_metrics(gt, r.T_w_c)
    tracked = r.tracked[np.asarray(r.state) != "INIT"]
    rows[name] = dict(se3=m.get("ate_se3_pct", np.nan), sim3=m.get("ate_sim3_pct", np.nan),
                      tracked_frac=m["tracked_fraction"], init=r.initialized_at,
                      lost=sum(s == "LOST" for s in r.state), kp=float(np.mean(tracked)) if len(tracked) else 0.0,
                      fps=len(r.state) / float(np.sum(r.seconds)))
err, length = tracked_ate(gt, mono.result, "sim3", segment=0)
rows["monocular baseline"]["first_map_sim3"] = 100 * err / length
posenet_alone = {v: trajectory_metrics(gt, n.T_w_c)["ate_sim3_pct"] for v, n in net.items()}

print(f"corridor, {FRAMES} held-out frames, GT path {trajectory_metrics(gt, gt)['path_m']:.1f} m, ORB 2000 features")
print(f"{'run':<34}{'ATE se3 %':>10}{'ATE sim3 %':>11}{'tracked':>9}{'init':>6}{'LOST':>6}{'kp/frame':>10}{'fps':>7}")
for name, m in rows.items():
    print(f"{name:<34}{m['se3']:>10.2f}{m['sim3']:>11.2f}{m['tracked_frac']:>9.0%}{m['init']:>6}{m['lost']:>6}{m['kp']:>10.0f}{m['fps']:>7.1f}")
for v, a in posenet_alone.items():
    print(f"{'PoseNet alone (' + v + ')':<34}{'':>10}{a:>11.2f}")
print(f"{'monocular, first map only':<34}{'':>10}{rows['monocular baseline']['first_map_sim3']:>11.2f}")
""")

code("""
full, nolg = rows["learned (full), PoseNet prior"], rows["learned (no L_G), PoseNet prior"]
claims = [
    ("SLAM beats PoseNet alone (full, Sim(3))", full["sim3"] < posenet_alone["full"],
     f"{full['sim3']:.2f} % vs {posenet_alone['full']:.2f} % ({posenet_alone['full'] / full['sim3']:.1f}×)"),
    ("learned depth beats the monocular baseline (Sim(3))", full["sim3"] < rows["monocular baseline"]["sim3"],
     f"{full['sim3']:.2f} % vs {rows['monocular baseline']['sim3']:.2f} %"),
    ("initialised at frame 0 with depth, later without", full["init"] == 0 and rows["monocular baseline"]["init"] > 0,
     f"frame {full['init']} vs frame {rows['monocular baseline']['init']}"),
    ("more tracked keypoints than the monocular baseline", full["kp"] > rows["monocular baseline"]["kp"],
     f"{full['kp']:.0f} vs {rows['monocular baseline']['kp']:.0f} per frame"),
    ("full model beats no L_G (PoseNet prior, Sim(3))", full["sim3"] < nolg["sim3"],
     f"{full['sim3']:.2f} % vs {nolg['sim3']:.2f} %; LOST frames {full['lost']} vs {nolg['lost']}"),
    ("PoseNet prior beats the motion model (full)", full["sim3"] < rows["learned (full), motion model"]["sim3"],
     f"{full['sim3']:.2f} % vs {rows['learned (full), motion model']['sim3']:.2f} %"),
]
for what, holds, numbers in claims:
    print(f"{'holds   ' if holds else 'DOES NOT'}  {what}: {numbers}")
""")

md("""
The paper's Table 6 on KITTI seq. 09 / 10 ($t_{err}$ %, ATE m): SC-Depth alone 7.31 / 7.79 %
and 23.56 / 12.00 m; Pseudo-RGBD SLAM with the motion model 5.70 / 3.82 % and 13.22 / 5.96 m;
with PoseNet 5.08 / 4.32 % and 13.40 / 7.99 m; without $L_G$ 7.81 / 7.62 % and
34.15 / 9.02 m; with Monodepth2's depth tracking fails. Motion model and PoseNet prior are
close there, as they usually are here: a smoothly moving camera obeys constant velocity.
The no-$L_G$ checkpoint here is nowhere near Monodepth2's failure — chapter 09 showed that
both our checkpoints are fairly scale-consistent on these short, smooth videos — so expect a
difference in degree, not a collapse.

How much SLAM adds depends on how good PoseNet is. The shipped corridor pair are 800-step runs.
Trained longer on more layouts with the same objective (`scdepth-mini train --scene corridor
--size 64x224 --preset cpu-small --steps 1200 --lr 5e-4 --train-sequences 20 --ema 0.99`, about
8 minutes), the networks score AbsRel 0.123 on seed 1000 (chapter 09's benchmark recipe at 64×224 that day: 0.120),
and their PoseNet **alone** tracks the 300 frames of the SLAM benchmark's corridor video at 0.22 %
Sim(3) ATE — better than the Pseudo-RGBD SLAM with their depth (0.47 % with the PoseNet prior,
0.49 % with the motion model; with GT depth the SLAM reaches 0.27 %). That benchmark recipe's
networks behave the same (0.28 % alone, 0.43 % SLAM). On this smooth synthetic drive, whose kind
of motion every training layout shares, a well-trained PoseNet leaves the tracker little to
correct, and the learned depth's own errors then cost more than BA recovers. On KITTI, PoseNet's
errors are far larger (the table above), and that correction is what the paper measures.

### Trajectories (top view, Sim(3)-aligned)
""")

code("""
names = list(results)
fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.6), layout="constrained")
aligned = {}
for ax, name in zip(axes, names):
    T = results[name].T_w_c
    ok = np.isfinite(T).all(axis=(1, 2))
    aligned[name] = np.full_like(T, np.nan)
    aligned[name][ok] = ate_result(gt[ok], T[ok], "sim3").est_aligned
    trajectory_top_view(gt, aligned[name][ok], labels=("GT", "SLAM"), ax=ax)
    ax.set_title(f"{name}\\nATE {rows[name]['sim3']:.2f} % (sim3)", fontsize=8)
plt.show()
""")

md("""
### Tracked keypoints per frame: Fig. 9 in miniature

The paper's Fig. 9 counts the keypoints tracked in every frame of KITTI 09: about 800 for
Pseudo-RGBD SLAM against about 100 for monocular ORB-SLAM2, which also needs a while to
start. Depth gives every keypoint a 3-D point at once, so the map is dense from frame 0 and
new points come from every keyframe's depth rather than from triangulation.
""")

code("""
fig, ax = plt.subplots(figsize=(9, 3.2), layout="constrained")
for i, (name, r) in enumerate(results.items()):
    ax.plot(np.arange(len(r.tracked)), r.tracked, f"C{i}-", lw=1.2, label=name)
ax.set(xlabel="frame", ylabel="tracked keypoints", title="tracked map points per frame (2000 ORB features)")
ax.legend(fontsize=7, ncol=2)
plt.show()
display(tracked_keypoints(results["learned (full), PoseNet prior"].frames()))
""")

md("""
### 2000 or 8000 features (Table 7)

Table 7 of the paper finds 2K keypoints slightly *more* accurate than 8K on most KITTI
sequences (more keypoints, more outliers). One run with 8000 features, learned depth and the
PoseNet prior:
""")

code("""
r8k = run_slam(seq.images, net["full"].depths, K, net["full"].rel_poses, n_features=8000)
m8k = trajectory_metrics(gt, r8k.T_w_c)
r2k = results["learned (full), PoseNet prior"]
print(f"2000 features: ATE sim3 {rows['learned (full), PoseNet prior']['sim3']:.2f} %, {np.mean(r2k.tracked):.0f} tracked/frame, "
      f"{len(r2k.state) / r2k.seconds.sum():.1f} fps")
print(f"8000 features: ATE sim3 {m8k['ate_sim3_pct']:.2f} %, {np.mean(r8k.tracked):.0f} tracked/frame, "
      f"{len(r8k.state) / r8k.seconds.sum():.1f} fps")
print("paper, Table 7, seq. 09 (all frames, ATE m): 2K 13.40, 8K 17.16")
""")

md("""
## 4 · Scrub through a run

`viz.widgets.slam_scrubber`: the frame, its state and tracked/inlier counts, and the top
view up to that frame (learned depth, PoseNet prior, Sim(3)-aligned).
""")

code("""
best = "learned (full), PoseNet prior"
scrubber = apps.slam_scrubber(seq.images, results[best].frames(), aligned[best], gt)
display(scrubber)
scrubber.controls["frame"].value = FRAMES // 2     # set once in code
print(scrubber.label.value)
""")

md("""
## 5 · The map and the trajectory in 3-D (rerun)

`rerun_log.log_slam` draws the GT and estimated paths, the sparse map points, the keyframes
and the estimated camera on the `frame` timeline, with tracked/inlier counts as time series.
The learned-depth map lives in the network's unit; it is moved by the same Sim(3) as the
trajectory so that both sit on the GT path.
""")

code("""
res = results[best]
ok = np.isfinite(res.T_w_c).all(axis=(1, 2))
al = ate_result(gt[ok], res.T_w_c[ok], "sim3")
map_aligned = al.s * res.map_points @ al.R.T + al.t
rrd_path = Path(tempfile.mkdtemp()) / "ch11_slam.rrd"
rec = rerun_log.new_recording("scdepth-ch11", path=rrd_path,
                              blueprint=rerun_log.default_blueprint(images=False, masks=False, slam=True))
rerun_log.log_slam(rec, {"T_w_c_est": aligned[best], "T_w_c_gt": gt, "frames": res.frames(),
                         "map_points": map_aligned, "keyframes": list(res.keyframes),
                         "metrics": {k: round(float(v), 3) for k, v in rows[best].items()}})
rerun_log.close(rec)
print(f"{len(res.map_points)} map points, {len(res.keyframes)} keyframes -> {rrd_path} ({rrd_path.stat().st_size / 1e6:.1f} MB)")
rerun_log.notebook_viewer(rrd_path, width=960, height=540)
""")

md("""
> **Paper vs released code — the SLAM**
>
> * **ORB-SLAM2, trimmed.** Kept: ORB with 8 levels × 1.2, the virtual right coordinate,
>   initialisation from one depth frame, constant-velocity or caller-given pose prediction,
>   search by projection against the last frame (radius 15) and a local map of recent
>   keyframes (radius 3), pose-only optimisation with Huber (7.815 / 5.991), 4 rounds,
>   re-classification, keyframe rules, new points from depth, a windowed local BA at every
>   keyframe (with the older keyframes that see its points held fixed, as ORB-SLAM2 does);
>   on for network depth, off for ground-truth depth (`TrackerConfig.local_ba`;
>   `benchmarks/bench_slam.py` measures both). Dropped: loop closing,
>   relocalisation and the bag-of-words place recognition (the paper's Fig. 8 shows loop
>   closing matters on KITTI 05/09; our videos have no loops), the covisibility graph and
>   the separate local-mapping thread. A lost frame re-initialises from its own depth.
> * **The baseline $bf$ for predicted depth.** ORB-SLAM2's RGB-D mode reads `Camera.bf`
>   and `ThDepth` from its settings file, meant for a real sensor. Predicted depth has an
>   arbitrary unit, so a fixed $bf$ would weigh the depth row of the residual differently
>   for every checkpoint; we tie $b$ to the first frame's median depth (0.04 ×, close
>   points below 35 $b$, like ORB-SLAM2's KITTI settings relative to a typical KITTI depth).
> * **Depth edges.** ORB-SLAM2 uses the sensor depth of every keypoint. For network depth
>   we drop it where the 3×3 neighbourhood spans more than 5 % (`MODEL_DEPTH_EDGE_RATIO`):
>   `benchmarks/bench_slam.py` measures the tracker with and without it (README results).
> * **Eq. 10** writes the depth term as a difference of disparities; ORB-SLAM2 (and this
>   library) use $u_R$, i.e. disparity times $bf$, inside one χ² with the pixel terms.
> * **Eq. 11**: PoseNet's pose is used as the initial guess of the *tracking*, never as a
>   measurement; the optimised pose, not PoseNet's, becomes the next frame's reference.
> * **Dense fusion** in the paper uses InfiniTAMv3 with its tracker disabled; chapter 12
>   uses a small numpy TSDF instead.
""")

md("""
## Summary

* Pseudo-RGBD: each keypoint with (predicted) depth gets $u_R = u - bf/d$, and the pose is
  optimised on the 3-dof residual with IRLS Huber and outlier re-classification.
* Depth lets the map start at frame 0 with hundreds of points; the monocular baseline waits
  for parallax, tracks fewer points and fixes its scale once, from the first pair.
* The table above says, for this run, which of the paper's claims hold in miniature.

**Exercises:** `exercises/ch11_pseudo_rgbd.ipynb` (the virtual right coordinate, the 3-dof
residual, the IRLS Huber weights). Next, chapter 12 fuses depth and these poses into a mesh.
""")

code("""
print(f"chapter run time: {time.perf_counter() - T_START:.1f} s")
""")


TARGET, render = CH.target, CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
