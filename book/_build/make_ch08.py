"""Write book/08_training.ipynb: no outputs, nbformat 4.5, stable cell ids.

Run from anywhere: ``.venv/bin/python book/_build/make_ch08.py``. ``--check`` only compares. The
notebook is the generated artefact; edit this script, not the notebook.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402  (book/_build/nbgen.py: render() and main() shared by the chapters)

CH = nbgen.Chapter("08", "08_training.ipynb")
md, code = CH.md, CH.code



md("""
# 08 · Training the full objective

Everything is in place: warping (02), photometric and smoothness terms (03), geometry
consistency (04), the masks (05), the networks (06) and snippets (07). Eq. 1 of the paper
(§3.1) combines them,

$$L = \\alpha\\, L_P^M + \\beta\\, L_S + \\gamma\\, L_G, \\qquad (\\alpha, \\beta, \\gamma) = (1, 0.1, 0.5),$$

and §5.1 (*Training details*) says how it is used: three-frame snippets, projections
"from the second frame to others and reverse them again". This chapter evaluates the
objective on one batch pair by pair, trains the networks, draws the training curves, and
ends with an explorer of the three weights.
""")

code("""
%matplotlib inline
import os
import time

FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import display

import scdepth_mini.checkpoint as ckpt
from scdepth_mini import LossConfig, snippet_loss
from scdepth_mini.data import images_to_tensor, normalize, render_sequence
from scdepth_mini.data.snippets import SnippetDataset, collate
from scdepth_mini.demo_model import shipped_checkpoint
from scdepth_mini.models import DepthNet, PoseNet
from scdepth_mini.inference import predict_depths
from scdepth_mini.train import SnippetModel, TrainConfig, load_checkpoint, train
from scdepth_mini.viz import image_grid, training_curves
from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

torch.set_num_threads(2)
T_START = time.perf_counter()
print("fast mode:", FAST)
""")

md("""
## 1 · Eq. 1 over a snippet: four directed pairs

For a snippet $[I_{t-1}, I_t, I_{t+1}]$, DepthNet runs on all three frames and PoseNet
twice per source — once for $T_{src,tgt}$ and once, with the images swapped, for
$T_{tgt,src}$. Each source then gives two **directed pairs**, each with its own warp,
$D_\\text{diff}$, masks and masked means:

| pair | reconstructs | from | pose |
|---|---|---|---|
| 1 | $I_t$ | $I_{t-1}$ | PoseNet($I_t$, $I_{t-1}$) |
| 2 | $I_{t-1}$ | $I_t$ | PoseNet($I_{t-1}$, $I_t$) |
| 3 | $I_t$ | $I_{t+1}$ | PoseNet($I_t$, $I_{t+1}$) |
| 4 | $I_{t+1}$ | $I_t$ | PoseNet($I_{t+1}$, $I_t$) |

$L_P^M$ and $L_G$ are the **sums** of the four pair values; $L_S$ is the edge-aware
smoothness of all three depth maps, summed. `snippet_loss` returns the totals and the pairs.
""")

code("""
cfg_shipped = load_checkpoint(shipped_checkpoint("corridor", "full"))[2]
H, W = cfg_shipped.height, cfg_shipped.width                    # 64 x 224, the shipped models' size
seq = render_sequence("corridor", 8, H, W, seed=1000, num_moving=1)
batch = collate([SnippetDataset(seq)[i] for i in (1, 3)])         # B = 2 snippets
img_tgt = normalize(batch.img_tgt)                                # (2,3,H,W), what networks and losses see
imgs_src = [normalize(batch.imgs_src[:, s]) for s in range(2)]    # 2 x (2,3,H,W)


def objective(depth_net, pose_net, cfg=LossConfig()):
    \"\"\"snippet_loss of the batch with these networks (eval mode, no gradient).\"\"\"
    model = SnippetModel(depth_net, pose_net).eval()
    with torch.no_grad():
        depth_tgt, depths_src, poses, poses_inv = model(img_tgt, imgs_src)
        return snippet_loss(img_tgt, imgs_src, depth_tgt, depths_src, poses, poses_inv, batch.K, cfg)


torch.manual_seed(0)
untrained = objective(DepthNet("tiny"), PoseNet("tiny"))
trained_nets = load_checkpoint(shipped_checkpoint("corridor", "full"))[:2]
trained = objective(*trained_nets)
names = ["t <- t-1", "t-1 <- t", "t <- t+1", "t+1 <- t"]
print(f"{'pair':<10}{'photo untrained':>17}{'photo trained':>15}{'L_G untrained':>15}{'L_G trained':>13}")
for n, pu, pt in zip(names, untrained.pairs, trained.pairs):
    print(f"{n:<10}{float(pu.photo):>17.4f}{float(pt.photo):>15.4f}{float(pu.geometry):>15.4f}{float(pt.geometry):>13.4f}")
for name, terms in (("untrained", untrained), ("trained", trained)):
    print(f"{name:>9}: total {float(terms.total):.4f} = 1.0 x {float(terms.photo):.4f} (sum of 4 photo) "
          f"+ 0.1 x {float(terms.smooth):.4f} + 0.5 x {float(terms.geometry):.4f}")
""")

md("""
Two things to notice. An untrained network already has a **small $L_G$**: its depth is
nearly constant (chapter 06), and a constant depth is perfectly consistent with itself —
$L_G$ alone cannot teach depth, it only ties the frames' scales together once the
photometric term has given depth some structure. And the photometric term is several
times larger for the untrained network: that gap is what training closes.

## 2 · Training

`train(TrainConfig)` renders the training video and a held-out validation video (another
layout), then repeats: a batch of augmented snippets, the forward pass above, Eq. 1, one
Adam step. A tqdm bar shows the loss terms; validation (AbsRel, δ1 on the held-out video)
runs every `val_every` steps.

* **fast mode** (`SCDEPTH_FAST=1`, what CI runs): two steps of the `cpu-tiny` preset
  with batch 1, just to see the loop run, and then the **shipped** checkpoint `corridor_full`
  (800 steps of `cpu-small` at 64×224, about 5 minutes on 2 cores) is used for the rest.
* **otherwise**: a real `cpu-tiny`-sized run of 300 steps at 64×224 with the shipped
  models' learning rate (1200 steps took over 15 minutes on 2 cores; the cell prints its time).
""")

code("""
if FAST:
    cfg = TrainConfig.preset("cpu-tiny", steps=2, batch_size=1, train_frames=6, val_frames=3)
else:
    cfg = TrainConfig.preset("cpu-tiny", steps=300, lr=5e-4, batch_size=4, val_every=100)
print(cfg.scene, f"{cfg.height}x{cfg.width}", "steps", cfg.steps, "batch", cfg.batch_size, "lr", cfg.lr,
      "encoder", cfg.encoder)
result = train(cfg, progress=True)
print(f"{cfg.steps} steps in {result.seconds:.1f} s ({cfg.steps / result.seconds:.2f} steps/s); "
      f"last validation: {result.validation[-1]}")
""")

code("""
if FAST:
    state = ckpt.read(shipped_checkpoint("corridor", "full"))
    history, validation, label = state["history"], state["validation"], "shipped corridor_full (800 steps)"
    depth_net, pose_net = trained_nets
else:
    history, validation, label = result.history, result.validation, f"this run ({cfg.steps} steps)"
    depth_net, pose_net = result.depth_net, result.pose_net
print("curves of:", label)
training_curves(history, validation, smooth=25)
""")

md("""
The same curves in the rerun viewer (`scdepth_mini.viz.rerun_log.log_training`): every term
on the `step` timeline, zoomable; the recording is also an `.rrd` file you can open with
`rerun file.rrd`.
""")

code("""
import tempfile
from pathlib import Path

from scdepth_mini.viz import rerun_log

rrd_path = Path(tempfile.mkdtemp()) / "ch08_training.rrd"
rec = rerun_log.new_recording("scdepth-ch08", path=rrd_path,
                              blueprint=rerun_log.default_blueprint(images=False, masks=False, curves=True))
print("logged:", rerun_log.log_training(rec, history, validation))
rec.flush()
rerun_log.notebook_viewer(rrd_path, width=900, height=420)
""")

md("""
In the shipped run the photometric sum falls quickly, then sits on a plateau until about
step 400 before a second, sudden drop: the depth network has found the scene's layout, and
validation AbsRel drops with it.

$L_G$ first *rises* — the untrained network's flat depth is trivially consistent, and as
real structure appears the frames have something to disagree about — and is pulled down
again later. Validation AbsRel (median-scaled, so the arbitrary global scale does not count)
follows the photometric term.

Depth on the held-out video with the networks above (each prediction median-scaled to the
ground truth for display):
""")

code("""
imgs = images_to_tensor(seq.images)
pred = predict_depths(depth_net, imgs)
panels = []
for i in (2, 5):
    gt, p = seq.depths[i], pred[i, 0].numpy()
    p = p * np.median(gt) / np.median(p)
    rng = {"vmin": float(gt.min()), "vmax": float(gt.max())}
    panels += [(f"frame {i}", seq.images[i], "rgb"), ("GT depth", gt, "depth", rng),
               ("prediction x median ratio", p, "depth", rng), ("|pred − GT| / GT", np.abs(p - gt) / gt, "error", {"vmax": 0.5})]
image_grid(panels, ncols=4, panel_size=(3.6, 1.4))
""")

md("""
## 3 · Loss-weights explorer

Eq. 1's weights decide which of several explanations of the same snippet the optimiser
prefers. Below, the three terms are computed once for four candidate "depth + pose"
explanations of the batch, and the sliders only re-weight them:

* **ground truth** — true depth (metres) and true poses;
* **trained** — the trained networks;
* **scale-inconsistent** — the trained networks, but each source depth ×1.15: every pair
  is still almost photometrically right (the pose can absorb part of it), only $L_G$
  objects;
* **untrained** — fresh networks.

Set $\\gamma = 0$ and the scale-inconsistent explanation is as good as the consistent
one — on this batch even slightly better (the printed photo values): nothing in $L_P$ alone
forces the frames of a video to share one scale.
That is the case for $L_G$. Raise $\\beta$ and the flat depth of the untrained network
starts to look attractive — the smoothness term's pull towards a constant depth.
""")

code("""
def terms_with(depth_tgt, depths_src, poses, poses_inv):
    with torch.no_grad():
        t = snippet_loss(img_tgt, imgs_src, depth_tgt, depths_src, poses, poses_inv, batch.K, LossConfig())
    return np.array([float(t.photo), float(t.smooth), float(t.geometry)])


model = SnippetModel(depth_net, pose_net).eval()
with torch.no_grad():
    d_t, d_s, p_f, p_b = model(img_tgt, imgs_src)
T = batch.T_src_tgt                                               # (B,2,4,4) GT target -> source
gt_depth_src = [batch_depth for batch_depth in
                [torch.from_numpy(seq.depths[[i - 1 for i in batch.index.tolist()]])[:, None],
                 torch.from_numpy(seq.depths[[i + 1 for i in batch.index.tolist()]])[:, None]]]
candidates = {
    "ground truth": terms_with(batch.depth_tgt, gt_depth_src, [T[:, 0], T[:, 1]],
                               [torch.linalg.inv(T[:, 0]), torch.linalg.inv(T[:, 1])]),
    "trained": terms_with(d_t, d_s, p_f, p_b),
    "scale-inconsistent": terms_with(d_t, [d * 1.15 for d in d_s], p_f, p_b),
    "untrained": np.array([float(untrained.photo), float(untrained.smooth), float(untrained.geometry)]),
}
for k, v in candidates.items():
    print(f"{k:<20} photo {v[0]:.4f}  smooth {v[1]:.4f}  geometry {v[2]:.4f}")


def weighted(alpha=1.0, beta=0.1, gamma=0.5):
    w = np.array([alpha, beta, gamma])
    fig, ax = plt.subplots(figsize=(8, 2.8))
    left = np.zeros(len(candidates))
    for j, (name, colour) in enumerate(zip(("α·L_P^M", "β·L_S", "γ·L_G"), ("C0", "C1", "C2"))):
        vals = np.array([v[j] * w[j] for v in candidates.values()])
        ax.barh(list(candidates), vals, left=left, color=colour, label=name)
        left += vals
    best = list(candidates)[int(np.argmin(left))]
    ax.set(xlabel="weighted loss", title=f"α={alpha:g}, β={beta:g}, γ={gamma:g}: lowest = {best}")
    ax.invert_yaxis(); ax.legend(fontsize=8, loc="lower right")
    return fig


weights_widget = figure_app(
    weighted,
    alpha=widgets.FloatSlider(value=1.0, min=0.0, max=2.0, step=0.1, description="α photo"),
    beta=widgets.FloatSlider(value=0.1, min=0.0, max=2.0, step=0.05, description="β smooth"),
    gamma=widgets.FloatSlider(value=0.5, min=0.0, max=2.0, step=0.1, description="γ geometry"),
)
display(weights_widget)
weights_widget.controls["gamma"].value = 0.0     # set once in code: without L_G, scale drift costs almost nothing
""")

md("""
The library's `loss_weights_explorer` (`scdepth_mini.viz.widgets`) looks at the same
question with ground truth: GT poses and target depth, both source depths scaled by a
slider. Setting $\\gamma$ to 0 (once, in code) makes the scale error free.
""")

code("""
from scdepth_mini.viz import widgets as sw

weights_app = sw.loss_weights_explorer(seq, tgt=3)
display(weights_app)
print("γ = 0.5:", {k: round(v, 4) for k, v in weights_app.result.contributions.items()})
weights_app.controls["w_geometry"].value = 0.0    # set once in code
print("γ = 0:  ", {k: round(v, 4) for k, v in weights_app.result.contributions.items()})
""")

md("""
> **Paper vs released code — the objective and training**
>
> * **Sum, not mean, over pairs:** the paper writes each term as an average over valid
>   points; the release averages within each directed pair and then **sums the four**
>   pairs, so its $L_P^M$ and $L_G$ are four times a per-pair mean. With both weights
>   applied to sums, the relative balance of photo vs geometry is unchanged, but $\\beta$'s
>   effective weight relative to the others differs from what Eq. 1 suggests.
> * **Smoothness:** the paper writes $\\sum_p (e^{-\\nabla I}\\cdot\\nabla D)^2$ on the target
>   depth; the release uses the first-order L1 form on **mean-normalised depth**, summed
>   over the target *and* both sources.
> * **Normalised images** (`(x−0.45)/0.225`) enter every loss term, also the L1 and SSIM.
> * **Masked-mean guard:** a pair's mean is 0 unless its mask covers >10000 channel-pixels
>   (official profile); our 64×224 images have 43008 channel-pixels, so a pair whose
>   mask keeps less than about a quarter of the image loses its photo term there — and the
>   one-channel $L_G$ (14336 pixels) needs 70 % of the image kept. The shipped checkpoints
>   use the clean profile, which has no guard.
> * **Inverse pose** = a second PoseNet pass with the images swapped, not a matrix inverse.
>   Nothing in Eq. 1 asks the two passes to agree: each is judged only by its own warp. We
>   add an optional term that does, in neither the paper nor the release and off by default:
>   `LossConfig(w_pose_cycle=w)` adds $w \\sum_i \\operatorname{mean}|\\xi(T_{s_i t}\\,T_{t s_i})|$,
>   the pose vector of the round trip target → source → target, 0 when the passes are exact
>   inverses (`objective.pose_cycle`). `LossTerms.pose_cycle` and the training history report it
>   either way, so you can watch how far apart the two passes drift without it; chapter 9's
>   corridor benchmark trains with $w = 0.5$.
> * **Optimiser:** the paper trains Adam at lr 1e-4 from ImageNet-pretrained ResNets for
>   many epochs; the shipped checkpoints train tiny encoders **from scratch** at lr 5e-4
>   for 800 steps — the only way to get there on 2 CPU cores in minutes. Their later
>   Lightning rewrite uses $\\gamma = 0.1$ instead of 0.5. Both networks share one learning
>   rate, as the authors do; `TrainConfig(pose_lr=...)` gives PoseNet its own (chapter 9's
>   corridor benchmark uses 4×). The authors keep the last step's weights;
>   `TrainConfig(ema=0.99)` (off by default) delivers an exponential moving average of them
>   instead, which chapter 9's benchmark uses and measures.
""")

md("""
## Summary

* One snippet = 2 sources × 2 directions = 4 directed pairs; $L_P^M$ and $L_G$ sum them,
  $L_S$ sums the smoothness of the three depth maps; $L = L_P^M + 0.1 L_S + 0.5 L_G$.
* `train(TrainConfig.preset(...))` runs the whole loop (render, augment, forward, Eq. 1,
  Adam, validate, checkpoint) with a progress bar; the shipped checkpoints are such runs.
* $L_G$ is what makes scale drift between frames expensive; $L_P$ alone does not care.

**Exercises:** `exercises/ch08_training.ipynb` (`exercises/ch08_*.ipynb`) — the masked means
(with the release's guard) and the 4-pair `snippet_loss`, assembled yourself.
Next, chapter 09 evaluates the trained models and runs the ablation.
""")

code("""
print(f"chapter run time: {time.perf_counter() - T_START:.1f} s")
""")


TARGET, render = CH.target, CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
