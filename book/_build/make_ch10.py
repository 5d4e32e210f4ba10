"""Write book/10_visual_odometry.ipynb: no outputs, nbformat 4.5, stable cell ids.

Run from anywhere: ``.venv/bin/python book/_build/make_ch10.py``. ``--check`` only compares. The
notebook is the generated artefact; edit this script, not the notebook.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402  (book/_build/nbgen.py: render() and main() shared by the chapters)

CH = nbgen.Chapter("10", "10_visual_odometry.ipynb")
md, code = CH.md, CH.code


md("""
# 10 · Visual odometry from PoseNet, and how trajectories are scored

PoseNet (chapter 06) predicts the motion between two neighbouring frames. Multiply those
relative poses one after the other and you get a camera **trajectory**: visual odometry
with nothing but a network. This chapter builds that trajectory on a held-out corridor
video and scores it the ways the literature does:

* **ATE** (absolute trajectory error) after aligning the estimate with no transform, a
  rigid SE(3) or a similarity Sim(3) found by **Umeyama**'s method;
* **RPE** (relative pose error) over frame pairs;
* the **KITTI odometry** segment errors $t_{err}$ (%) and $r_{err}$ (°/100 m) of the paper's
  **Table 6** (§5.3), and why a trajectory at half scale scores ≈ 45 %, not 50 %;
* the older **5-frame snippet** protocol of SfMLearner-style pose tables;
* **scale drift**: does the scale of the chained trajectory stay put along the video?
  The full model against the one trained without $L_G$.

The paper's argument (§4, Eq. 11, Table 6) is that SC-Depth's scale-consistent training
makes its PoseNet a usable odometry on its own, and a good prior for SLAM (chapter 11).
""")

code("""
%matplotlib inline
import inspect
import os
import tempfile
import time
from pathlib import Path

FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import torch
import torch.nn.functional as F
from IPython.display import display
from tqdm.auto import tqdm

from scdepth_mini.data import render_sequence
from scdepth_mini.data.tensors import images_to_tensor, normalize
from scdepth_mini.demo_model import shipped_checkpoint
from scdepth_mini.geometry import pose_vec_to_mat
from scdepth_mini.metrics.odometry import kitti_odometry_errors, snippet_pose_error
from scdepth_mini.metrics.trajectory import ate, ate_result, rpe, umeyama_alignment
from scdepth_mini.pseudo_rgbd import chain, network_video
from scdepth_mini.slam import scale_drift
from scdepth_mini.train import load_checkpoint
from scdepth_mini.viz import rerun_log
from scdepth_mini.viz.plots import trajectory_top_view
from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

torch.set_num_threads(2)
T_START = time.perf_counter()
print("fast mode:", FAST)
""")

md("""
## 1 · Chaining PoseNet's relative poses

`PoseNet(tgt = frame i, src = frame i−1)` returns $T_{i-1\\,i}$, the pose of camera $i$ in
camera $i-1$'s frame (the `T_src_tgt` of chapter 02). With frame 0 as the world,

$$T_{w\\,i} = T_{w\\,i-1}\\; T_{i-1\\,i}, \\qquad T_{w\\,0} = I,$$

which is `pseudo_rgbd.chain`. Every error of every step is carried to the end: odometry
drifts. The networks are the shipped 800-step checkpoints (chapter 08), trained on other
corridor layouts; the video is a held-out layout (seed 1000), rendered at the networks'
training size. We run PoseNet on all consecutive pairs in batches: the library's
`network_video` calls it one pair at a time, which is slow on a CPU — the first cell checks
that both give the same poses.
""")

code("""
FRAMES = 40 if FAST else 300
nets = {v: load_checkpoint(shipped_checkpoint("corridor", v)) for v in ("full", "no_lg")}
cfg = nets["full"][2]
seq = render_sequence("corridor", FRAMES, cfg.height, cfg.width, seed=1000, progress=not FAST)
gt = np.linalg.inv(seq.T_w_c[0]) @ seq.T_w_c            # (N,4,4) GT relative to frame 0, like the estimate


@torch.no_grad()
def posenet_relative(pose_net, images, batch=32):
    \"\"\"(N,4,4) T_{i-1}_i from PoseNet on every consecutive pair of (N,H,W,3) uint8 images (entry 0 = I).\"\"\"
    x = normalize(images_to_tensor(images))               # (N,3,H,W) the release's normalised colours
    rel = np.tile(np.eye(4), (len(images), 1, 1))
    for a in range(1, len(images), batch):
        b = min(a + batch, len(images))
        rel[a:b] = pose_vec_to_mat(pose_net(x[a:b], x[a - 1:b - 1]).double()).numpy()
    return rel


rel = {v: posenet_relative(n[1], seq.images) for v, n in nets.items()}
est = {v: chain(r) for v, r in rel.items()}               # (N,4,4) chained T_w_c
check = network_video(nets["full"][0], nets["full"][1], seq.images[:3], (cfg.height, cfg.width))
print(f"batched vs library network_video, first 3 frames: max |ΔT| = {np.abs(check.T_w_c - est['full'][:3]).max():.2e}")
path = float(np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1).sum())
step = np.linalg.norm(rel["full"][1:, :3, 3], axis=1)
print(f"{FRAMES} frames, GT path {path:.1f} m; PoseNet's step length: median {np.median(step):.4f} network units "
      f"(GT {np.median(np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1)):.3f} m)")
""")

md("""
PoseNet's translations are in the network's own unit, tied to its depth unit (chapter 09:
one depth unit ≈ tens of metres here), so the raw chained trajectory is tiny. Plotted
as it comes out (left), it is a dot next to the GT; only after a **similarity** alignment
(right) can its shape be compared.
""")

code("""
fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), layout="constrained")
trajectory_top_view(gt, est["full"], labels=("GT", "PoseNet, as chained"), ax=axes[0])
axes[0].set_title("no alignment")
aligned = {v: ate_result(gt, e, "sim3").est_aligned for v, e in est.items()}
trajectory_top_view(gt, aligned["full"], labels=("GT", "PoseNet (full), Sim(3)-aligned"), ax=axes[1])
axes[1].plot(aligned["no_lg"][:, 0, 3], aligned["no_lg"][:, 2, 3], "C2-", lw=1, label="PoseNet (no L_G), Sim(3)")
axes[1].legend(fontsize=8)
axes[1].set_title("Sim(3) alignment (Umeyama)")
plt.show()
""")

md("""
## 2 · ATE and Umeyama alignment

The absolute trajectory error compares camera **positions** after moving the estimate onto
the ground truth: $\\mathrm{ATE} = \\sqrt{\\tfrac1N\\sum_i \\lVert p'_i - p^{G}_i\\rVert^2}$ (the
translation part of evo's `ape`). Which move is allowed is the whole question:

* `none` — as estimated (frame 0 is the world for both, so the starts coincide);
* `se3` — the best rotation and translation (evo `-a`);
* `sim3` — rotation, translation **and one scale** (evo `-as`). A monocular method cannot
  know the metric scale, so the paper (Table 6, "7-DoF optimization") scores monocular
  methods this way.

Umeyama (1991) solves $\\min_{s,R,t}\\sum_i\\lVert y_i - (sRx_i + t)\\rVert^2$ in closed form:
centre both point sets, take the SVD of their cross-covariance
$\\Sigma = \\tfrac1N\\sum (y_i-\\mu_y)(x_i-\\mu_x)^\\top = UDV^\\top$, set $R = USV^\\top$ with
$S = \\mathrm{diag}(1,1,\\pm1)$ (the sign keeps $\\det R = +1$), $s = \\mathrm{tr}(DS)/\\sigma_x^2$,
$t = \\mu_y - sR\\mu_x$. The library's version:
""")

code("""
src = inspect.getsource(umeyama_alignment)
print(src[src.index("    xs, ys"):])
""")

code("""
print(f"{'checkpoint':<10}{'ATE none':>11}{'ATE se3':>10}{'ATE sim3':>11}{'sim3 % path':>13}{'scale s':>10}")
for v, e in est.items():
    r = ate_result(gt, e, "sim3")
    print(f"{v:<10}{ate(gt, e, 'none'):>10.3f}m{ate(gt, e, 'se3'):>9.3f}m{r.rmse:>10.3f}m"
          f"{100 * r.rmse / path:>12.2f}%{r.s:>10.1f}")
""")

md("""
**Explore:** multiply the full model's trajectory by a scale $k$ and turn it by a yaw angle.
`none` sees everything, `se3` forgives the rotation but not the scale, and `sim3` forgives
both — it only measures the *shape*. The KITTI $t_{err}$ (next sections) with no alignment
reacts to the scale and not to the rotation (it compares relative motions).
""")

code("""
s_full = ate_result(gt, est["full"], "sim3").s
LENGTHS = tuple(round(path * f, 1) for f in (0.1, 0.2, 0.4))   # segment lengths for a short video (see §4)


def transformed(k, yaw_deg):
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    M = np.eye(4)
    M[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]          # a turn about the world's y (down) axis
    T = est["full"].copy()
    T[:, :3, 3] *= s_full * k                                # k = 1: metric scale from the Sim(3) fit
    return M @ T


def show_alignment(k=1.0, yaw_deg=0.0):
    T = transformed(k, yaw_deg)
    t_err, _ = kitti_odometry_errors(gt, T, "none", lengths=LENGTHS)
    fig, ax = plt.subplots(figsize=(5, 4))
    trajectory_top_view(gt, T, labels=("GT", f"estimate × {k:g}, yaw {yaw_deg:g}°"), ax=ax)
    ax.set_title(f"ATE none {ate(gt, T, 'none'):.2f} m | se3 {ate(gt, T, 'se3'):.2f} m | sim3 {ate(gt, T, 'sim3'):.2f} m\\n"
                 f"KITTI t_err (no alignment) {t_err:.1f} %", fontsize=9)
    return fig


align_widget = figure_app(show_alignment,
                                   k=widgets.FloatSlider(value=1.0, min=0.25, max=2.0, step=0.05, description="scale k"),
                                   yaw_deg=widgets.FloatSlider(value=0.0, min=-45, max=45, step=5, description="yaw °"))
display(align_widget)
align_widget.controls["k"].value = 0.5      # set once in code: half scale; sim3 does not notice
""")

md("""
## 3 · RPE: errors of relative motions

The relative pose error looks at pairs $(i, j=i+\\delta)$:
$E = (G_i^{-1}G_j)^{-1}(P_i^{-1}P_j)$, its translation $\\lVert t_E\\rVert$ and its rotation
angle. Small $\\delta$ measures local accuracy (frame-to-frame jitter), large $\\delta$ mixes
in drift. RPE does not align anything, so the translation part is only meaningful in
metric units: we pass the Sim(3)-aligned estimates (a similarity changes relative
translations by $s$ only). Pairs are non-overlapping (0, δ, 2δ, …) unless `all_pairs`.
""")

code("""
deltas = (1, 5, 10) if FAST else (1, 10, 50)
print(f"{'checkpoint':<10}" + "".join(f"{'δ=' + str(d) + ' trans':>14}{'rot':>8}" for d in deltas))
for v, e in aligned.items():
    row = [rpe(gt, e, d, all_pairs=True) for d in deltas]
    print(f"{v:<10}" + "".join(f"{r.trans_rmse:>13.3f}m{r.rot_rmse_deg:>7.2f}°" for r in row))
""")

md("""
## 4 · KITTI segment errors, and the 45 % puzzle

The KITTI devkit (the $t_{err}$, $r_{err}$ columns of Table 6) cuts the GT path into
segments: from every 10th frame, for each length $L \\in \\{100, \\dots, 800\\}$ m, the segment
ends at the first frame whose travelled distance exceeds $L$. For each segment it compares
relative motions, $E = (P_f^{-1}P_l)^{-1}(G_f^{-1}G_l)$, and averages
$\\lVert t_E\\rVert/L$ (in %) and $\\angle R_E / L$ (in °/100 m) over all segments.
SC-Depth's evaluation first re-expresses both trajectories relative to frame 0 and then
aligns (`scale`: least squares $\\sum x\\cdot y/\\sum x^2$; `7dof`: Umeyama Sim(3)). Because
$E$ compares *relative* motions, an SE(3) alignment cannot change it; only scale does.

A pure scale of 0.5 (right rotations, every translation halved) sounds like a 50 % error.
It is 50 % only on a straight line. $E$'s translation is half the segment's **chord**
(start to end, straight through), but it is divided by the **path length** $L$. On a curve
the chord is shorter than the path, so the error is smaller: on a circle of radius 250 m,
pooled over all KITTI segments, about 45 %. Our corridor is far shorter than 100 m per
segment, so for it we pass `lengths=` at 10/20/40 % of the path (the library refuses
lengths that give no segment, rather than dividing by zero).
""")

code("""
def circle(n, r):
    \"\"\"n poses 1 m of arc apart on a circle of radius r (x-z plane), looking along the path.\"\"\"
    a = np.arange(n) / r
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3], T[:, 2, 3] = r * np.sin(a), r * (1 - np.cos(a))
    c, s = np.cos(a), np.sin(a)
    T[:, 0, 0], T[:, 0, 2], T[:, 2, 0], T[:, 2, 2] = c, s, -s, c
    return T


def straight(n):
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 2, 3] = np.arange(n)
    return T


def half(T):
    out = T.copy()
    out[:, :3, 3] *= 0.5
    return out


for name, T in (("straight line, 1000 m", straight(1001)), ("circle r = 250 m, 1000 m", circle(1001, 250.0))):
    res = kitti_odometry_errors(T, half(T))
    print(f"{name:<26} scale 0.5: t_err {res.t_err_percent:.2f} %, r_err {res.r_err_deg_per_100m:.4f} °/100m "
          f"over {res.num_segments} segments;  with 'scale' alignment: {kitti_odometry_errors(T, half(T), 'scale').t_err_percent:.1e} %")
try:
    kitti_odometry_errors(gt, est["full"])
except ValueError as err:
    print("\\ncorridor with the devkit's 100..800 m:", err)
""")

code("""
print(f"corridor, segment lengths {LENGTHS} m")
print(f"{'checkpoint':<10}{'align':>7}{'t_err %':>10}{'r_err °/100m':>14}{'segments':>10}")
kitti = {}
for v, e in est.items():
    for align in ("none", "scale", "7dof"):
        k = kitti[v, align] = kitti_odometry_errors(gt, e, align, lengths=LENGTHS)
        print(f"{v:<10}{align:>7}{k.t_err_percent:>10.2f}{k.r_err_deg_per_100m:>14.2f}{k.num_segments:>10}")
print("paper, Table 6, KITTI seq. 09 (7-DoF): SC-Depth t_err 7.31 %, r_err 3.05 °/100m; w/o L_G 12.43 %, 4.65 °/100m")
""")

md("""
Without alignment $t_{err}$ is ≈ 100 %: the network's unit is not a metre, so its
translations are almost zero in metres. One global scale (`scale`, `7dof`) is all a
monocular method needs — *if* its scale is consistent along the video.

## 5 · The 5-frame snippet protocol

Older pose tables (SfMLearner and its followers) score 5-frame snippets: for each window
of 5 frames, both are expressed relative to the window's first frame, the prediction gets
its **own** least-squares scale $s=\\sum g\\cdot p/\\sum p^2$, and ATE $=\\lVert g - s\\,p\\rVert_F/5$
(note: the square root of the sum over 5, not an RMSE); RE is the mean rotation error.
A new scale per snippet forgives exactly the failure SC-Depth is about: a network whose
scale wanders along the video scores as well as a consistent one. This is why the IJCV
paper reports full-sequence KITTI errors (Table 6) instead.
""")

code("""
snips = {v: [snippet_pose_error(gt[i:i + 5], e[i:i + 5]) for i in range(0, FRAMES - 4)] for v, e in est.items()}
for v, rows in snips.items():
    scales = np.array([r.scale for r in rows])
    print(f"{v:<6} 5-frame ATE {np.mean([r.ate for r in rows]):.4f} m, RE {np.mean([r.re for r in rows]):.5f} rad "
          f"over {len(rows)} snippets; per-snippet scales: median {np.median(scales):.1f}, "
          f"std/median {scales.std() / np.median(scales):.3f}")
""")

md("""
## 6 · Scale drift: the full model vs no $L_G$

`scale_drift` divides the estimated by the GT displacement over consecutive windows of
frames: a flat line at any height means a consistent scale. The spread
$\\max/\\min$ of those ratios and the drift (last over first) summarise it. The paper's claim
(§3.3 and Table 6, 7.31 % vs 12.43 %) is that $L_G$ keeps this line flatter.
""")

code("""
window = 5 if FAST else 10
fig, ax = plt.subplots(figsize=(8, 3))
drift = {}
for v, e in est.items():
    d = drift[v] = scale_drift(gt, e, step=window)
    ax.plot(d.start, d.ratio / np.median(d.ratio), "o-", ms=3,
            label=f"{v}: spread {d.spread:.2f}, drift {d.drift:.2f}, KITTI t_err (7dof) {kitti[v, '7dof'].t_err_percent:.1f} %")
ax.axhline(1, color="gray", lw=0.8)
ax.set(xlabel="first frame of the window", ylabel="scale / median", title=f"PoseNet scale along the video ({window}-frame windows)")
ax.legend(fontsize=8)
plt.show()
better = drift["full"].spread < drift["no_lg"].spread
print(f"spread full {drift['full'].spread:.3f} vs no_lg {drift['no_lg'].spread:.3f}: "
      + ("the full model's scale is steadier here." if better else "the no-L_G model is NOT worse here (this claim does not reproduce on this video)."))
""")

md("""
## 7 · In 3-D (rerun)

The GT path and both Sim(3)-aligned PoseNet trajectories as line strips
(`rerun_log.log_trajectories`); rotate the view to see the vertical drift that the top
view hides.
""")

code("""
rrd_path = Path(tempfile.mkdtemp()) / "ch10_trajectories.rrd"
rec = rerun_log.new_recording("scdepth-ch10", path=rrd_path,
                              blueprint=rerun_log.default_blueprint(images=False, masks=False))
rerun_log.log_trajectories(rec, gt, est["full"], name="posenet_full", align="sim3")
rerun_log.log_trajectories(rec, None, aligned["no_lg"], name="posenet_no_lg")
rerun_log.close(rec)
print(f"wrote {rrd_path} ({rrd_path.stat().st_size / 1e3:.0f} kB)")
rerun_log.notebook_viewer(rrd_path, width=960, height=480)
""")

md("""
> **Paper vs released code — odometry evaluation**
>
> * **Alignment:** the paper's Table 6 says monocular methods are aligned "by 7-DoF
>   optimization"; the released KITTI script first re-expresses both trajectories relative
>   to frame 0 and then aligns — `kitti_odometry_errors(..., "7dof")` does both. Its
>   `scale` option (one least-squares factor, no rotation) is what many monodepth-style
>   scripts use; numbers from the two are not interchangeable.
> * **ATE in Table 6** is the RMSE in metres after that alignment (evo `ape -as`); the
>   5-frame "ATE" of older tables is a different quantity (per-snippet scale, divided by 5,
>   not an RMSE).
> * **Segment lengths:** the devkit's 100–800 m need kilometre-long drives; on our short
>   synthetic corridor we pass shorter lengths, so $t_{err}$ here is not comparable to
>   KITTI's in absolute terms, only between our own runs.
> * **PoseNet at inference:** the release runs PoseNet on each (target, source) pair; we
>   batch the pairs (identical poses, checked above).
""")

md("""
## Summary

* Chaining PoseNet's $T_{i-1\\,i}$ gives a trajectory in the network's unit; only a Sim(3)
  alignment (Umeyama) makes it comparable with metres.
* ATE (none / se3 / sim3) measures positions after an allowed transform; RPE measures
  relative motions; KITTI's $t_{err}$ divides a segment's end-point error by its *path*
  length, so half scale on a curve gives ≈ 45 %, on a straight line just over 50 %.
* Per-snippet scaling (the 5-frame protocol) hides scale drift; whole-sequence errors and
  `scale_drift` expose it.

**Exercises:** `exercises/ch10_odometry.ipynb` (Umeyama alignment, ATE, one KITTI segment
error). Next, chapter 11 feeds these poses and the predicted depth into a Pseudo-RGBD SLAM.
""")

code("""
print(f"chapter run time: {time.perf_counter() - T_START:.1f} s")
""")


TARGET, render = CH.target, CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
