"""Write book/09_evaluation_and_ablation.ipynb: no outputs, nbformat 4.5, stable cell ids.

Run from anywhere: ``.venv/bin/python book/_build/make_ch09.py``. ``--check`` only compares. The
notebook is the generated artefact; edit this script, not the notebook.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402  (book/_build/nbgen.py: render() and main() shared by the chapters)

CH = nbgen.Chapter("09", "09_evaluation_and_ablation.ipynb")
md, code = CH.md, CH.code



md("""
# 09 · Evaluation and the ablation

How good is the depth, and is it **scale-consistent**? This chapter evaluates the shipped
checkpoints the way the paper does and then asks the paper's central question in miniature:

* **depth errors** (paper §5.2, Table 1): AbsRel, SqRel, RMSE, RMSE log, δ1..δ3 with the
  release's protocol — and why every monocular number is **median-scaled** per image;
* **scale consistency over a video**: the per-frame median-scaling ratios, and the paper's
  **Table 5** depth-consistency test (register one frame's back-projected depth onto the
  next; fitness, RMSE, #correspondences) — the full model vs the model trained without $L_G$;
* **Table 2 in miniature**: the loss/mask ablation, with an honest account of which of the
  paper's claims reproduce at this tiny scale.
""")

code("""
%matplotlib inline
import json
import os
import time
from dataclasses import replace
from pathlib import Path

FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import display
from tqdm.auto import tqdm

from scdepth_mini.data import METRIC_DATASET, images_to_tensor, render_sequence
from scdepth_mini.demo_model import ASSETS, shipped_checkpoint
from scdepth_mini.evaluate import evaluate_networks, video_consistency
from scdepth_mini.metrics import depth_consistency, depth_errors, scale_consistency
from scdepth_mini.objective import TABLE2_VARIANTS
from scdepth_mini.inference import predict_depths
from scdepth_mini.train import TrainConfig, load_checkpoint, train
from scdepth_mini.viz import image_grid
from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

torch.set_num_threads(2)
T_START = time.perf_counter()
REPO = Path(ASSETS).resolve().parents[1]          # the repository root (benchmarks/ lives there)
print("fast mode:", FAST)
""")

md("""
## 1 · Depth errors, the paper protocol and median scaling

A monocular network learns depth only up to one unknown global scale, so the evaluation
multiplies each predicted map by $\\operatorname{median}(D_{gt}) / \\operatorname{median}(D_{pred})$
before computing the errors. The release's published-table script (`protocol="paper"`)
resizes the prediction to the GT size through inverse depth, keeps pixels with
$10^{-3} < D_{gt} < 80$ m inside the Garg crop (KITTI; our corridor imitates it),
median-scales and *then* clamps to $[10^{-3}, 80]$. The held-out video is a layout the
networks never saw (seed 1000).
""")

code("""
FRAMES = 16 if FAST else 40
nets = {v: load_checkpoint(shipped_checkpoint("corridor", v)) for v in ("full", "no_lg")}
cfg = nets["full"][2]
seq = render_sequence("corridor", FRAMES, cfg.height, cfg.width, seed=1000, num_moving=cfg.num_moving)
imgs, gt = images_to_tensor(seq.images), torch.from_numpy(seq.depths)[:, None]
preds = {v: predict_depths(n[0], imgs) for v, n in nets.items()}          # (N,1,H,W), arbitrary scale

rows = {"paper protocol": depth_errors(gt, preds["full"], "kitti", "paper"),
        "train protocol": depth_errors(gt, preds["full"], "kitti", "train"),
        "paper, no median scaling": depth_errors(gt, preds["full"], "kitti", "paper", median_scaling=False)}
print(f"corridor_full on {FRAMES} held-out frames")
print(f"{'':<26}{'AbsRel':>8}{'SqRel':>8}{'RMSE':>8}{'RMSElog':>9}{'δ1':>7}{'δ2':>7}{'δ3':>7}")
for name, e in rows.items():
    print(f"{name:<26}{e.abs_rel:>8.3f}{e.sq_rel:>8.3f}{e.rmse:>8.3f}{e.rmse_log:>9.3f}{e.a1:>7.3f}{e.a2:>7.3f}{e.a3:>7.3f}")
record = json.loads((Path(ASSETS) / "corridor_full.json").read_text())["metrics"]
print(f"\\nrecorded with the checkpoint (40 frames): AbsRel {record['abs_rel']:.4f}, δ1 {record['a1']:.4f}"
      + ("" if FAST else f"  — recomputed now: {rows['paper protocol'].abs_rel:.4f}"))
print(f"median scale factor: {np.median(rows['paper protocol'].scale):.1f} (one network depth unit ≈ {np.median(rows['paper protocol'].scale):.0f} m)")
""")

md("""
The release's two protocols differ in minimum depth (1e-3 vs 0.1), resizing (inverse-depth
bilinear vs nearest), crop (NYU) and the order of clamping and scaling. On our synthetic
corridor they agree to three decimals: the GT is dense, never below 0.1 m, and at the
prediction's size, so none of those choices bites. On KITTI (sparse LiDAR at 375×1242 vs
a 128×416 prediction) they do differ; the paper's tables use the first. Without median
scaling the errors are meaningless: the network's unit is arbitrary.

Median scaling *per image* has a side effect: it hides exactly what SC-Depth is about.
A network whose scale drifts from frame to frame scores the same AbsRel as a consistent
one, because every frame gets its own correction. The explorer makes this concrete: scale
one frame's prediction by $s$ and compare per-frame median scaling with **one** scale for
the whole video (the median of the per-frame ratios).
""")

code("""
ratios_full = rows["paper protocol"].scale                 # (N,) per-frame median(gt)/median(pred)
global_scale = float(np.median(ratios_full))


def scale_one_frame(frame=FRAMES // 2, s=1.0):
    pred = preds["full"].clone()
    pred[frame] *= s
    per_frame = depth_errors(gt, pred, "kitti", "paper")
    one_scale = depth_errors(gt, pred * global_scale, "kitti", "paper", median_scaling=False)
    p = pred[frame, 0].numpy() * global_scale
    g = seq.depths[frame]
    return (image_grid([(f"frame {frame}", seq.images[frame], "rgb"),
                        ("GT", g, "depth", {"vmin": float(g.min()), "vmax": float(g.max())}),
                        (f"pred × one video scale (frame × {s:g})", p, "depth", {"vmin": float(g.min()), "vmax": float(g.max())}),
                        ("|pred − GT| / GT", np.abs(p - g) / g, "error", {"vmax": 0.5})],
                       ncols=4, panel_size=(3.6, 1.4),
                       title=f"video AbsRel: per-frame median scaling {per_frame.abs_rel:.4f}   |   "
                             f"one scale for the video {one_scale.abs_rel:.4f}"))


frame_widget = figure_app(
    scale_one_frame, frame=widgets.IntSlider(value=FRAMES // 2, min=0, max=FRAMES - 1, description="frame"),
    s=widgets.FloatSlider(value=1.0, min=0.5, max=2.0, step=0.05, description="scale ×"))
display(frame_widget)
frame_widget.controls["s"].value = 1.5     # set once in code: per-frame scaling does not notice
""")

md("""
## 2 · Scale consistency over a video

The release's only scale-consistency figure is the spread of the per-frame ratios,
$\\operatorname{std}(r_i / \\operatorname{median}(r))$: 0 for a perfectly consistent
network. The paper's argument for $L_G$ is that it makes this spread small, so that the
depth of a whole video lives in one scale — which is what lets SC-Depth drive a SLAM system.
""")

code("""
dataset = METRIC_DATASET["corridor"]
sc = {v: scale_consistency(gt, p, dataset, "paper") for v, p in preds.items()}
fig, ax = plt.subplots(figsize=(8, 3))
for v, c in sc.items():
    ax.plot(c.ratios / c.median, "o-", ms=3, label=f"{v}: std(r / median) = {c.std_normalised:.4f}")
ax.axhline(1, color="gray", lw=0.8)
ax.set(xlabel="frame", ylabel="ratio / median", title="per-frame median-scaling ratios, corridor held-out video")
ax.legend(fontsize=8)
plt.show()
""")

md("""
## 3 · Depth consistency: the paper's Table 5

(The course and the library call this depth-consistency table "Table 5"; counted in the
order of the captions in the paper's LaTeX source it comes sixth, after the odometry
table.) It measures consistency geometrically: back-project the predicted depth of two
adjacent frames, map frame $j$ into frame $i$ with the relative pose, and ask Open3D's
`evaluate_registration` how many points find a partner closer than a threshold
(*fitness*), how close the partners are (*RMSE*) and how many there are (*#Corr*). A scale
error of a few per cent on one frame pushes every point past a centimetre-level threshold.
`registration_metrics` reimplements Open3D's semantics; `video_consistency` runs it over
every adjacent pair with PoseNet's pose and a threshold of 2 % of the pair's median depth
(our networks' unit is arbitrary, so a metric threshold would mean nothing).

First, the effect in isolation with ground truth: scale one frame's GT depth by $1+\\epsilon$.
Even exact depth does not reach fitness 1 — points that leave the view, the moving car, and
far surfaces sampled (stride 2) more sparsely than the threshold find no partner — what
matters is how fast fitness falls with $\\epsilon$.
""")

code("""
K = torch.from_numpy(seq.K)
T_i_j = torch.linalg.inv(torch.from_numpy(seq.T_w_c[4])) @ torch.from_numpy(seq.T_w_c[5])    # X_4 = T_4_5 X_5
med = float(np.median(seq.depths[4:6]))
for eps in (0.0, 0.01, 0.02, 0.05):
    r = depth_consistency(seq.depths[4], seq.depths[5] * (1 + eps), K, T_i_j, 0.02 * med, stride=2)
    print(f"GT depth of frame 5 x {1 + eps:.2f}: fitness {r.fitness:.3f}, RMSE {r.inlier_rmse:.3f} m, #corr {r.num_correspondences}")
""")

code("""
table5 = {}
for v, (depth_net, pose_net, _) in nets.items():
    table5[v] = video_consistency(preds[v], pose_net, imgs, K)
paper_t5 = {"MonoDepth2": (0.384, 9.84e-3, "80.776K"), "Ours (w/o L_G)": (0.663, 8.90e-3, "129.825K"),
            "Ours": (0.689, 8.71e-3, "134.956K")}
print("paper, KITTI seq. 09:")
for k, (f, r, n) in paper_t5.items():
    print(f"  {k:<16} fitness {f:.3f}   RMSE {r:.2e}   #Corr {n}")
print(f"this library, corridor held-out, {FRAMES} frames (RMSE relative to median depth):")
for v, c in table5.items():
    print(f"  {v:<16} fitness {c['fitness']:.3f}   RMSE {c['inlier_rmse_rel']:.2e}   #Corr {c['num_correspondences']:.0f}")
""")

md("""
The whole held-out video in the rerun viewer (`rerun_log.log_sequence`): the camera along
the GT trajectory, GT and **predicted** depth (scaled by one ratio for the whole video, so
scale drift would show), and each frame's back-projected GT points; the shipped run's
training curves are on the `step` timeline (`log_training`).
""")

code("""
import tempfile

import scdepth_mini.checkpoint as ckpt
from scdepth_mini.viz import rerun_log

rrd_path = Path(tempfile.mkdtemp()) / "ch09_corridor_full.rrd"
rec = rerun_log.new_recording("scdepth-ch09", path=rrd_path,
                              blueprint=rerun_log.default_blueprint(pred=True, curves=True))
logged = rerun_log.log_sequence(rec, seq, pred_depths=preds["full"] * global_scale, every=1 if FAST else 2,
                                points_stride=4, masks=False)
state = ckpt.read(shipped_checkpoint("corridor", "full"))
rerun_log.log_training(rec, state["history"], state["validation"])
rec.flush()
print(f"logged {len(logged)} frames to {rrd_path} ({rrd_path.stat().st_size / 1e6:.1f} MB)")
rerun_log.notebook_viewer(rrd_path, width=960, height=540)
""")

md("""
## 4 · Table 2 in miniature: the ablation

The paper's Table 2 (KITTI, ResNet18, 416×128, 10 h per run on a GPU):

| model | AbsRel | δ1 |
|---|---|---|
| baseline (photometric + smoothness) | 0.200 | 0.786 |
| + $L_G$ | 0.155 | 0.786 |
| + $L_G$ + $M_s$ | 0.137 | 0.822 |
| + $L_G$ + $M_a$ | 0.153 | 0.797 |
| + $L_G$ + $M_s$ + $M_a$ (full) | **0.132** | **0.835** |
| full with NCC instead of SSIM | 0.145 | 0.804 |
| full + multi-scale | 0.134 | 0.829 |

Our budget is minutes on 2 CPU cores. What exists:

* `benchmarks/results.json` holds the measured benchmark figures; its `ablation` entry
  (written by `benchmarks/long_ablation.py`, ~90 min: 7 variants × 2 seeds, each scored on
  3 held-out videos) is used when present;
* the **shipped checkpoints** are a two-row ablation on both scenes — `full` vs `no_lg`
  (trained with `--no-geometry --no-self-mask`, i.e. baseline + $M_a$), 800 steps, seed 0 —
  with their metrics recorded next to them;
* without fast mode, the cell below also trains the five Table 2 rows for a short budget.
""")

code("""
results = json.loads((REPO / "benchmarks" / "results.json").read_text()).get("benchmarks", {})
ablation = results.get("ablation", {}).get("figures")
shipped = {f"{scene} {v}": json.loads((Path(ASSETS) / f"{scene}_{v}.json").read_text())["metrics"]
           for scene in ("corridor", "room") for v in ("full", "no_lg")}
rows = dict(shipped)
if ablation:
    for key, value in ablation.items():
        if " " in key and not key.startswith("_"):
            variant, metric = key.rsplit(" ", 1)
            rows.setdefault(f"ablation {variant}", {})[metric] = value
else:
    print("benchmarks/results.json has no 'ablation' entry yet (run `make bench-long`); "
          "showing the shipped checkpoints' records.")
print(f"{'run':<26}{'AbsRel':>8}{'δ1':>8}{'scale std':>11}{'fitness':>9}")
for k, m in rows.items():
    print(f"{k:<26}{m['abs_rel']:>8.4f}{m['a1']:>8.4f}{m['scale_std']:>11.4f}{m['fitness']:>9.3f}")
""")

code("""
# Table 2's five rows as LossConfig switches (the library's TABLE2_VARIANTS also holds NCC and multi-scale)
VARIANTS = {name: TABLE2_VARIANTS[name] for name in ("baseline", "+L_G", "+L_G+M_s", "+L_G+M_a", "full")}
print(VARIANTS)
if not FAST:
    STEPS = 300                  # ~3-4 min per variant on 2 cores; the shipped runs used 800
    for name, switches in tqdm(VARIANTS.items(), desc="ablation"):
        base = TrainConfig.preset("cpu-small", height=64, width=224, steps=STEPS, lr=5e-4, seed=0, val_every=0)
        run_cfg = replace(base, loss=base.loss.with_(**switches))
        res = train(run_cfg, progress=False)
        ev = evaluate_networks(res.depth_net, res.pose_net, run_cfg, frames=40, seed=1000)
        rows[f"now {name} ({STEPS} st.)"] = {"abs_rel": ev.errors["abs_rel"], "a1": ev.errors["a1"],
                                            "scale_std": ev.scale_std, "fitness": ev.consistency["fitness"]}
        print(f"{name:<10} AbsRel {ev.errors['abs_rel']:.4f}  δ1 {ev.errors['a1']:.4f}  "
              f"scale std {ev.scale_std:.4f}  fitness {ev.consistency['fitness']:.3f}  ({res.seconds / 60:.1f} min)")
else:
    print("fast mode: no ablation runs (set SCDEPTH_FAST=0 to train the five variants, ~20 minutes)")
""")

code("""
metrics = [("abs_rel", "AbsRel ↓"), ("a1", "δ1 ↑"), ("scale_std", "std(ratio/median) ↓"), ("fitness", "Table 5 fitness ↑")]
fig, axes = plt.subplots(1, 4, figsize=(14, 0.45 * len(rows) + 1.2), sharey=True, layout="constrained")
names = list(rows)
colours = ["C0" if ("full" in n or "+L_G+M_s" in n) else "C1" for n in names]
for ax, (key, title) in zip(axes, metrics):
    vals = [rows[n][key] for n in names]
    ax.barh(names, vals, color=colours)
    lo, hi = min(vals), max(vals)
    ax.set_xlim(lo - 0.25 * (hi - lo + 1e-9), hi + 0.15 * (hi - lo + 1e-9))
    ax.set_title(title, fontsize=9)
axes[0].invert_yaxis()
fig.suptitle("ablation in miniature (blue: with L_G and M_s; note the zoomed x axes)")
plt.show()
""")

md("""
## 5 · What reproduces here, and what does not

The paper's claims from its Tables 2 and 5, each checked by the cell below on the shipped
full and no-$L_G$ checkpoints of both scenes (it prints the figures and which way each
comparison goes; none are typed into this text):

* **$L_G$ (with $M_s$) improves depth** — the paper: AbsRel 0.132 with both, ≈0.153–0.200
  without.
* **Depth consistency (Table 5) improves with $L_G$** — the paper: fitness 0.689 vs 0.663.
* **The per-frame scale ratios vary less with $L_G$** — the paper argues it with
  trajectories; the release's only number is std(ratio) / median.

Read the printout with two cautions. Each variant is one training run of one seed, so
differences in the third decimal are within run-to-run noise (chapter 08's validation
curve shows how much one run wanders). And the absolute accuracy of a tiny encoder trained
from scratch for minutes on a CPU is far from the paper's (ImageNet-pretrained ResNet18,
10 GPU-hours): the bar a model must clear here is the constant depth map, printed beside
each scene — median scaling turns a constant into each frame's GT median, which scores well
on a room only 2–4 m deep.
""")

code("""
def compare(scene):
    f, n = shipped[f"{scene} full"], shipped[f"{scene} no_lg"]
    say = lambda better, what: f"  {what}: {'full better' if better else 'NOT better with L_G'}"
    print(f"{scene} (a constant depth map scores AbsRel {f['flat_abs_rel']:.4f}; "
          f"full {'beats' if f['abs_rel'] < f['flat_abs_rel'] else 'does NOT beat'} it):")
    print(say(f["abs_rel"] < n["abs_rel"], f"AbsRel {f['abs_rel']:.4f} vs {n['abs_rel']:.4f}"))
    print(say(f["a1"] > n["a1"], f"δ1 {f['a1']:.4f} vs {n['a1']:.4f}"))
    print(say(f["scale_std"] < n["scale_std"], f"scale std {f['scale_std']:.4f} vs {n['scale_std']:.4f}"))
    print(say(f["fitness"] > n["fitness"], f"Table 5 fitness {f['fitness']:.3f} vs {n['fitness']:.3f}"))


for scene in ("corridor", "room"):
    compare(scene)
print(f"(and on the {FRAMES} frames evaluated above: fitness full {table5['full']['fitness']:.3f} "
      f"vs no_lg {table5['no_lg']['fitness']:.3f}; scale std {sc['full'].std_normalised:.4f} vs {sc['no_lg'].std_normalised:.4f})")
""")

md("""
The shipped pairs are one seed each. `benchmarks/long_ablation.py` trains every Table 2 row
with several seeds and scores each run on several held-out videos; when its record is
present, the cell below checks the same claims on the means, and says whether the gap is
larger than the spread between seeds (half the max − min over seeds, averaged over the pair).
""")

code("""
runs = results.get("ablation", {}).get("details", {}).get("runs")
CLAIMS = [  # (claim, variant, compared with, metric, True if lower is better)
    ("L_G helps depth", "+L_G", "baseline", "abs_rel", True),
    ("M_s helps depth (on top of L_G)", "+L_G+M_s", "+L_G", "abs_rel", True),
    ("M_a helps depth (on top of L_G)", "+L_G+M_a", "+L_G", "abs_rel", True),
    ("full beats +L_G+M_s", "full", "+L_G+M_s", "abs_rel", True),
    ("SSIM beats NCC", "full", "full, NCC", "abs_rel", True),
    ("one scale is enough (vs four)", "full", "full, multi-scale", "abs_rel", True),
    ("L_G lowers the scale spread", "+L_G", "baseline", "scale_std", True),
    ("L_G raises Table 5 fitness", "+L_G", "baseline", "fitness", False),
]
if runs:
    mean = lambda v, m: float(np.mean([r[m] for r in runs[v]]))
    half = lambda v, m: (max(r[m] for r in runs[v]) - min(r[m] for r in runs[v])) / 2
    print(f"seeds per variant: { {v: len(r) for v, r in runs.items()} }")
    for claim, a, b, m, lower in CLAIMS:
        if not (runs.get(a) and runs.get(b)):
            print(f"{claim:<34} not measured yet ({a if not runs.get(a) else b} has no runs)")
            continue
        gap = mean(b, m) - mean(a, m) if lower else mean(a, m) - mean(b, m)
        noise = (half(a, m) + half(b, m)) / 2
        verdict = ("holds" if gap > noise else "same direction, within the seeds' spread") if gap > 0 else "does NOT hold"
        print(f"{claim:<34} {m:<9} {mean(a, m):.4f} vs {mean(b, m):.4f} (spread ±{noise:.4f}): {verdict}")
    if runs.get("full") and runs.get("full, multi-scale"):  # the paper: multi-scale "two times longer"
        print(f"multi-scale training time: {mean('full, multi-scale', 'minutes') / mean('full', 'minutes'):.2f}× "
              "the single-scale run's (the paper: about 2×)")
    best = min((v for v in runs if runs[v]), key=lambda v: mean(v, "abs_rel"))
    print(f"best AbsRel: {best} ({mean(best, 'abs_rel'):.4f}); the paper's best is full")
else:
    print("no per-run ablation record in benchmarks/results.json yet (run benchmarks/long_ablation.py)")
""")

md("""
### How far could this network get at all?

A from-scratch tiny network stays well above the paper's AbsRel. To separate what
self-supervision costs from what the network, the data and the budget allow, the benchmark
`benchmarks/long_supervised_bound.py` trains the *same* DepthNet with the benchmark's own recipe
(`long_corridor.recipe_config`: 96×320, the same twenty training layouts, batch, steps and weight
average) on the **true** depth (Eigen's scale-invariant log loss, at Adam 1e-3), and scores it
the same way. It also measures how much of the AbsRel sits on the
moving object: an oncoming mover that passes close to the camera is what self-supervision
gets most wrong, so a few per cent of the pixels can carry a large share of the error (the
`mover_share` figures).

A second pair of rows (`gt poses …`) keeps the whole self-supervised objective but hands the
warps the **true** camera motion (`TrainConfig(pose_source="gt")`; PoseNet is not used).
The translations are given in units of 40 m, not metres: in metres the first warps would show
the untrained network (whose depths start near 0.2) fifty times too much parallax, and it runs
to its depth cap of 100 and stays there. A third row (`posenet …`, when it has been run) is
the ordinary self-supervised run with the same recipe and budget, which is also what the
benchmark's own run (the last line below) trains. Read the three as a ladder:
PoseNet → true poses is what PoseNet's errors cost; true poses → supervised is what
learning from photometric error costs (far surfaces with almost no parallax, the mover,
textureless patches); supervised → 0 is what the tiny network, 96×320 pixels and the step
budget cost. (Until 2026-12-20 the ladder trained the ablation's 64×224 recipe for 1500 steps, on
one layout and on ten; on ten its three-video means read PoseNet 0.116 → true poses 0.102 →
supervised 0.088.)

Up to 2026-12-18 the corridor benchmark (`benchmarks/long_corridor.py`, last line below) trained
at 64×224, the old ladder's size, and added three settings that are not the authors' and that
each lowered the held-out error in short probes: **two loss scales** instead of one (the
half-size depth map's error, upsampled,
moves whole 2×2 blocks at once: smoother gradients on low-texture walls, we suppose), and
**PoseNet at its own learning rate** (`TrainConfig.pose_lr`, 4× the depth network's). A
likely reason for the second: PoseNet's output is multiplied by 0.01, and Adam moves each
weight by about the learning rate per step whatever the gradient's size, so the predicted
motion changes slowly while the depth network already fits it. The third is the
**pose cycle** of chapter 8 (`LossConfig(w_pose_cycle=0.5)`): PoseNet's two passes of a pair
must compose to no motion. In 800-step probes it lowered the mean AbsRel of the three
held-out videos on both training seeds tried (0.116 → 0.113 and 0.117 → 0.112) at no extra
time. A plausible reading: the photometric loss alone lets each direction settle on its own
error, and the cycle makes the two directions share one estimate, which the depth network
then has to agree with from both sides. Since 2026-12-18 the benchmark trains at 96×320 with
three scales compared on downsampled images instead of two upsampled ones (the next section
says why), and since the end of that day without the auto-mask $M_a$ (the end of that
section); PoseNet's learning rate and the pose cycle stay. Its settings are printed with its
figures.

How far one run's figure can be trusted: training is chaotic in the floating-point sense.
The benchmark's recipe run on one CPU thread instead of two (the same data, seed and steps;
only the order in which some sums are added changes) gave seed 1000 an AbsRel of 0.1387
instead of 0.1285, and the three-video mean 0.1205 instead of 0.1143 (probes, 2026-12-16).
A gap of about 0.01 between two single runs is therefore no evidence on its own (the
probe gains quoted above are smaller than that), which is why the ablation trains every
variant on two seeds and prints their spread. Against that one-thread run (1000 steps, one
thread each; seed 1000, then the three-video mean), these single changes stayed within the
noise: the learning rate decayed to 0 on a cosine (0.1392, 0.1205), both learning rates
doubled (0.1371, 0.1233), $\\gamma = 1$ instead of 0.5 (0.1339, 0.1188); sources two frames
away instead of one were clearly worse (0.1529, 0.1346). How the 300 training frames are
split over layouts mattered more: 20 layouts of 15 frames 0.1068, 0.1037 (the car's share of
the error 14 % instead of 18 %), 30 of 10 frames 0.1320, 0.1190, 60 of 5 frames 0.1488,
0.1360. We have not separated why 20 is better than both 10 and 30; more passes of the car
in the training set is one part (its share falls from 10 to 20 layouts, then stays near
14 %), fewer frames of each road is the other side of the same trade. The benchmark trains
on 20 layouts since then (and since 2026-12-20 so does the ladder).

The raw network's error also swings *within* one run. Evaluated every 200 steps (probes,
2026-12-17, one thread each, training seeds 0 and 1), seed 1000's AbsRel went 0.165, 0.150,
0.120, 0.125, 0.128 (steps 800 to 1600) and 0.148, 0.158, 0.150, 0.135, 0.145: at these
learning rates Adam keeps jumping around the minimum it is heading for. A **moving average of
the weights**, $\\bar\\theta \\leftarrow 0.99\\,\\bar\\theta + 0.01\\,\\theta$ after every step
(`TrainConfig(ema=0.99)`, not in the paper; a window of about 100 steps), averages the jumps
out: 0.125, 0.123, 0.116, 0.117, 0.120 and 0.142, 0.139, 0.134, 0.127, 0.129; over the
200-frame videos at 1600 steps 0.088 → 0.077 and 0.104 → 0.083. A slower average, 0.995,
was about as good from 1200 steps on and worse before; 0.998 lags far behind a network that
is still learning (0.30 at 800 steps, 0.15 at 1600); twice the depth network's learning rate
with the average was no better (0.129 and 0.131 at 1200 steps). The benchmark has trained
1200 steps and delivered the average since then. With the average, four more single
changes stayed within the noise (1200 steps, one thread, training seeds 0 and 1; seed 1000,
then the three-video mean; the recipe itself gave 0.116 and 0.134, 0.097 and 0.108): half
the smoothness weight, $\\beta = 0.05$ (0.117 and 0.126; 0.100 and 0.104); no auto-mask
$M_a$, which on this video drops 11 % of the pixels 5 to 10 m away and 23 % of those beyond
40 m although the camera never stops (the benchmark's networks, frames 22 to 38 of seed 1000;
0.121 and 0.127; 0.101 and 0.110); 40 training layouts of 15 frames instead of 20
(0.122 and 0.134; 0.112 and 0.109); and Monodepth2's remedy for occlusions, the per-pixel
**minimum** of the two sources' errors instead of their sum for the pairs that rebuild the
target (0.115 and 0.136; 0.105 and 0.112). Run by the benchmark on one machine on one
day (2026-12-17, two threads), the recipe before (1000 steps, no average) gave seed 1000 an
AbsRel of 0.1329, the three-video mean 0.1107 and the 200-frame mean 0.0932; the new one
0.1203, 0.1013 and 0.0807. The earlier record of 0.1102 on seed 1000 was the recipe before on
2026-12-16's machine (1.02 training steps/s, against 2.4 on this one): another draw of the
noise above, not a better model.

What the budget allows at all, on the benchmark's data (20 layouts, the average, one thread;
probes): trained on the **true depth** at the recipe's learning rate (5e-4), the same network
reaches an AbsRel on seed 1000 of 0.098 at 1000 steps and 0.091 at 1200; at 1e-3, 0.074 and
0.071 (at 2e-3 it is unstable: 0.136 at 800 steps, 0.077 at 1200). Trained self-supervised
with the **true poses**, it reaches 0.122 at 1000 and at 1200 steps, about what it reaches with
PoseNet; twice the learning rate did not help the PoseNet runs (above). So the network and
the budget allow the issue's target of 0.08 when the depth is given; what is missing is what
the photometric error does not teach in that many steps, about 0.05 on this video (with true
poses the oncoming car carries a fifth of the three videos' error).

Rerun at the benchmark's own recipe (96×320, 20 layouts, 2000 steps, one run of each rung;
2026-12-24, twice on two machines), the ladder read, as three-video means, PoseNet 0.082 → true
poses 0.078 → true depth 0.056 and on seed 1000 0.0965 → 0.090 → 0.063 on the first machine; on
the second, whose figures are printed below, 0.078 → 0.079 → 0.063 and 0.090 → 0.092 → 0.066 (a
machine repeats a run exactly, another machine draws again: the PoseNet rung there matched the
benchmark's own run to the last digit). Perfect poses bought 0.004 to 0.007 on the first
machine and nothing on the second, within the run-to-run spread (next section) either way,
and seed 1000 stayed above the issue's 0.08 in all five true-pose runs (two more, training
seeds 1 and 2 on one thread: 0.084 and 0.087, three-video means 0.073 and 0.077; one from seed 0
on one thread: 0.092). Learning from the photometric error instead of the true depth cost
0.015 to 0.026 on the means and 0.024 to 0.034 on seed 1000, about half of it on the building
façades and half on the oncoming car (the split by surface, further down). So no better pose
estimate, PoseNet's or the refinement's, can close the gap to 0.08: only what the photometric
loss teaches about the façades and about the car can, and for the car it teaches the wrong depth.

How much the held-out figure depends on the video: in 40 frames (24 m of driving) the
oncoming car passes the camera in about half the frames and fills a few per cent of the
pixels, but it carries a large share of the AbsRel (printed below). The self-supervised
objective cannot see its error: on a straight stretch, a car driving towards the camera at
speed v while the camera moves at speed c gives exactly the image motion of a parked car at
c/(c + v) of its distance, and that nearer depth is also *consistent* from frame to frame,
so neither the photometric loss nor M_s objects to it. Over 200 frames of the same layouts
(120 m) the car is in view in about a tenth of the frames; the benchmark reports both.
""")

code("""
bound = results.get("supervised_bound", {}).get("figures")
corridor_now = results.get("corridor", {}).get("figures", {})
if bound:
    for key, value in bound.items():
        print(f"{key:<45} {value}")
    kinds = (("PoseNet", "posenet"), ("true poses", "gt poses"), ("true depth (supervised)", "supervised"))
    layouts = sorted({int(k.split()[-3]) for k in bound if k.endswith(" layouts abs_rel")})
    for n in layouts:  # one recipe and budget per record, 3 held-out videos; rungs not run are left out
        ladder = [(name, bound[f"{kind} {n} layouts abs_rel"]) for name, kind in kinds
                  if f"{kind} {n} layouts abs_rel" in bound]
        print(f"ladder, {n} training layout(s), mean AbsRel of 3 held-out videos: "
              + "  →  ".join(f"{k} {v:.4f}" for k, v in ladder))
        on_1000 = [(name, bound[f"{kind} {n} layouts abs_rel_seed1000"]) for name, kind in kinds
                   if f"{kind} {n} layouts abs_rel_seed1000" in bound]
        print(f"  the same rungs on seed 1000 alone (the benchmark's video; the target is ≤ 0.08): "
              + "  →  ".join(f"{k} {v:.4f}" for k, v in on_1000))
    if corridor_now:
        print(f"the benchmark run (long_corridor.py: {corridor_now.get('corridor_setting')}): mean AbsRel "
              f"{corridor_now.get('corridor_abs_rel_3_videos')}, on seed 1000 {corridor_now.get('corridor_abs_rel')}")
        share, long = corridor_now.get("corridor_mover_share_3_videos"), corridor_now.get("corridor_abs_rel_3_videos_200_frames")
        if share is not None and long is not None:  # recorded by long_corridor.py since it scores 200-frame videos
            print(f"  share of that AbsRel on the oncoming car: {share:.0%}; the same layouts over 200 frames "
                  f"(the car in view in about a tenth of them): mean AbsRel {long}, "
                  f"δ1 {corridor_now.get('corridor_a1_3_videos_200_frames')}")
else:
    print("no 'supervised_bound' record in benchmarks/results.json yet (run benchmarks/long_supervised_bound.py)")
""")

md("""
### Where seed 1000's error sits

The issue's target is measured on one held-out video (seed 1000, 40 frames), so the
benchmark also records where that AbsRel comes from (`heldout.error_split` in
`benchmarks/`). AbsRel is a mean over frames of per-frame means, so it can be cut into parts
that add up to it exactly: the oncoming car's pixels, and the static pixels grouped by their
true depth. The left plot shows each frame's AbsRel with the car's share of the pixels
behind it; the middle one the parts. The table below them gives each region's own mean
error and its bias, the mean of $\\log(\\hat D s / D)$ (positive: predicted too far).

The static error grows with distance. Driving forward by $\\Delta Z$ moves a point that is
$u$ pixels from the image centre by about $u\\,\\Delta Z / Z$ pixels: a wall 5 m to the side and
30 m ahead sits $130 \\cdot 5/30 \\approx 22$ pixels from the centre (focal length 130 pixels at
224 wide) and moves $22 \\cdot 0.6/30 \\approx 0.4$ pixels per frame, so a tenth of a pixel of
matching error is a quarter of its depth. Could part of that be our renderer? It casts one
ray through each pixel's centre, where a camera's pixel collects the light over its whole
area; a texture finer than a pixel then aliases, and a far surface's colour at a pixel
changes from frame to frame in a way no warp can reproduce. With the true depth and poses,
Eq. 2's error on seed 1000's static pixels 20 to 80 m away is 0.10 with one ray per pixel
and 0.054 when each pixel averages 3×3 rays (a probe, 2026-12-18), but the curve around the
truth is almost flat either way (a depth 15 % off raises it by 4 % and by 9 %). Trained and
scored on such box-filtered renders (the recipe, one thread, training seeds 0 and 1), seed
1000's AbsRel was 0.105 and 0.132 (one ray: 0.116 and 0.134), the three-video mean 0.095
and 0.106 (0.097 and 0.108), and the static part 10 to 20 m away 0.029 and 0.031, where it
was: the far error is the missing parallax, not aliasing, and the renderer keeps its one
ray per pixel. The car is the other part, and the right plot
shows why the network gets it wrong. It multiplies the depth of the car's pixels (in the
target frame and in both neighbours) by a factor $f$ and measures the photometric error of
Eq. 2 on those pixels (`heldout.mover_landscape`). With the **true** depth and poses
(dashed; $f = 1$ is the truth) the minimum does not sit at the truth: a car that drives
towards the camera at $v$ metres per frame while the camera drives $c$ moves in the image
like a parked car at $c/(c+v)$ of its distance, and the loss prefers that nearer depth (for
seed 1000's car, $v \\approx 0.36$ and $c = 0.6$: about 0.62; a test in
`tests/test_bench_helpers.py` checks both this and that a *parked* car's minimum is at 1).
With the **trained** networks (solid; $f = 1$ is their prediction, the dotted line where
the car's true depth would be) the curve is shallow. For the 64×224 benchmark's networks
(until 2026-12-18) it was flat around the prediction and fell only far below it, near that
wrong static depth; the plot shows the current run's. Where the curve is that flat the loss
gives almost no gradient either way, so the car's depth is what smoothness and the surrounding road and walls make
of it, and the truth is not a minimum of the loss at all. Nothing in SC-Depth's objective
addresses this (the paper's masks down-weight pixels that do not fit; this one fits, at the
wrong depth); semantic masks or a ground-contact prior would be needed, which is beyond
the paper and this course.

Why *too far*, though, when the loss's minimum is nearer? The left one of the two plots after
the table splits the car's bias by its true distance. For the 64×224 benchmark's network it was
small beyond 8 m and grew steadily as the car came close, to about +0.85 (2.3× too far) within
3 m; that network never put the car nearer than about 5 m, the nearest static surface it sees.
(The runs with the pyramid below are too near from about 5 m on and still too far within 3 to
4 m: the plot shows the current one's.) It is not the car's motion. Two probes
(the recipe, 1200 steps, one thread, training seed 0, 2026-12-18) trained on the same layouts
with the left-lane car **parked** in every training video, or with **no** car at all; scored
on seed 1000 with its car parked, they still put it +0.94 and +0.90 too far within 3 m, +0.39
at 4 to 5 m. The reason is the width of the loss's basin, the right plot: with the true depth
and poses, the photometric error on a *parked* car's pixels within 4 m of the camera as its
depth is scaled by $f$. At the training size, $f = 0.85$ or $1.2$ is already as bad as any
wrong depth: at 64×224 a point 3 m ahead and 2 m to the side sits about 90 pixels from the
image centre and moves $90 \\cdot 0.6/3 \\approx 18$ pixels between frames (at 96×320, 1.43×
as many), so a 15 % depth error misplaces
its match by about 3 pixels, beyond the reach of a 3×3 SSIM window and of bilinear sampling's
gradient. A network that starts with an almost constant depth starts such pixels far off,
and no gradient leads them back. On images downsampled by 4 that error is under a pixel, and
the curves at 1/4 and 1/8 of the size fall steadily towards the truth from three times too
far.

That is what SfMLearner's multi-scale loss did: compare each coarser depth scale with images
downsampled to its size (`LossConfig(pyramid=True)`, `--pyramid`; the SC-Depth release
instead upsamples the coarse depth and compares at full size). In probes (the recipe, one
thread, training seeds 0 and 1, 2026-12-18; seed 1000, then the three-video mean; the recipe
itself in the probes above: 0.116 and 0.134, 0.097 and 0.108) three pyramid scales gave seed
1000 0.107 and 0.108, the three-video mean 0.101 and 0.105. The car's part of seed 1000's AbsRel halved (0.043 for the
64×224 benchmark's network, 0.020 and 0.022), but the static surfaces 5 to 20 m away lost as
much (0.055 → 0.065), and δ1 fell (0.873 and 0.868 against the 64×224 benchmark's 0.880): with the
wider basin the network finds the loss's own minimum for the oncoming car, 0.6× its depth
(bias −0.3 to −0.5 at 4 to 15 m), and a parked car in the left lane of a test video then
comes out too near as well. Two pyramid scales (0.125, 0.110) and four (0.113, 0.108; training
seed 0 only) were no better. Three pyramid scales for the first 600 steps and the release's two
upsampled ones after them gave seed 1000 0.107, 0.104 and 0.115 (training seeds 0, 1, 2; the
recipe 0.116, 0.134 and 0.133), the three-video mean 0.098, 0.100 and 0.104 (0.097, 0.108,
0.109): the near static surfaces recover part of what they lost, the car stays at its
motion-consistent depth. That looks like progress towards the target, and it is mostly the
metric. AbsRel charges $|\\hat D s/D - 1|$: 0.55 for a car 1.55× too far, 0.40 for one at 0.6×,
though both are about equally wrong in log terms ($|\\log 1.55| = 0.44$, $|\\log 0.6| = 0.51$).
Measured as the mean $|\\log(\\hat D s/D)|$ on the car's pixels, the schedule is better only on
seed 1000 (0.34 to 0.39 on the three seeds, against 0.43 for the 64×224 benchmark's network and 0.48
for the recipe's seed 2) and worse on seeds 1001 and 1002 (0.42 to 0.48 against 0.20 to 0.37),
and on the static pixels it is no better; δ1, which counts a factor
either way alike, did not rise. At this size the benchmark kept the release's upsampled scales.

**More pixels, and then the pyramid.** If the far surfaces' error is missing parallax, more
pixels across the same field of view should shrink it (`scenes.intrinsics` scales K with the
image, so at 96×320 a wall moves 1.43× as many pixels between frames). Trained at 96×320 with
the recipe (1200 steps, one thread, training seeds 0 and 1; probes, 2026-12-18), seed 1000's
AbsRel was 0.109 and 0.104 (at 64×224: 0.116 and 0.134), δ1 0.907 and 0.913, the three-video
mean 0.091 and 0.093 (0.097 and 0.108). The static parts beyond 10 m fell (training seed 0:
0.025, 0.010 and 0.007 from 10 to 20 m, 20 to 40 m and beyond, where the 64×224 benchmark had
0.030, 0.012 and 0.010); the car's did not (0.044 and 0.036). But a step costs 1.7× as much:
the 700 steps the budget allows left the network far from trained (0.157), and 600 steps at
64×224 followed by 500 at 96×320 (1.3× the recipe's time) gave only 0.115 and 0.118.

At 96×320 the pyramid behaves differently. Three pyramid scales (96×320, 48×160, 24×80) are
*cheaper* than two upsampled ones, whose losses are both computed at full size, and the near
static surfaces no longer pay for the car: with 1200 steps seed 1000's AbsRel was 0.084 and
0.094, δ1 0.905 and 0.909 (three-video means 0.085 and 0.085), the static part 5 to 10 m
away 0.019 (0.023 without the pyramid at this size). The car again comes out too near
(bias −0.21), so part of its lower AbsRel is the metric's asymmetry above, but its mean
$|\\log(\\hat D s/D)|$ fell as well (0.34, against 0.47 and 0.39 without the pyramid), while
the static pixels' stayed about where they were (0.084 against 0.079 and 0.081). 800 such
steps take about as long as the 64×224 recipe's 1200 and gave 0.096 and 0.112, the three-video
mean 0.095 and 0.108 (the 64×224 recipe: 0.097 and 0.108): better on seed 1000 for both
training seeds, but on the other two videos worse (their mean about 0.094 and 0.107 against
0.088 and 0.095; in the benchmark run itself, on two threads, slightly better: 0.088 against
0.092). At this budget the gain is mostly seed 1000's, within the noise elsewhere; with 1200
steps it was better on all three videos.
Since then the benchmark trains so (`--size 96x320 --num-scales 3 --pyramid --steps 800`).
Its run (2026-12-18, two threads) against the last 64×224 run: seed 1000 AbsRel 0.120 →
0.099, δ1 0.880 → 0.881; the 200-frame videos 0.081 → 0.081, δ1 0.928 → 0.909: AbsRel fell,
δ1 did not rise, and on the long videos δ1 fell. Fewer pixels are badly off, but no more of them are within 25 % of the truth,
and δ1 stays well short of the issue's 0.93.

For scale, the same split of the same network trained on the **true** depth (Eigen's loss at
learning rate 1e-3, the average, 1200 steps, 20 layouts; a probe, 2026-12-17, one thread):
seed 1000's AbsRel 0.071, of which the car 0.015, static 5 to 10 m 0.024, 10 to 20 m 0.020,
20 to 40 m 0.007 and beyond 40 m 0.005. Set against the table above, self-supervision loses
almost nothing on the near static surfaces, about 0.02 on those beyond 10 m, and about 0.03
on the car: the two obstacles between this recipe and the issue's 0.08.
The ladder above, at the benchmark's own recipe (2026-12-20), puts the network trained on the
true depth at 0.066 on seed 1000 (δ1 0.970) and 0.060 over the three videos: this network, at
this size and budget, *can* reach the issue's target; what stands between is what learning from
photometric error costs. Nor is the budget the limit: the benchmark's recipe evaluated every 500
steps (one thread, training seed 0) gave seed 1000 0.090, 0.092, 0.091 and 0.090 at 1500, 2000,
2500 and 3000 steps.

**PoseNet's direction.** A map of seed 1000's static error for that run (its networks at 2000
steps) is not noise: walls on the left come out too far and walls on the right too near in
most frames, and the road around the vanishing point is the worst part of the image. That is
the signature of a misplaced focus of expansion (FOE). For a camera moving forward, a static
pixel's flow grows with its distance from the FOE and shrinks with its depth, so with the FOE
placed a pixel too far right the pixels left of it look further away, those right of it nearer,
and most of all those close to it. PoseNet's translation direction between consecutive held-out
frames is off by a median of 0.83°, and not at random: on average it points 0.38° right of and
0.30° below the true direction (about 1.2 and 1 pixels at 96×320). It is PoseNet's error, not
the loss's preference: with the trained DepthNet's depth, the true motion (rescaled to PoseNet's
translation length) gives a lower photometric error on the static pixels than PoseNet's own
motion in 19 of 19 held-out pairs (0.077 against 0.092) and in 12 of 14 pairs of two training
layouts (about 4 % lower). A PoseNet that also sees each pixel's image coordinates (two extra
input channels, "CoordConv"; a probe, training seed 0) did not do better: 0.093, δ1 0.907, the
three-video mean 0.086.

**Refining the pose where the loss is taken.** If the photometric error prefers the true motion
and PoseNet does not find it, the pose can be corrected before Eq. 1 is evaluated.
`TrainConfig(pose_refine=2)` (`train --pose-refine 2`; in neither the paper nor the release)
takes, from step 300 on, each pose PoseNet predicts and moves it by two robust Gauss-Newton
steps on that pair's photometric residual with the current depth held (direct image alignment,
the way DSO and LSD-SLAM track a camera), then takes the loss at the refined pose. The
correction is a constant, so DepthNet learns under the better motion while PoseNet still gets
its gradient through the product `D @ T` (`scdepth_mini.pose_refine`: Cauchy weights keep the
car's pixels from dragging the pose; a step that does not lower the pair's cost is undone; the
Jacobian's columns are secants of the source image over a tenth of a pixel along each pose
component's step, because with the bilinear sample's exact derivative, which jumps at every
pixel centre, the refined direction came out *worse* than PoseNet's). On seed 1000's
consecutive pairs, with the 2000-step networks above, two steps take the translation direction
error from a median 1.07° to 0.60° and the rotation error from 0.09° to nearly 0. Trained so
(a probe, one thread, training seed 0, 2026-12-20, with a first form of the same refinement:
finite differences through the whole warp, no undo, the same direction errors on those pairs;
against the recipe's 0.092, δ1 0.899 and 0.085 on the same seed): seed 1000's AbsRel **0.082**, δ1 0.917, the three-video mean
**0.073** (δ1 0.930); the library's form (`pose_refine=2`, the same seed) 0.082, δ1 0.918, the
three-video mean 0.071 (δ1 0.932). It is the largest single gain since the 96×320 pyramid. Its price is
time: four refinements a step (both directions of both sources) took the step rate on two
threads from 1.42 to about 0.85 per second. Two cheaper forms keep most of the gain (probes,
one thread, training seed 0, 2026-12-20): fitting every second pixel along each axis
(`pose_refine_stride=2`; each still sampled at its exact position in the full-size source), two
steps: 0.086, δ1 0.915, three-video mean 0.073 (δ1 0.930); the same with one step
(`pose_refine=1`): 0.088, δ1 0.914, 0.074 (δ1 0.931). On one batch (one thread, medians of
eight) the four refinements of a step took 440 ms with two steps at stride 1, 140 ms at stride
2, 75 ms with one step at stride 2, against about 1.05 s for the step without them. More steps do not buy more: the stride-2 two-step run continued to 2500
and 3000 steps gave 0.087 and 0.086 (three-video 0.075 and 0.076). The benchmark's recipe takes
the one-step stride-2 form, which costs least: the benchmark figures printed above (from
`benchmarks/results.json`) are its run.

**A second seed, and where δ1 is lost now.** One training seed says little at this scale of
difference. The recipe trained from seed 1 (a probe, one thread, 2026-12-22) gave seed 1000's
AbsRel 0.096, δ1 0.904, the three-video mean 0.084 (δ1 0.917), against 0.088, 0.914 and 0.074
from seed 0: the seed moved seed 1000's AbsRel by twice the refinement's gain on seed 0
(0.092 → 0.088). Of seed 1000's
valid pixels (the KITTI crop) that seed-1 network got 9.6 % more than 25 % wrong: 4.9 points on
the car and 4.7 on static surfaces, 3.6 of those 10 to 40 m away; half of the static ones lie within two
pixels of a depth edge, and almost all in the image's middle rows around the corridor's far end, where
the camera's own motion moves a point least (its focus of expansion). δ1 ≥ 0.93 allows 7 %: with
the car as it is, the static failures would have to fall to less than half. Two changes that did not get there
(probes, one thread, 2026-12-22): the car's pixels within 4 m sit on the sigmoid's floor (in
the stacked-frames probe below the unit came out at 34 m, so the floor of 0.0999 units is 3.4 m), but a wider range, disparity
$\\alpha\\,\\sigma + 0.01$ with $\\alpha$ = 20 or 40 instead of 10 and the same start at depth
0.2, gave 0.092 and 0.089, δ1 0.900 and 0.906 (training seed 0), the static failures up, not
down; and running each network once a step on all its inputs stacked, with BatchNorm normalising
over the whole stack (the first version of `TrainConfig(stack_frames=True)`; on one batch
DepthNet's three calls and PoseNet's four took 16 % and 24 % less time as one call each) gave
0.086 and 0.108 on training seeds 0 and 1, three-video means 0.078 and 0.091. Whether the pooled
statistics were to blame we did not trace; the stacked calls now keep them per frame (below).
Sources two frames away (`offset=2`: twice the baseline for the far surfaces), worse at 1000
steps in an earlier recipe (above), did not train at all in this one (AbsRel 0.368). Nor did the
full-size decoder (`half_res_decoder=False`: sharper depth edges, 20 % more time a step) help
the edges: 0.092, δ1 0.907, three-video 0.082 (training seed 0). The strongest refinement, two
steps on every pixel, which gave 0.082 on training seed 0, gave 0.094, δ1 0.903, three-video
0.083 on seed 1 (the recipe's one stride-2 step: 0.096, 0.904, 0.084): averaged over the two
seeds 0.088 against the recipe's 0.092, for about 40 % more time a step.

**Snapshots, and seven more changes that did not help.** Scored every 200 steps (the weight
average saved with each checkpoint; probes, one thread, 2026-12-22, training seed 0), the recipe
gave seed 1000 an AbsRel of 0.096, 0.091, 0.092, 0.084 and 0.085 from 1200 to 2000 steps, δ1
0.920, 0.915, 0.914, 0.918 and 0.914: even averaged, the network moves by about 0.005 from one
snapshot to the next, as much as most changes we try, and δ1 was highest at 1200 steps. Against
that run (0.085, δ1 0.914, three-video mean 0.075 at 2000 steps) none of these held up:
the smoothness weight $\\beta$ halved, doubled or quadrupled (0.089, 0.081, 0.098; δ1 0.904,
0.914, 0.907; the doubled one, better on this seed, gave 0.104 on training seed 1 against that
seed's 0.096); the
geometry weight $\\gamma$ doubled (0.117); Monodepth2's per-pixel minimum over the two sources
(0.091, δ1 0.908); one PoseNet pass per pair with the reverse pose its inverse, half of PoseNet's
calls (0.091, δ1 0.907); sources two frames away on every second step,
from step 1000 or from step 300, for more parallax at the far end (AbsRel worse, 0.093 and 0.091;
δ1 0.919 and 0.915: the static pixels failing δ1 fell from 3.7 % to 3.1 % and 3.6 %, but the car's rose; the
second run reached 0.088 and δ1 **0.931** at 1600 steps and lost it by 1800, a swing
of the snapshots' size); a slower weight average (0.997: 0.085, δ1 0.916, the same; its warm-up
keeps the decay near 0.99 for most of the run); and both learning rates cut to a fifth at step
1500 (0.087, δ1 0.914). Two ways to make a step cheaper did not either: channels-last
convolutions (331 ms a step on two threads against 317) and `torch.compile` of the loss, whose
first step had not finished after twelve minutes of compiling on two cores.

**The same computation, in less time.** A step's many small operations cost more than their
arithmetic on two cores, so since 2026-12-22 the recipe stacks what the release computes one
piece at a time. DepthNet runs once on the three frames and PoseNet once on the four ordered
pairs (`stack_frames=True`), but every BatchNorm layer normalises each frame's slice of the stack
with that slice's own statistics and updates its running statistics slice after slice
(`models.FrameBatchNorm2d`, switched on by `models.frames_apart`), so outputs, gradients and
running statistics are the separate calls' up to float rounding (`tests/test_train.py` checks
all three). The loss evaluates each scale's four directed pairs as two stacks
(`objective.stacked_pairs`, each pair's masked means kept apart), and the pose refinement its
four pairs in one call. On two threads (one batch a step, medians of 30 interleaved steps) a
recipe step took 376 ms before, 348 ms with the loss and refinement stacked and 313 ms with the
networks too. The benchmark's run (training seed 0, 2026-12-22) gave seed 1000 an AbsRel of
0.0843 and δ1 0.916 (the previous code's run: 0.0855 and 0.918) in 10.9 minutes at 3.08 steps/s,
on a machine whose step under the old code took 376 ms where the earlier run's took 317: about
0.9 minutes over the budget on a day like this one. Three more probes of accuracy did not
help (one thread, training seeds 0 and 1): the geometry weight $\\gamma$ at 0.25 (0.164 and 0.165,
δ1 0.842 and 0.835; at 1.0 it had been 0.117, so the paper's 0.5 sits between two worse values);
Monodepth2's smoothness on the mean-normalised disparity instead of the depth (stopped at 1200
steps with 5.2 % of seed 1000's static pixels failing δ1 against 3.3 %); and averaging the five
weight averages saved from 1200 to 2000 steps (0.088 and 0.100 against the last one's 0.085
and 0.096), so the snapshots' swing is not noise an average removes.

**One run is one draw.** Two further changes of the same kind followed: PyTorch's fused Adam
kernel (11 → 2 ms a step) and one fused update of the weight average, both the same arithmetic
rounded differently. The benchmark's run with them (training seed 0, the same day) gave seed 1000
0.0965 and δ1 0.905, against 0.0843 and 0.916 the run before. Nothing was lost in the arithmetic:
the two codes' loss histories agree to 3·10⁻⁶ at step 2 and differ by up to 0.38 by step 51. The
training is chaotic, a rounding difference grows into a different network within fifty steps,
and seven runs of this recipe (different seeds, thread counts and roundings) gave seed 1000
AbsRels from 0.084 to 0.097. A single run's figure is one draw from that spread (mean 0.089,
standard deviation 0.005), and single-run probes cannot tell apart changes smaller than about 0.01. Most of the
differences in the paragraphs above are of that size; the ones that are larger (the pyramid, the
refinement, twenty layouts, the weight average itself) are the ones the recipe kept. Two probes of
this session were clearly worse: PoseNet on half-size images (0.126 at 1200 steps) and sources two
frames away on every second step up to step 1400 only (0.102 on training seed 1, against 0.096).
Run again two days later on the same kind of machine, the benchmark repeated its figures to
the last digit (0.0965, δ1 0.9045): a machine repeats a run exactly, and the spread comes only
from arithmetic that differs. One PoseNet pass per pair instead of two, the reverse pose taken as
the inverse of the forward one (`TrainConfig(pose_passes=1)`, `train --pose-passes 1`;
Monodepth2's way), took 0.91× the step time but gave seed 1000 0.089 and 0.103 on training seeds
0 and 1, a mean over three such runs of 0.094 against 0.090 over nine runs of the recipe (two more
of them that day, training seeds 2 and 3: 0.097 and 0.094): within the spread but not better, and
the time it saves would not bring the run under ten minutes either, so the benchmark keeps the
release's two passes. Later that day, on a faster machine (3.98 training steps/s against
2.97), the same code, recipe and seed gave 0.0897, δ1 0.910, in 8.5 minutes, inside the ten-minute
budget: another draw (the figures printed at the top of this section), and with a one-thread run
of training seed 0 beside it (0.088) eleven runs of the recipe with a mean of 0.090.

**Where δ1 is lost, and where the scale settles.** δ1 counts pixels, so it is the pixels more
than 25 % off that keep it low. For the 96×320 pyramid recipe (800 steps, training seed 0, one
thread, the disparity heads' biases at 0; a probe, 2026-12-18), 11.6 % of seed 1000's pixels
within 80 m were (no crop): 5.4 points of them static surfaces 40 to 80 m away, where 58 % of
the pixels fail and every one of them is predicted *too near*; 2.3 points at 10 to 20 m; 2.1
points on the car, half of whose pixels fail. The network's depth in its own units tells part
of the story. An untrained DepthNet predicts about 0.2 everywhere (chapter 6), and monocular
training keeps roughly the scale it starts at: the median scale (metres per unit) came out near
40, the surfaces 5 to 10 m away at 0.19 units and the car's pixels within 5 m at 0.125, close
to the sigmoid's floor of 0.0999: at that scale the network cannot represent anything nearer
than about 4 m. Starting higher moves the scale (`TrainConfig(init_depth=…)`, which sets the
disparity heads' biases; not in the release). With `init_depth=0.545` (a bias of −1.5) the
scale came out near 20, the car's pixels within 5 m at 0.22 against 0.36 for 5 to 10 m, the far
surfaces failing δ1 at 31 % instead of 58 %, seed 1000's AbsRel 0.096 and δ1 0.893 against
0.108 and 0.877 for the same run with those biases at 0, the default's centre (the split and
the scale quoted above are that run's; with PyTorch's own small random biases the probe above
gave 0.096: a gain of the size of the noise). On training seed 1 the same setting gave 0.169
(0.112 in the default's probe above), with a depth range of only 0.33 to 1.7 units, and
`init_depth=1.3` (−2.5) left the network almost flat (0.81 to 1.36 units; AbsRel 0.334 on
training seed 0). A network that starts further away learns its structure more slowly, and at
this budget that costs more than the room it gains near the camera; the benchmark keeps the
default.

**Without the auto-mask.** The far surfaces are also where $M_a$ is busiest: it drops the
pixels whose error is no lower after the warp than without it, and beyond 40 m, where a frame
moves them by a fraction of a pixel, that is a quarter of them (measured at 64×224, above).
Those pixels then learn only from the smoothness term, which pulls them towards their nearer
neighbours. At 64×224 dropping $M_a$ moved AbsRel within the noise; δ1 tells more. Trained
without it (the 96×320 pyramid recipe, 800 steps, one thread, training seeds 0 and 1; probes,
2026-12-18), seed 1000's AbsRel was 0.099 and 0.122 and δ1 0.908 and 0.886; the three-video
means 0.092 and 0.108, δ1 0.907 and 0.899 (with $M_a$: 0.108 and δ1 0.877, three-video 0.104
and 0.877 on training seed 0 with the heads' biases at 0; the benchmark run 0.099 and 0.881,
three-video δ1 0.887). The far surfaces failing δ1 fell from 58 % to 23 % and 19 %, those at 10
to 20 m from 8 % to 4 % and 6 %; the car's rose from 51 % to 68 % and 69 %, mostly too far. So
$M_a$ costs this scene more pixels far away than it saves on the car: δ1 rose on both seeds,
AbsRel stayed within the noise. The benchmark run itself agrees (two threads, training seed 0,
2026-12-18; with $M_a$ → without): seed 1000 AbsRel 0.0986 → 0.1004, δ1 0.881 → 0.905,
the per-frame scale ratios' std 0.031 → 0.026, Table 5's fitness 0.646 → 0.671; the
three-video means 0.092 → 0.095, δ1 0.887 → 0.902; over 200 frames 0.081 → 0.077, δ1 0.909 →
0.934. Every static depth range's part of seed 1000's AbsRel fell (5 to 10 m 0.027 → 0.024,
beyond 40 m 0.009 → 0.007), the car's rose (0.026 → 0.035): within 3 m it now comes out
more than twice too far (bias +0.82; +0.44 at 3 to 4 m). That is not just the sigmoid's floor
of the paragraph before: started at `init_depth=0.33`, which leaves more room below the learned
scale, the car's pixels still failed δ1 at 66 % and 65 %, mostly too far (probes without $M_a$,
training seeds 0 and 1; seed 1000 AbsRel 0.115 and 0.117, δ1 0.891 and 0.897). So the benchmark now trains without $M_a$
(`long_corridor.py --auto-mask` brings it back). Its 10-minute figure could not be checked
that day: the machine ran at 0.61 steps per second, against the 1.59 of the morning's run with
$M_a$. Two other ways to spend the same 800 steps better did not help (probes without
$M_a$, one thread, training seeds 0 and 1): a cosine decay of both learning rates to zero gave
seed 1000 0.121 and 0.124, δ1 0.878 and 0.884; a depth learning rate of 1e-3 0.107 and 0.121,
δ1 0.902 and 0.876. The target is still 0.08 and 0.93; over 200 frames, where the car is in
view in a tenth of them, the run is within both.

Three more ways to spend the same budget (probes without $M_a$, one thread, 2026-12-18; seed
1000's AbsRel and δ1, then the three-video mean; the recipe itself gave 0.099, 0.908 and 0.092
on training seed 0, 0.122, 0.886 and 0.108 on seed 1). **Other batch sizes.** On two threads a
step of 8 snippets cost about 1.6× one of 4 and a step of 2 about 0.54×, so 500 steps of 8 or
1500 of 2 take about as long as the recipe's 800 of 4. Batch 8 was worse (training seed 0:
0.106, 0.882, 0.101; the far surfaces failed δ1 more often). Batch 2 lowered AbsRel on both
seeds (0.097 and 0.105; three-video 0.088 and 0.100), δ1 went both ways (0.900 and 0.901), and
a slower weight average to match the smaller steps (0.995) changed nothing (0.097, 0.902,
0.089). On a third training seed, 2, batch 2 gave 0.098, δ1 0.895, three-video 0.091 against
the recipe's 0.113, 0.877 and 0.110 (the two run side by side, 2614 s and 2547 s): lower
AbsRel on all three seeds (means 0.100 against 0.111), δ1 higher on two of them (mean 0.899
against 0.890). The benchmark's own run of it (two threads, training seed 0) did worse on seed
1000 than its batch-4 run (0.106, δ1 0.892 against 0.100, 0.905) and better over the three
videos (0.092, 0.908 against 0.095, 0.902) and over 200 frames (0.074, 0.943 against 0.077,
0.934): on one video and one run the two are within the spread that one thread against two
gives (above). **Parked cars in training.** Could the
network learn what a car near the camera looks like from cars that stand still, for which the
truth is the loss's minimum? With the car parked in every second training layout (the held-out videos
unchanged) seed 1000 gave 0.113 and 0.118, δ1 0.901 and 0.893, the three-video mean 0.097 and
0.108; its car failed δ1 at 73 % and 71 %, every failing pixel too far. That agrees with the
basin above (and with the 64×224 probes there, whose network put a *parked* test car too far
as well): near the camera even a standing car's depth is hard to find from a flat start, and
here the parked cars taught no prior that carried over to the moving one.

**A cheaper decoder.** Where does a step's time go? On two threads (on that slow day) a step of
two snippets at 96×320 took 755 ms, and DepthNet's three passes (the target and both sources)
about 460 ms of it: the tiny DepthNet's forward and backward took 154 ms, its encoder alone
26 ms. The decoder's full-size level, two 3×3 convolutions of 16 channels over all 96×320
pixels, is the most expensive piece of either network (PoseNet's four passes together cost
less than one DepthNet pass: on half-size images they would save only 9 % of a step). Stop the
decoder at half size and upsample its disparity bilinearly (`DepthNet(half_res_decoder=True)`,
`TrainConfig.half_res_decoder`, `train --half-res-decoder`; not the release) and DepthNet takes
90 ms, a step 634 ms: 2000 steps cost about what 1500 did. The loss still compares full-size
images, so a far wall's parallax is measured as finely as before; only the depth map's own
detail is halved. In probes (batch 2, one thread, 2026-12-18; seed 1000's AbsRel and δ1, then
the three-video mean) 2000 such steps gave 0.093, 0.903, 0.088 on training seed 0 and 0.099,
0.897, 0.092 on seed 1, against 1500 full-decoder steps' 0.097, 0.900, 0.088 and 0.105, 0.901,
0.100 (1822 s and 1853 s against 1955 s and 1757 s); on training seed 2, 0.093, 0.887, 0.086
against 0.098, 0.895, 0.091. Lower AbsRel on all three seeds (means 0.095 against 0.100), δ1
lower on two of them (means 0.896 against 0.899). Narrower finest levels instead (8 and 16
channels, 1875 steps in the same time) gave 0.099 and 0.897 on seed 0; 128×416 with the
half-size decoder (1250 steps in the same time) was nowhere near (0.180, 0.786).
The benchmark now trains this way (batch 2, 2000 steps, the half-size decoder; the printouts
and plots of this section are that run's): seed 1000 0.090, δ1 0.910 (the batch-4 run with the full
decoder: 0.100, 0.905), the three-video mean 0.083, δ1 0.920, over 200 frames 0.072 and 0.944;
seed 1000's scale consistency and Table 5 fitness were a little worse (std 0.037 against 0.026,
fitness 0.649 against 0.671).
On that slow day it took 20.2 minutes (1.66 steps per second); the machine's usual speed, about
2.2 times that, would make it about 9.5 minutes, not yet measured. Closer, and still short of
0.08 and 0.93.
""")

md("""
**Why the far surfaces are hard here: aliasing.** The renderer gives each pixel the colour of
one point, the ray through its centre, as a pinhole camera with infinitely small pixels would.
A real pixel averages the light over its area. The corridor's finest texture waves are 0.25
to 0.3 m long, and at 96×320 (fx ≈ 186 px) a pixel spans 0.11 m at 20 m and 0.22 m at 40 m,
more on a wall seen at a grazing angle: far away the finest waves are shorter than two pixels,
the rendered pattern aliases, and it does not move with the wall from one frame to the next.
The cell below asks the loss itself. With seed 1000's true depth and poses, each target pixel's
depth is scaled by factors f from 0.5 to 2 and both neighbours rebuild the target: at which f is
Eq. 2's error of that pixel least? Where the picture is faithful that is f = 1 for nearly every
pixel; the bars show the share of pixels whose best f lies within 10 % of the truth, for the
point-sampled frames the networks train on, for the same frames area-sampled
(`render_sequence(..., antialias=True)`: the renderer averages each texture wave over the
pixel's footprint on the surface, as a camera's pixel collects light over its area), and for
the point-sampled frames blurred by a 3×3 box (something training could do: the loss would
compare blurred images).
""")

code("""
import torch.nn.functional as F
from scdepth_mini.data.tensors import normalize
from scdepth_mini.losses import photometric_map
from scdepth_mini.warp import inverse_warp

ALIAS_FRAMES = range(1, 3) if FAST else range(1, 9)                # targets; both neighbours rebuild each
FACTORS = 1.1 ** (np.arange(-7, 8) if FAST else np.arange(-14, 15) / 2)  # 0.51 ... 1.95, 1 among them
TRUTH = int(np.argmin(np.abs(FACTORS - 1)))                         # the index of f = 1
BINS = ((5, 10), (10, 20), (20, 40), (40, 80))
n_alias = ALIAS_FRAMES[-1] + 2
point = render_sequence("corridor", n_alias, 96, 320, seed=1000)
area = render_sequence("corridor", n_alias, 96, 320, seed=1000, antialias=True)  # same depth, poses, masks
variants = {"point-sampled (as trained)": images_to_tensor(point.images),
            "area-sampled (a camera's pixel)": images_to_tensor(area.images)}
variants["point-sampled, 3x3 box"] = F.avg_pool2d(F.pad(variants["point-sampled (as trained)"], (1,) * 4,
                                                        mode="replicate"), 3, 1)
K_alias = torch.as_tensor(point.K, dtype=torch.float32)
gt_depth = torch.as_tensor(point.depths)[:, None]
static = torch.as_tensor(~point.motion_masks)[:, None]


def best_factor_shares(imgs):
    \"\"\"Per depth range: the share of static pixels whose least-error factor is within 10 % of 1,
    and the mean error at the truth (f = 1).\"\"\"
    imgs, hits, floor = normalize(imgs), {b: [] for b in BINS}, {b: [] for b in BINS}
    for t in ALIAS_FRAMES:
        errs, seen = [], []
        for f in FACTORS:
            e, v = 0, 1
            for s in (t - 1, t + 1):
                T = torch.as_tensor(np.linalg.inv(point.T_w_c[s]) @ point.T_w_c[t], dtype=torch.float32)[None]
                w = inverse_warp(imgs[s:s + 1], gt_depth[t:t + 1] * f, T, K_alias, gt_depth[s:s + 1])
                e, v = e + photometric_map(imgs[t:t + 1], w.img).mean(1, keepdim=True), v * w.valid
            errs.append(e / 2)
            seen.append(v)
        best = torch.as_tensor(FACTORS, dtype=torch.float32)[torch.stack(errs).argmin(0)]
        at_truth = errs[TRUTH]
        for lo, hi in BINS:  # static pixels in range that both neighbours see at the true depth
            sel = (gt_depth[t:t + 1] >= lo) & (gt_depth[t:t + 1] < hi) & static[t:t + 1] & (seen[TRUTH] > 0.5)
            hits[(lo, hi)].append((best[sel].log().abs() <= np.log(1.1) + 1e-6).float())
            floor[(lo, hi)].append(at_truth[sel])
    return ({b: float(torch.cat(v).mean()) for b, v in hits.items()},
            {b: float(torch.cat(v).mean()) for b, v in floor.items()})


fig, axes = plt.subplots(1, 2, figsize=(12, 3.6))
labels = [f"{lo}-{hi} m" for lo, hi in BINS]
print("share of pixels whose best f is within 10 % of the truth (Eq. 2's error at the truth)")
for i, (name, imgs) in enumerate(tqdm(variants.items(), desc="depth factors")):
    share, floor = best_factor_shares(imgs)
    x = np.arange(len(BINS)) + (i - 1) * 0.27
    axes[0].bar(x, [share[b] for b in BINS], 0.27, label=name)
    axes[1].bar(x, [floor[b] for b in BINS], 0.27, label=name)
    print(f"{name:<32}" + "  ".join(f"{l}: {share[b]:.2f} ({floor[b]:.3f})" for l, b in zip(labels, BINS)))
for ax, ylabel in zip(axes, ("share of pixels whose best f is within 10 % of 1", "Eq. 2's error at the truth")):
    ax.set_xticks(range(len(BINS)), labels)
    ax.set(xlabel="true depth (static pixels, seed 1000)", ylabel=ylabel)
axes[0].legend(fontsize=8)
plt.tight_layout()
plt.show()
""")

md("""
Nearer than 20 m nine pixels in ten put their least error within 10 % of the truth whatever
the images; beyond 20 m only about half to two thirds do on the point-sampled frames, and the
error at the truth is two to three times the near one: the aliased pattern's mismatch.
Area-sampled pixels lift the far shares to about 0.62 and 0.74 and cut the error at the truth
by about a third; the 3×3 box recovers as much at 20 to 40 m and a little less beyond 40 m.
Training on area-sampled videos did not pay, though (what `benchmarks/long_corridor.py
--antialias` runs: training, validation and scoring all area-sampled; probes, batch 2, 2000 steps,
one thread, 2026-12-19; seed 1000's AbsRel and δ1, then the three-video mean): training seed 0
gave 0.090, 0.901, 0.084 against the recipe's 0.091, 0.899, 0.082, training seed 1 0.108, 0.880,
0.102 against an earlier probe's 0.099, 0.897, 0.092; four point samples averaged per pixel
(which smooths the edges of objects too), seed 0: 0.086, 0.907, 0.079. Beyond 20 m lie only a seventh of seed
1000's pixels and a fifth of its AbsRel (0.018 of 0.090: the split below), and their better
signal did not show in 2000 steps. So the renderer keeps one ray per pixel by default, and every
figure in this book is measured that way; `antialias=True` is there for your own experiments.
Nor did training with the box pay (the loss compared 3×3-blurred images, the networks still
saw sharp ones; the same kind of probes): training seed 0 gave 0.093, 0.901, 0.083 (the
recipe's 0.091, 0.899, 0.082 above was its run beside these; the probe of the paragraph on the
decoder gave it 0.093, 0.903, 0.088: another script, and the spread of such single runs),
training seed 1 0.105, 0.876, 0.096. Nor did training without the augmentation (flip, scale,
crop): seed 0 0.094, 0.901, and a three-video mean of 0.102; nor a stronger one, up-scales to
1.3 instead of 1.15 before the crop: 0.111, 0.877, 0.099; nor a lighter structural term in
Eq. 2 (weight 0.7 instead of 0.85): 0.091, 0.909, 0.087.
""")

code("""
details = results.get("corridor", {}).get("details", {})
split, land, true_land = (details.get(k) for k in ("seed1000_split", "car_landscape", "car_landscape_true"))
if split and land and true_land:
    frames, parts = split["frames"], split["parts"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8))
    ax = axes[0]
    ax2 = ax.twinx()
    ax2.bar(range(len(frames)), [f["mover_pixels"] for f in frames], color="tab:orange", alpha=0.3)
    ax2.set_ylabel("car's share of the pixels", color="tab:orange")
    ax.plot([f["abs_rel"] for f in frames], "o-", ms=3, label="the frame's AbsRel")
    ax.axhline(split["abs_rel"], ls=":", c="gray", label=f"the video's AbsRel {split['abs_rel']:.3f}")
    ax.axhline(0.08, ls="--", c="tab:red", label="the issue's target 0.08")
    ax.set(xlabel="frame", ylabel="AbsRel", title="seed 1000, frame by frame")
    ax.set_zorder(ax2.get_zorder() + 1)
    ax.patch.set_visible(False)
    ax.legend(fontsize=8)
    axes[1].barh([p["region"] for p in parts][::-1], [p["part"] for p in parts][::-1])
    axes[1].set(xlabel="part of the video's AbsRel", title=f"the parts add up to {split['abs_rel']:.3f}")
    axes[2].plot(land["factors"], land["error"], "o-", label="trained networks (f = 1: their prediction)")
    axes[2].axvline(land["true_factor"], ls=":", c="tab:blue", label="where the car's true depth would be")
    axes[2].plot(true_land["factors"], true_land["error"], "s--", c="tab:green",
                 label="true depth and poses (f = 1: the truth)")
    axes[2].set(xlabel="factor f on the car's depth", ylabel="photometric error on the car's pixels",
                title=f"the car in frames {land['frames'][0]}-{land['frames'][-1]}")
    axes[2].legend(fontsize=8)
    plt.tight_layout()
    plt.show()
    print(f"{'region':<18} {'part':>7} {'pixels':>7} {'own AbsRel':>11} {'log bias':>9}")
    for p in parts:
        if p["pixels"]:
            print(f"{p['region']:<18} {p['part']:7.4f} {p['pixels']:7.3f} {p['abs_rel']:11.3f} {p['log_bias']:+9.3f}")
    best = lambda r: r["factors"][int(np.argmin(r["error"]))]
    print(f"least photometric error on the car: f = {best(true_land)} with the true depth and poses, "
          f"f = {best(land)} with the trained networks (their prediction is f = 1, the truth f = {land['true_factor']})")
    bias, basin = details.get("car_bias_by_depth"), details.get("parked_car_basin")
    if bias and basin:  # recorded by long_corridor.py since 2026-12-18
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
        bias = [b for b in bias if b["pixels"] >= 500]  # a few dozen pixels make no bar
        labels = [f"{b['range'][0]:g}-{b['range'][1]:g}" for b in bias]
        axes[0].bar(labels, [b["log_bias"] for b in bias], color="tab:orange")
        axes[0].axhline(0, c="k", lw=0.8)
        axes[0].set(xlabel="the car's true depth (m)", ylabel="mean log(D̂s / D)  (> 0: too far)",
                    title="the trained network's bias on the car, by distance")
        for k, r in basin.items():
            axes[1].plot(r["factors"], r["error"], "o-", ms=3, label=f"1/{k} of the size")
        axes[1].axvline(1.0, ls=":", c="gray")
        axes[1].set(xlabel="factor f on the car's true depth", ylabel="photometric error on its pixels",
                    title="a parked car within 4 m: the loss's basin, true depth and poses")
        axes[1].legend(fontsize=8)
        plt.tight_layout()
        plt.show()
else:
    print("no 'where the error sits' record in benchmarks/results.json yet (run benchmarks/long_corridor.py)")
""")

md("""
### By surface: where self-supervision loses against the true depth

Depth ranges mix surfaces that behave differently, so the benchmarks also cut seed 1000's AbsRel
by *what each pixel shows* (`benchmarks/surfaces.py`: the rays of the rendered video are cast
again and each pixel named by the primitive it hits: road, sky, right (inner) or left (outer)
wall, building, parked car, the moving car; the parts add up to the AbsRel, as above). The cell
below sets the benchmark's own run beside the ladder's rungs trained on the true depth and
with the true poses, when their records hold the split.

In the records printed below (2026-12-24, two threads, one machine: seed 1000's AbsRel 0.090
with PoseNet, 0.092 with the true poses, 0.066 trained on the true depth) the two
self-supervised runs look alike. On the **road**, 42 % of the valid pixels, self-supervision is
about as good as the true depth (own AbsRel 0.046 with PoseNet, 0.049 with the true poses, 0.044
supervised). It loses on the **building façades**, a third of the pixels (0.094 and 0.095 against
0.059; in probes the same at every distance, 5 to 10 m as much as beyond 40 m), and on the
**moving car**, 7 % of the pixels (0.34 and 0.33 against 0.20; that part alone is 0.024 of the
0.090, and the car's log bias is −0.15, too near, where supervision puts it +0.15). Between them
they hold the gap to supervision: the façades 0.011, the car 0.010, the walls 0.002, the road 0.001.
About a third of the car's pixels sit at DepthNet's least depth, 1/10.01 units (printed below; in
probes 33 % with PoseNet, 43 % with the true poses): both kinds of run learn about 37 m per unit,
so nothing nearer than 3.7 m can be predicted, while the car comes closer than 3 m. (A wider
disparity range did not help, section above: freed from the floor, the car's pixels go to the
loss's own minimum, $c/(c+v)$ of their depth, which is as wrong.)

That also corrects the reading of the error map in *PoseNet's direction* above. The left façades
too far and the right ones too near are there **with the true poses** as well (probes, one
thread, training seed 0, 2026-12-24: mean log bias on the buildings in the left third of the image +0.04 to +0.06, in the right third −0.03 to −0.10),
and a milder version even in the network trained on the true depth (+0.01 to +0.04, −0.05 to
−0.09): part of it is this layout, which all three networks generalise to in the same
direction, and the rest is what the photometric loss teaches, not (only) PoseNet's misplaced
focus of expansion. The refinement's gain (0.092 → 0.088 on that seed) is real, but it is not
evidence for that explanation. Two probes aimed at the façades did not help (one thread,
training seeds 0 / 1, against the recipe's 0.088 / 0.096): no horizontal flip in the augmentation
(the corridor always turns right, with the oncoming lane on the left; flipping makes half of
the training videos mirror worlds) 0.086 / 0.103, three-video means 0.086 / 0.091 (the recipe's
0.079 / 0.084); and a **second-order** edge-aware smoothness on the mean-normalised disparity
instead of the release's first-order one on depth (zero on any plane, and this scene is built
of planes, boxes and two gently curved walls, so it should not flatten a façade seen at a slant) 0.094 / 0.102, three-video
0.080 / 0.089. Nor did training at 128×416 with four pyramid scales for 1200 steps (about the
recipe's time): 0.101 / 0.112. SSIM over 5×5 windows instead of 3×3 (both terms of Eq. 3;
patched, the same probes) gave 0.088 / 0.094 and three-video means 0.078 / 0.084, within the
spread of the recipe's own 0.088 / 0.096 and 0.079 / 0.084, with δ1 lower on both seeds (0.907
/ 0.897 against 0.916 / 0.904).

(Since the floating mask below, the benchmark's run in the printout is the recipe *with* it,
while the two rungs beside it were trained without: its record of 2026-12-24, seed 1000 0.0884,
puts the road at 0.042, the buildings at 0.084, the car at 0.40, and 17 % of the car's pixels at
the least depth.)
""")

code("""
bounds = results.get("supervised_bound", {}).get("details", {})
rungs = {"trained on the true depth": bounds.get("supervised 20 layouts seed1000_surfaces"),
         "true poses": bounds.get("gt poses 20 layouts seed1000_surfaces"),
         "PoseNet (the benchmark's run)": details.get("seed1000_surfaces")}
rungs = {name: rows for name, rows in rungs.items() if rows}
if rungs:
    names = [r["surface"] for r in next(iter(rungs.values()))]
    fig, axes = plt.subplots(1, 2, figsize=(13, 3.6))
    for i, (rung, rows) in enumerate(rungs.items()):
        by = {r["surface"]: r for r in rows}
        x = np.arange(len(names)) + (i - (len(rungs) - 1) / 2) * 0.27
        axes[0].bar(x, [by[n]["part"] if n in by else 0 for n in names], 0.27, label=rung)
        axes[1].bar(x, [by[n]["abs_rel"] if n in by else 0 for n in names], 0.27, label=rung)
    for ax, ylabel in zip(axes, ("part of seed 1000's AbsRel", "the surface's own AbsRel")):
        ax.set_xticks(range(len(names)), names, rotation=20)
        ax.set(ylabel=ylabel)
    axes[0].legend(fontsize=8)
    plt.tight_layout()
    plt.show()
    print(f"{'':<38}" + "".join(f"{n:>12}" for n in names))
    for rung, rows in rungs.items():
        by = {r["surface"]: r for r in rows}
        print(f"{rung + ', part':<38}" + "".join(f"{by[n]['part']:12.4f}" if n in by else f"{'':>12}" for n in names))
        print(f"{'  log bias':<38}" + "".join(f"{by[n]['log_bias']:+12.3f}" if n in by else f"{'':>12}" for n in names))
    if "car_at_depth_floor" in details:
        print(f"the benchmark's run put {details['car_at_depth_floor']:.0%} of the car's pixels at DepthNet's least depth")
else:
    print("no surface split in benchmarks/results.json yet (run benchmarks/long_corridor.py and "
          "benchmarks/long_supervised_bound.py)")
""")

md("""
### Does the loss keep the truth?

The ladder compares networks trained from scratch. A sharper question: if a network *starts*
at the answer, does the self-supervised loss keep it there? We started from the DepthNet trained on
the true depth (seed 1000 AbsRel 0.066, δ1 0.960) and trained on with the benchmark's loss, scoring
seed 1000 as we went (probes, one thread, 2026-12-24; the weight average at each quarter of the
run; `benchmarks/corridor_recipe.md` lists them all):

| trained on from the supervised network with | AbsRel after ¼, ½, ¾, all of the run |
|---|---|
| PoseNet (1000 steps) | 0.087, 0.083, 0.087, 0.083 |
| the true poses (500 steps) | 0.077, 0.077, 0.080, 0.082 |
| the true poses, no smoothness | 0.104, 0.100, 0.095, 0.092 |
| the true poses, **no moving car** (start 0.051) | 0.062, 0.056, 0.053, **0.051** |
| the true poses, the car's pixels **dropped** (an oracle mask) | 0.087, 0.077, 0.084, 0.081 |

Even with perfect poses the loss walks away from the truth, and what pulls is the oncoming car:
with no car in the videos the network stays where supervision put it. Dropping the car's
pixels from the loss (with the true motion masks, which no real training run has) keeps the
static scene at the supervised level too (road, walls, buildings and parked cars: 0.0513 of the
AbsRel against the supervised network's 0.0515; 0.0606 with the car in the loss), but the car
itself, given no signal, goes too far (its own AbsRel 0.42). With the car in the loss its pixels
drag their surroundings: static pixels within 10 px of the car have |rel| 0.138 after this
fine-tune, 0.063 with the car dropped, 0.074 in the supervised network and 0.127 in the
benchmark's run.

From scratch the oracle does **not** help, though: the benchmark's recipe with the car's pixels
dropped (training seed 0) gave seed 1000 0.118, its static parts 0.0629 against the recipe's
0.0630, and the car 0.78. Started from nothing, the static scene settles about 0.012 above the
supervised level whether the car is in the loss or not. So two obstacles stand between the
recipe's 0.090 and the issue's 0.08: the car (about 0.010, and it cannot be seen by the loss,
above), and a static-scene optimum that training from scratch does not find.

We also tried a prior that is **not** in the paper: the loss's favourite depth for the oncoming
car, $c/(c+v)$ of the true one, makes the car *float* (its lowest pixels nearer than the road just
beneath them), which nothing in a static street does below the horizon. A hinge penalising a
pixel that is nearer than the pixels 1, 2 and 4 rows beneath it (by more than 10 % in depth)
removed the floating, but by pulling the road under the car nearer rather than the car further:
seed 1000 0.090 and 0.0885 (weights 5 and 20; the recipe 0.088 on that training seed), the car
0.43 and 0.30 (0.36). Pushing only the upper pixel (the lower one detached) ran the whole depth
map off to a constant (0.368): every noisy pixel early in training is pushed further until the
disparity's sigmoid saturates. Restricted to the lower half of the image and measured against the
farthest pixel beneath (both free), 0.090, the car 0.35. Not adopted as a loss.

### A mask for floating pixels (not in the paper)

What did work is the same observation used as a **mask** instead of a loss. The self-discovered
mask $M_s$ cannot find the oncoming car, because its wrong depth is geometrically consistent; but
that wrong depth has a tell of its own: the car floats. `masks.floating_mask(depth, K, margin)`
marks a pixel when it lies below the horizon (rows under $c_y$; the camera upright) and its depth is
nearer, by more than `margin` in log depth, than the farthest pixel beneath it in its column:

$$F(p) = [\\,y_p > c_y\\,]\\;\\Big[\\log D(p) < \\max_{q \\text{ below } p} \\log D(q) - m\\Big].$$

Nothing standing on the ground does that below the horizon: the road recedes upwards, upright faces
keep their depth, tops of objects recede. With `LossConfig(floating_margin=0.15)` the marked pixels
of each target leave the photometric and geometry means (`train --floating-mask 0.15`, from step
`floating_start` = 500, once DepthNet's depth has a shape). On the true depth of seed 1000 it marks
0.001 % of the pixels; on the benchmark's network (before this change) 1.3 %, 93 % of them on the
car (29 % of the car's pixels). Overhangs lower than the camera (a table, a truck's bed) would be
marked too: this is a prior about streets, and the release has nothing like it.

In probes (one thread, 2026-12-24) it helped where the oracle mask did, without any ground truth:
trained on for 500 steps from the benchmark's network of training seed 0, seed 1000 went from
0.088 to **0.077**, δ1 0.916 → **0.931** (the same 500 steps without the mask: 0.088, δ1 0.907),
the static parts from 0.064 to 0.054. From scratch (the recipe with the mask from step 500) it gave
0.0886 / 0.0904 on training seeds 0 / 1 (the recipe 0.088 / 0.096), δ1 0.926 / 0.921 (0.916 /
0.904), three-video means 0.073 / 0.076 (0.079 / 0.084), δ1 0.937 / 0.930 (0.925 / 0.917). The
static scene gains (seed 0: 0.058 against 0.063) and the car loses some of it back: masked while it
floats, it is pulled by smoothness towards what surrounds it and ends up too far more often (own
AbsRel 0.43 against 0.36). Since 2026-12-24 the benchmark's recipe drops floating pixels (the ladder's
rungs above were measured before this change).

### Setting floating pixels back on the ground (not in the paper)

A dropped pixel gets no photometric signal at all, so nothing says where the car *should* be; the
same street prior does. An object standing on the road has, on its upright faces, the depth of the
road at its foot, and for a floating pixel that is (about) the farthest depth beneath it. The
ground-contact term `losses.ground_contact_loss(depth, K, margin)` pulls the floating pixels there:

$$L_C = \\frac{1}{N}\\sum_p F(p)\\,\\Big(\\max_{q \\text{ below } p} \\log D(q) - \\log D(p)\\Big),$$

the maximum held fixed (no gradient), so only the floating pixel moves, and only outwards. It is
`LossConfig(w_contact=1.0)` with the floating mask's margin (`train --floating-mask 0.05 --contact 1`),
from the same step 500, on the target's depth at each loss scale. Unlike the hinges above it acts on
pixels the mask has already found, after DepthNet has a shape, and it never pulls the road nearer.
The mask's margin falls to 0.05 with it: on the true depth of a rendered corridor that still marks
0.003 % of the pixels (aliasing), the same as 0.15.

In probes (one thread, 2026-12-24, against the recipe with the 0.15 mask alone: seed 1000 0.0886 /
0.0904, δ1 0.926 / 0.921 on training seeds 0 / 1), the term with margin 0.15 gave 0.0862, δ1 0.930
(seed 0); with margin 0.05 **0.0819 / 0.0874, δ1 0.941 / 0.929**, three-video means 0.067 / 0.075
(0.073 / 0.076); the mask at 0.15 and the pull from 0.05 0.0805 / 0.0896. Most of the gain is the
static scene's (the building façades 0.073 against 0.082), and the car at 7 to 13 m is now about
right (own AbsRel 0.06 to 0.17 per frame). What remains is the car within 5 m: it passes beside the camera, its
foot below the image, at 2 to 4 m, and DepthNet cannot go that near. These runs learn about 42 to
50 m per unit of depth, so the network's least depth, 1/10.01 units, is 4 to 5 m; in the last
frames of the pass the car is 1.4 to 2.6 times too far, some of it at that floor, and those five frames
alone hold about 0.022 of seed 1000's AbsRel (training seed 0). A wider disparity range (20·sigmoid + 0.01, patched,
started at depth 0.2) gave 0.0712, δ1 0.931 on training seed 0, but collapsed to a flat depth
(0.426) on seed 1 and gave 0.0976 on seed 2: not adopted. Started from the default depth, the same
range does not lower the floor in metres at all: the runs learned 78 and 101 m per unit (against
36 to 50), so the least depth stayed at 4 to 5 m. DepthNet learns the same sigmoid outputs whatever
the range, and PoseNet's translation absorbs the unit: with every term of Eq. 1 blind to scale,
no term of Eq. 1 prefers one unit over another (but two of the recipe's additions do, the next section
shows). Nor is the floor the whole story: in the pass's
last frame the car's face is predicted at about 6.5 m (true 2.4 m), not at the floor but at the
depth of the road beside it. So near, its texture is magnified into a nearly uniform green, the
photometric error barely changes with its depth, and smoothness carries the neighbours' depth over
it. Showing the network more of such frames (every second training layout started eight frames
later, so that it ends with the car passing and leaving) made the car worse (own AbsRel 0.50 and
0.69 against 0.29 and 0.43). With weight 1 the term gave 0.0872 /
0.0890 on training seeds 2 / 3 as well (δ1 0.933 / 0.931); weight 2 gave 0.0782 / 0.0854 / 0.0822 / 0.0890 on seeds
0 / 1 / 2 / 3 (δ1 0.941 / 0.932 / 0.936 / 0.932; mean 0.0837 against weight 1's 0.0864), the
three-video means about the same (0.068 / 0.075 / 0.071 / 0.075). Two more seeds of the same recipe, 4 and 5,
gave 0.0952 and 0.1062 (δ1 0.925, 0.914): over six seeds the mean is 0.0894 and one run of six is
below 0.08, so a single run's figure, the benchmark's included, is one draw from a wide spread. Since 2026-12-24 the benchmark's recipe pulls floating pixels onto the ground (margin 0.05,
weight 2); its run is the `corridor` record printed in section 5's cells (with weight 1 the same
run gave 0.0807, δ1 0.940: the two weights are not told apart by one run).
""")

md("""
### What sets the unit (not in the paper)

Multiply every depth and every translation by the same $f$: each warp lands on the same pixel, so
the photometric, geometry and smoothness terms keep their value. A function that keeps its value
under $x \\to f x$ has, by Euler's theorem, no slope along that direction: $\\sum_i x_i\\,\\partial L/\\partial x_i = 0$.
Nothing in Eq. 1 prefers one unit (metres per depth unit) over another, and training drifts along
that flat valley only where some term is *not* blind to the scale. Three of the recipe's
additions are not, in their gradients:

* the pose refinement's correction $D$ is a constant for the gradient, held in the network's
  unit: shrink the scene and that fixed translation counts for more, continuing the damped
  Gauss-Newton step, so the refined loss slopes towards a *nearer* scene;
* the ground-contact term holds the ground beneath a floating pixel fixed, in the same unit: its
  pull on the floating pixels is also a push of the whole scene *further*;
* the pose cycle's translation residual is in the network's unit: a small pull *nearer*.

The cell below measures it: $s = \\log f$ on both networks' outputs, $dL/ds$ by autograd for each
weighted term, on the shipped corridor checkpoint with the recipe's loss switches, with PoseNet's
poses and with the refined ones (`benchmarks/scale_slopes.py` prints the same for any checkpoint;
`tests/test_scale_blind.py` checks which terms are blind).
""")

code("""
from scdepth_mini.data.snippets import step_batches
from scdepth_mini.data.sources import training_datasets
from scdepth_mini.train import SnippetModel, snippet_terms

depth_s, pose_s, cfg_s = load_checkpoint(shipped_checkpoint("corridor"))
cfg_s = replace(cfg_s, train_frames=30 if FAST else 150, train_sequences=2 if FAST else 10, pose_refine=1,
                pose_refine_stride=2, loss=replace(cfg_s.loss, w_pose_cycle=0.5, floating_margin=0.05, w_contact=2.0))
slope_data, _ = training_datasets(cfg_s)
s = torch.zeros((), requires_grad=True)

class OnScale(torch.nn.Module):
    \"\"\"Both networks' outputs with every depth and translation multiplied by exp(s).\"\"\"
    def __init__(self, model):
        super().__init__()
        self.model = model
    def forward(self, img_tgt, imgs_src):
        d, ds, p, pi = self.model(img_tgt, imgs_src)
        f = s.exp()
        move = lambda P: torch.cat([P[:, :3] * f, P[:, 3:]], 1)
        return d * f, [x * f for x in ds], [move(P) for P in p], [move(P) for P in pi]

def slope_table(batches, refine):
    model = OnScale(SnippetModel(depth_s, pose_s).train())
    w = cfg_s.loss.term_weights()
    got = {k: [] for k in w}
    for _, batch in zip(range(batches), step_batches(slope_data, 2, 0, range(batches), lambda x: x, 0)):
        terms = snippet_terms(model, batch, cfg_s, "cpu", refine=refine)
        for k in w:
            got[k].append(float(torch.autograd.grad(w[k] * getattr(terms, k), s, retain_graph=True)[0]))
    return {k: np.mean(v) for k, v in got.items()}

plain, refined = (slope_table(3 if FAST else 12, refine) for refine in (False, True))
print(f"{'term':10s}  dL/ds, PoseNet's poses   refined poses")
for k in plain:
    print(f"{k:10s}  {plain[k]:+.1e}               {refined[k]:+.1e}")
""")

md("""
Photometric, geometry and smoothness have no slope with PoseNet's poses (rounding only); at the
refined poses the photometric term slopes upwards (twelve batches of the recipe's frames in
`benchmarks/scale_slopes.py`: $+6.8\\cdot10^{-3}$; on the recipe's own networks $+2.8\\cdot10^{-2}$),
and the contact term downwards wherever pixels float ($-9.4\\cdot10^{-3}$ there, $-2\\cdot10^{-2}$ on
the recipe's networks; the few frames of the cell's fast mode may have none): two of our own
additions pulling the unit in opposite directions, the refinement the stronger. That is why a
wider disparity range did not lower the least depth in metres: the refinement took the scene down
to the new floor. On the recipe's seed-4 network the road in the image's bottom row, 5.8 m away,
sat at 1.16× DepthNet's least depth.

Take the slopes out of the gradients and keep every value (probes, patched: the refinement's
translation times $|t_T| / \\mathrm{sg}(|t_T|)$, the contact term's ground moved with the frame's
mean log depth, the cycle's translation residual weighed relative to the pair's step length) and
the unit is the start's and the data's: 26 to 43 m per unit instead of 36 to 50. Tying the
refinement alone let the contact term run away with it (6.8 and 25.8 m per unit). But it is not
better. All three tied gave seed 1000 0.0757 / 0.0926 / 0.0779 / 0.0829 / 0.1046 / 0.0882 on training
seeds 0 to 5, mean 0.0870 against the recipe's 0.0894, δ1 mean 0.927 against 0.930; a second form
(the cycle weighed per pair) 0.1032 / 0.0787 / 0.0915 / 0.1016 on seeds 1 to 4, mean 0.0938 against
0.0880, δ1 0.923 against 0.931, and a run of the benchmark script with it (seed 0, two threads)
0.0744 — the only such run under 0.08 — with δ1 0.9297, just short of 0.93 (not the record
section 5 prints, which is the recipe's). The floor had been doing
something useful: at 4 to 5 m it also kept the oncoming car at 3 to 6 m from its loss minimum,
$c/(c+v)$ of its depth, *nearer* than it is. With the unit free the car went there (log bias
−0.21 to −0.46 at 3 to 6 m, against +0.21 at 3 to 4 m and −0.18 from 5 m in a run of the
recipe), and its pixels failed δ1.
The recipe keeps the pull. A prior that holds an oncoming car off its too-near minimum on
purpose, rather than by the accident of where the unit settles, is the open question.
""")

md("""
### One depth for the car's face

Which runs meet 0.08, then? Look at the oncoming car's last seven frames in seed 1000, where it
comes from 4.7 m to 2.4 m and fills up to a fifth of the image. Every network we probed gives its
face about **one depth in all seven frames**, whatever its range: either near, 2.7 to 3.2 m, at or
close to DepthNet's least depth, or far, 5.5 to 6.5 m, about the depth of the road in the image's
bottom row. Over 28 runs (the recipe and its probes) the face's depth in frame 17 (true 3.2 m) and
seed 1000's AbsRel correlate at 0.88: seven near runs average 0.078 (five of them ≤ 0.08), eighteen
far ones 0.097 (none). The spread between training seeds *is* this choice, and which way a run goes
follows its training layouts more than the change probed.

It is not the loss that holds the car far. Scale the car's depth by $f$ in a far network's own
close-car training snippets (at PoseNet's poses) and the total loss keeps falling down to $f = 0.4$ (the photometric
term wants the static-scene answer, $c/(c+v)$ of the true depth; geometry and contact resist less).
Checkpoints show when the choice is made: by step 500 the refinement's pull (above) has pressed
the road in the bottom row to the least depth, and the car's face sits on the road's depth. Later
the road relaxes; on training seed 0 the face leaves it between steps 1250 and 1750 (6.3 → 4.4 m),
on seed 1 it never does (nor without the refinement and its pull at all: the far seeds stay far). A network that has to *learn* that a uniform green blob can be nearer than
the nearest road does so late or not at all, and the near answer it finds is the loss's too-near
minimum held up by the floor. The cell plots it for the benchmark's run (the record section 5
prints); the run recorded on 2026-12-25 is a near one, its face at 3.5 to 3.6 m from frame 14 to 19
(true 4.7 to 2.8 m), at 5.9 m in frame 20 (true 2.5 m).
""")

code("""
rows = details.get("car_depth_by_frame")
if rows:
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot([r["frame"] for r in rows], [r["true_m"] for r in rows], "k.-", label="true")
    ax.plot([r["frame"] for r in rows], [r["pred_m"] for r in rows], "C3.-", label="predicted (median-scaled)")
    ax.set(xlabel="seed 1000 frame", ylabel="the car's median depth (m)", title="the oncoming car in the benchmark's run")
    ax.legend(); plt.show()
else:
    print("no 'car_depth_by_frame' in benchmarks/results.json yet (run benchmarks/long_corridor.py)")
""")

md("""
### Less SSIM at the end (not in the paper)

What does let a far face go? Train a far network on for 300 steps with one part of the loss changed
at a time: without $M_s$, without $L_G$, without smoothness the face stays on the road (5.4 to 6 m
in frame 17); with Eq. 2's L1 part alone, no SSIM, it comes to 4.5 m and seed 1000's AbsRel drops
from 0.097 to 0.084. The reason is in the gradients. On a nearly uniform face SSIM's window
statistics say little, and SSIM's gradient lives on the textured road and walls; L1's reaches the
car's colour. On the far network's close-car training snippets both push the car nearer about
equally (a signed sum of 2.6 with L1, 2.2 with SSIM), but relative to the gradient on the static
scene below the horizon the push is 0.28 with L1 and 0.085 with SSIM. Adam takes steps of about the
same size whatever the gradient's scale, so what counts is that share: the car is three times
louder under L1. The cell measures the same two sums on the shipped checkpoint (a smaller, shorter
run than the recipe's; its share need not be three times), at seed 1000's frames with the car
within 4 m.

Trained with L1 alone from the start the car does come near, but the façades and the road lose
their sharpness (δ1 0.91). With L1 alone for the last 300 steps seed 1000's AbsRel falls on three
of four training seeds (mean 0.080 against 0.085), but δ1 slips (mean 0.930 against 0.934: the left
wall and the buildings lose it).
SSIM at half weight, 0.5 instead of 0.85, for the last 300 steps keeps both: over six training
seeds seed 1000's AbsRel averages 0.086 (0.089 before), better on five of six, and δ1 0.933 (0.930).
The recipe does that now (`TrainConfig.late_ssim_start` 1700, `late_ssim_weight` 0.5; the probes and
their figures are in benchmarks/corridor_recipe.md), and its benchmark run meets all three targets.
Two of the six seeds meet 0.08 as well; on the others the car's face still sits too far, so the
choice above remains the spread between runs.
""")

code("""
from scdepth_mini.data import render_for
from scdepth_mini.data.tensors import normalize
from scdepth_mini.objective import snippet_loss

car_seq = render_for(cfg_s, 40, 1000)
K_car = torch.as_tensor(car_seq.K, dtype=torch.float32)
car_model = SnippetModel(depth_s, pose_s).eval()
full_size = lambda d: d if torch.is_tensor(d) else d[0]
for name, w in (("L1 alone", 0.0), ("SSIM alone", 1.0)):
    loss_w = replace(cfg_s.loss, num_scales=1, ssim_weight=w, floating_margin=None, w_contact=0.0)
    car = static = 0.0
    for t in (17,) if FAST else range(15, 20):
        imgs = normalize(images_to_tensor(car_seq.images[t - 1:t + 2]))
        tgt, srcs = imgs[1:2], [imgs[0:1], imgs[2:3]]
        with torch.no_grad():
            d_t, d_s, P, P_inv = car_model(tgt, srcs)
        log_d = full_size(d_t).log().requires_grad_(True)
        photo = snippet_loss(tgt, srcs, log_d.exp(), [full_size(d) for d in d_s], P, P_inv, K_car, loss_w).photo
        g = torch.autograd.grad(photo, log_d)[0][0, 0]   # > 0: the loss wants that pixel nearer
        on_car = torch.as_tensor(car_seq.motion_masks[t], dtype=torch.float32)
        below = (torch.arange(g.shape[0])[:, None] > car_seq.K[1, 2]).float()
        car += float((g * on_car).sum())
        static += float((g.abs() * (1 - on_car) * below).sum())
    print(f"{name:10s}: push on the car {car:+.3f}, |gradient| on the static scene below the horizon "
          f"{static:.3f}, share {car / static:+.3f}")
""")

md("""
> **Paper vs released code — evaluation**
>
> * **Two depth-metric scripts:** the release's `eval_depth.py` (published tables;
>   `protocol="paper"`: min depth 1e-3, inverse-depth bilinear resize, no NYU crop, scale
>   *then* clamp) and `compute_errors` used during training (`protocol="train"`: min depth
>   0.1, nearest resize, NYU crop, clamp *then* scale with the lower median). They give
>   different numbers for the same prediction (section 1).
> * **Scale consistency:** the paper argues with Table 5 and trajectories; the code's only
>   number is the std of the per-frame ratios divided by their median.
> * **Table 5's fitness:** the caption divides inliers by the *target* cloud's size;
>   Open3D's `evaluate_registration`, which produced the numbers, divides by the
>   **source** cloud's size. The library follows Open3D. The paper's threshold is metric;
>   ours is 2 % of the median predicted depth, since our networks' unit is arbitrary.
""")

md("""
## Summary

* Monocular depth is evaluated after per-image median scaling; the paper protocol's
  crop, caps, resize and clamp order are part of the number.
* Per-image scaling hides scale drift; the per-frame ratios and the Table 5 registration
  fitness expose it.
* The corridor benchmark's remaining error sits on the oncoming car and on the building
  façades (by surface, the road is learned as well as from the true depth), far surfaces with
  little parallax the hardest. Near the camera the photometric loss's basin is a few per
  cent of the depth wide, so the car stays too far; compared on downsampled images the basin
  widens, and the loss's own minimum for an oncoming car, 0.6× its depth, wins instead.
  More pixels give the far surfaces more parallax; at 96×320 three loss scales compared on
  downsampled images cost less than two upsampled ones and no longer hurt the near surfaces,
  which is how the benchmark trains since 2026-12-18 (AbsRel lower, δ1 not higher).
* Started at the supervised answer, the self-supervised loss keeps it only when the oncoming car
  is out of the loss; from scratch the static scene settles about 0.012 above the supervised
  level even then: the car and that optimum are what stand between the recipe and AbsRel 0.08.
* An oncoming car put at $c/(c+v)$ of its depth floats above the road; dropping the pixels that
  float (a street prior, not in the paper) lowered the three-video AbsRel by about 0.007 and
  raised δ1 by about 0.013 in probes, and pulling them out onto the ground at their foot lowered
  seed 1000's AbsRel by about 0.005 more; the benchmark trains with both. What is left is mostly
  the car within 5 m, passing beside the camera with little texture to hold on to.
* Eq. 1 is blind to a global scale, so any term that is not steers the unit the networks learn:
  our pose refinement pulls the scene down to DepthNet's least depth and the ground-contact term
  pushes it away. Taking that slope out of their gradients leaves the unit to the start and the
  data, but over several seeds it was no better: the floor it removes also held the oncoming car
  off its too-near loss minimum.
* A network that has once put the close car on the road keeps it there: SSIM's gradient lives on
  texture, and the car has little. Eq. 2 with SSIM at 0.5 instead of 0.85 for the last 300 steps
  gives L1, which sees the car's colour, more say; over six training seeds seed 1000's AbsRel fell
  by about 0.004 and δ1 held, and the benchmark trains that way (its run meets AbsRel ≤ 0.08, δ1 ≥
  0.93 and 10 minutes; two of the six seeds do too).
* Which of Table 2's and Table 5's claims reproduce in miniature is printed in section 5
  from the measured records, with the spread between seeds next to each gap: at this
  budget, one seed's difference is often smaller than the noise.

**Exercises:** `exercises/ch09_evaluation.ipynb` (`exercises/ch09_*.ipynb`) — median-scaled
depth errors and the per-frame scale ratios of a video.
Next, chapter 10 chains PoseNet's poses into visual odometry.
""")

code("""
print(f"chapter run time: {time.perf_counter() - T_START:.1f} s")
""")


TARGET, render = CH.target, CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
