"""Write book/05_masks.ipynb: no outputs, nbformat 4.5, stable cell ids.

Run from anywhere: ``.venv/bin/python book/_build/make_ch05.py``. ``--check`` only compares. The
notebook is the generated artefact; edit this script, not the notebook.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402  (book/_build/nbgen.py: render() and main() shared by the chapters)

CH = nbgen.Chapter("05", "05_masks.ipynb")
md, code = CH.md, CH.code


md("""
# 05 · The self-discovered mask and the auto-mask

The photometric loss of chapter 03 assumes a **static world seen by a moving camera**.
Two everyday situations break that assumption:

* an object that moves on its own (an oncoming car): its pixels cannot be explained by
  depth + camera motion, so the loss pushes the depth there towards nonsense;
* a camera that stops (a car at a red light): every warp explains the image equally well,
  whatever the depth, so the frame teaches nothing, and worse, it rewards "infinitely far".

SC-Depth answers with two masks (paper §3.4, *Masking scheme*):

| mask | equation | kind | built from |
|---|---|---|---|
| self-discovered mask $M_s = 1 - D_\\text{diff}$ | Eq. 7 | soft weight in $[0,1]$ | the depth inconsistency $D_\\text{diff}$ of Eq. 5 |
| auto-mask $M_a$ | Eq. 8 | binary | "does the warp beat not moving at all?" (from Monodepth2) |

$M_s$ re-weights the photometric map (Eq. 9, $L_P^M$); $M_a$ removes pixels from the
valid set $\\mathcal V$ over which every term is averaged. This chapter renders a scene with
**both** problems — one oncoming car and a span of frames where the camera stands still —
and looks at what each mask does with ground-truth depth and pose, then with a trained
network's own predictions, and ends with an explorer where you break depth and pose on purpose.
""")

code("""
%matplotlib inline
import inspect
import os
import time

FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import display

from scdepth_mini import LossConfig, auto_mask, pair_terms, self_discovered_mask
from scdepth_mini.data import denormalize, images_to_tensor, normalize, render_sequence, sequence_tensors
from scdepth_mini.demo_model import shipped_checkpoint
from scdepth_mini.inference import predict_depths
from scdepth_mini.train import load_checkpoint
from scdepth_mini.viz import image_grid
from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

torch.set_num_threads(2)
T_START = time.perf_counter()
print("fast mode:", FAST)
""")

md("""
## 1 · A scene with a moving car and a stopped camera

`render_sequence` takes `num_moving` (independently moving objects) and `static_spans`:
frame ranges `(start, end)` in which the camera pose stays equal to the previous frame's
while the moving objects keep moving. We stop the camera for frames 6, 7 and 8.
""")

code("""
H, W = (96, 320) if FAST else (128, 416)
N_FRAMES, STATIC = 10, (6, 9)
seq = render_sequence("corridor", N_FRAMES, H, W, seed=0, num_moving=1, static_spans=[STATIC])
st = sequence_tensors(seq)      # img (N,3,H,W) in [0,1], depth (N,1,H,W), motion (N,1,H,W), K (3,3)
print("frames whose pose equals the previous one:", seq.static_frames)
print("moving-object pixels per frame (%):", np.round(100 * seq.motion_masks.mean(axis=(1, 2)), 1))
image_grid([(f"frame {i}" + (" (camera stopped)" if i in seq.static_frames else ""), seq.images[i], "rgb")
            for i in (2, 3, 6, 7)] +
           [(f"GT moving object, frame {i}", seq.motion_masks[i].astype(np.float32), "mask") for i in (2, 3, 6, 7)],
           ncols=4, panel_size=(3.6, 1.6))
""")

md("""
One helper evaluates one directed pair *target ← source* with the library's `pair_terms`
(the same call the training objective makes). With ground-truth depth and pose the warp is
exact on every static, visible pixel, so whatever a mask flags there is its own doing.
The images are normalised `(x − 0.45)/0.225` first, as the release feeds them to the losses.
""")

code("""
def pair(t, s, cfg=LossConfig(), depth=None, depth_scale=1.0, T_src_tgt=None):
    \"\"\"pair_terms for target t <- source s; GT depth/pose unless given; source depth x depth_scale.\"\"\"
    depth = st.depth if depth is None else depth                       # (N,1,H,W)
    T = st.relative_pose(src=s, tgt=t) if T_src_tgt is None else T_src_tgt  # (1,4,4)
    with torch.no_grad():
        return pair_terms(normalize(st.img[t:t + 1]), normalize(st.img[s:s + 1]),
                          depth[t:t + 1], depth[s:s + 1] * depth_scale, T, st.K, cfg)


def mean_over(x, m):
    \"\"\"Mean of x over the pixels where m == 1 (0 when m is empty).\"\"\"
    return float((x * m).sum() / m.sum().clamp(min=1))
""")

md("""
## 2 · The self-discovered mask (Eq. 5 and Eq. 7)

For a target pixel $p$ the warp gives two depths *in the source camera*: $D_b^a(p)$, the
target point moved by the pose (where the point **should** be), and $D'_b(p)$, the source
depth map sampled at the projection (where the source network **says** it is). Eq. 5 compares them

$$D_\\text{diff}(p) = \\frac{|D_b^a(p) - D'_b(p)|}{D_b^a(p) + D'_b(p)} \\in [0, 1],$$

and Eq. 7 turns the comparison into a weight, $M_s = 1 - D_\\text{diff}$. The same map
averaged over $\\mathcal V$ is the geometry-consistency loss $L_G$ (Eq. 6, chapter 04), so
$M_s$ costs nothing extra. On a rigid static surface the two depths agree and $M_s = 1$; a
moving object violates rigidity, so its two depths disagree and its weight drops.
""")

code("""
T_MOV, S_MOV = 3, 2                      # a pair while the camera moves
p = pair(T_MOV, S_MOV)
moving, valid = st.motion[T_MOV:T_MOV + 1], p.warp.valid
d_inside = p.diff_depth[valid > 0]
dd_opts = {"vmax": float(d_inside.quantile(0.995))}
print(f"mean D_diff on valid static pixels: {mean_over(p.diff_depth, valid * (1 - moving)):.4f}")
print(f"mean D_diff on valid moving-car pixels: {mean_over(p.diff_depth, valid * moving):.4f}")
print(f"largest D_diff on the car: {float((p.diff_depth * valid * moving).max()):.3f}")
image_grid([
    (f"target I_t (frame {T_MOV})", st.img[T_MOV], "rgb"),
    (f"warped source I'_t (frame {S_MOV}, GT depth + pose)", denormalize(p.warp.img).clamp(0, 1), "rgb"),
    ("|I_t − I'_t|", (st.img[T_MOV:T_MOV + 1] - denormalize(p.warp.img)).abs(), "error", {"vmax": 0.3}),
    ("GT moving object (target)", moving[0], "mask"),
    ("D_diff (Eq. 5)", p.diff_depth, "error", dd_opts),
    ("M_s = 1 − D_diff (Eq. 7)", p.self_mask, "mask", {"vmin": 1 - dd_opts["vmax"]}),
    ("valid (lands inside the source)", valid, "mask"),
    ("photometric map · M_s (Eq. 9)", p.photo_map, "error"),
], ncols=4, panel_size=(3.8, 1.7))
""")

md("""
What the numbers say:

* On the static world $D_\\text{diff}$ is at the level of bilinear resampling (~1e-3).
* On the car it is an order of magnitude higher, but **still small in absolute terms**:
  the car approaches at about the camera's own speed, so its depth changes by a few per cent
  between frames, and Eq. 5 measures exactly that relative change. $M_s$ is a *soft* weight,
  not a segmentation: it discounts the car somewhat, and most where the car's edges
  uncover the background (there $D'_b$ suddenly reads the far wall).
* Note the colour scale of $M_s$ above is stretched (its lower end is set to the largest
  $D_\\text{diff}$) — on a $[0,1]$ scale the whole panel would look white.

With **predicted** depth nothing guarantees the same picture: the network's depth of the
car in two frames may agree (it simply predicts a plausible, rigid-looking car) or disagree
(early in training, or on things it never learned). Here is a pair from a held-out layout
for the shipped corridor model, with *its own* depth and PoseNet pose: what the loss actually
sees during training. The cell prints what this model does with the car.
""")

code("""
depth_net, pose_net, cfg_model = load_checkpoint(shipped_checkpoint("corridor", "full"))
seq_m = render_sequence("corridor", 6, cfg_model.height, cfg_model.width, seed=1000, num_moving=1)
img_m = images_to_tensor(seq_m.images)                    # (6,3,64,224) in [0,1]
pred_m = predict_depths(depth_net, img_m)                 # (6,1,64,224)
t_m, s_m = 3, 2
with torch.no_grad():
    pose_m = pose_net(normalize(img_m[t_m:t_m + 1]), normalize(img_m[s_m:s_m + 1]))   # (1,6) T_src_tgt
    pm = pair_terms(normalize(img_m[t_m:t_m + 1]), normalize(img_m[s_m:s_m + 1]), pred_m[t_m:t_m + 1],
                    pred_m[s_m:s_m + 1], pose_m, torch.from_numpy(seq_m.K).float(), LossConfig())
mov_m = torch.from_numpy(seq_m.motion_masks[t_m:t_m + 1, None].astype(np.float32))
print(f"trained model: mean 1 − M_s static {mean_over(1 - pm.self_mask, pm.warp.valid * (1 - mov_m)):.3f}, "
      f"on the car {mean_over(1 - pm.self_mask, pm.warp.valid * mov_m):.3f}")
ratio = mean_over(1 - pm.self_mask, pm.warp.valid * mov_m) / max(mean_over(1 - pm.self_mask, pm.warp.valid * (1 - mov_m)), 1e-9)
print("-> this model's M_s " + ("singles out the car" if ratio > 2 else
      "does NOT single out the car: its two predicted depths of the car agree about as well as the background's"))
image_grid([("target (held-out layout)", img_m[t_m], "rgb"), ("predicted depth", pred_m[t_m], "depth"),
            ("M_s from predictions", pm.self_mask, "mask"), ("M_a from predictions", pm.auto_mask, "mask"),
            ("GT moving object", mov_m[0], "mask")], ncols=5, panel_size=(3.0, 1.3))
""")

md("""
## 3 · The auto-mask (Eq. 8) and the stopped camera

Eq. 8 keeps a pixel only if the warped source explains the target **better than the
unwarped source does**:

$$M_a(p) = \\big[\\, \\lVert I_a(p) - I'_a(p)\\rVert_1 < \\lVert I_a(p) - I_b(p)\\rVert_1 \\,\\big].$$

When the camera stands still the true pose is the identity, the warp returns the source
itself and both sides of the strict "<" are equal: $M_a = 0$ almost everywhere and the pair
drops out of the loss. Without this, a static pair would reward *any* depth (the warp is
the identity for all of them) and, with a slightly wrong pose, reward infinite depth,
which makes the warp independent of the pose. Compare a moving pair with a pair inside the
static span, under both profiles of the library.
""")

code("""
T_STAT, S_STAT = 7, 6                    # both frames inside the static span
rows, panels = [], []
for profile in ("clean", "official"):
    for name, (t, s) in (("camera moving", (T_MOV, S_MOV)), ("camera stopped", (T_STAT, S_STAT))):
        q = pair(t, s, LossConfig(profile=profile))
        mov = st.motion[t:t + 1]
        rows.append((profile, name, float(q.auto_mask.mean()), mean_over(q.auto_mask, mov),
                     float(q.photo), float(q.geometry)))
        panels.append((f"M_a, {name}, {profile}: keeps {100 * float(q.auto_mask.mean()):.1f}%", q.auto_mask, "mask"))
print(f"{'profile':<9}{'pair':<16}{'M_a keeps':>10}{'M_a on car':>12}{'photo':>9}{'geometry':>10}")
for r in rows:
    print(f"{r[0]:<9}{r[1]:<16}{r[2]:>10.3f}{r[3]:>12.3f}{r[4]:>9.4f}{r[5]:>10.4f}")
image_grid(panels, ncols=2, panel_size=(5.0, 1.8))
""")

md("""
Reading the table:

* **Camera moving:** $M_a$ keeps around 90 % of the pixels. It drops textureless patches
  (where "not moving" fits as well) and — a bonus — a good part of the **moving car**: its
  motion is not a rigid warp, so for many of its pixels the unwarped source fits better.
  (The paper's own point: $M_a$ also removes objects that move *with* the camera.)
* **Camera stopped, clean profile:** the static world is identical in both frames, so its
  identity error is exactly 0 and the strict "<" drops it all. What survives (1 % or less) is
  **on the car**: there the frames differ, and a rounding-level sub-pixel shift of the
  near-identity warp decides the "<" pixel by pixel. Because each pair's terms are means
  over *its own* kept pixels, this handful of car pixels produces a photo value larger than
  a whole healthy pair's (see the table): a small leak of exactly the signal the masks
  exist to remove. The clean profile has no minimum-count guard to stop it.
* **Camera stopped, official profile:** the release pairs an `align_corners=True`
  normalisation with `align_corners=False` sampling (chapter 02), so even the identity warp
  *resamples* the image by up to half a pixel and $M_a$ keeps a few per cent, again mostly
  on the car. Yet photo and geometry are exactly 0: the release's masked mean returns 0
  unless the channel-expanded mask sums to more than 10000. Two quirks cancel out here.
""")

md("""
## 4 · Mask explorer

Break the pair on purpose and watch both masks respond:

* **source depth scale** multiplies the source depth only — a *scale-inconsistent* pair.
  On every static pixel $D_\\text{diff}$ becomes $|s-1|/(s+1)$ (for $s = 1.1$: 0.048), so
  $M_s$ darkens uniformly, and $L_G$ grows with it: this is the inconsistency $L_G$ removes.
* **pose error (m)** adds a forward translation error to the GT pose: the warp misplaces
  the near road first, the photometric error grows there and $M_a$ starts dropping pixels.
* **target frame** walks through the video: targets 7 and 8 sit inside the static span.
""")

code("""
def explore(depth_scale=1.0, pose_error_m=0.0, target=T_MOV):
    T = st.relative_pose(src=target - 1, tgt=target).clone()
    T[0, 2, 3] += pose_error_m
    q = pair(target, target - 1, depth_scale=depth_scale, T_src_tgt=T)
    v = q.warp.valid
    fig = image_grid([
        (f"target frame {target}" + (" (camera stopped)" if target in seq.static_frames else ""), st.img[target], "rgb"),
        (f"M_s: mean {mean_over(q.self_mask, v):.3f} on valid", q.self_mask, "mask"),
        (f"M_a: keeps {100 * float(q.auto_mask.mean()):.1f}%", q.auto_mask, "mask"),
        ("photometric map · M_s", q.photo_map, "error", {"vmax": 1.0}),
    ], ncols=4, panel_size=(3.8, 1.7),
       title=f"photo {float(q.photo):.4f}   L_G {float(q.geometry):.4f}   "
             f"(|s−1|/(s+1) = {abs(depth_scale - 1) / (depth_scale + 1):.4f})")
    return fig


explorer = figure_app(
    explore,
    depth_scale=widgets.FloatSlider(value=1.0, min=0.8, max=1.25, step=0.01, description="source depth ×"),
    pose_error_m=widgets.FloatSlider(value=0.0, min=-0.6, max=0.6, step=0.05, description="pose error (m)"),
    target=widgets.IntSlider(value=T_MOV, min=1, max=N_FRAMES - 1, description="target frame"),
)
display(explorer)
explorer.controls["depth_scale"].value = 1.1     # set once in code: the callback runs and redraws
""")

md("""
The library's own `mask_explorer` (`scdepth_mini.viz.widgets`) varies the *scene* instead
of breaking depth and pose: the camera's speed, a static span (frames 1..k do not move),
and the number of moving objects, always with GT depth and pose. Below, the static span is
set once in code so that the target frame 2 sits inside it: $M_a$ drops the static world.
""")

code("""
from scdepth_mini.viz import widgets as sw

scene_app = sw.mask_explorer("corridor", num_frames=5)
display(scene_app)
print("static span 0:", {k: round(v, 3) for k, v in scene_app.result[1].kept.items()})
scene_app.controls["static_span"].value = 3      # set once in code: frames 1..3 share one pose
print("static span 3:", {k: round(v, 3) for k, v in scene_app.result[1].kept.items()},
      "camera static:", scene_app.result[1].static)
""")

md("""
The library's two masks are deliberately tiny; here is their source (the notebook only
calls them):
""")

code("""
print(inspect.getsource(self_discovered_mask))
print(inspect.getsource(auto_mask))
""")

md("""
> **Paper vs released code — the masks**
>
> * **$M_s$ is not detached** in the authors' release: the photometric loss weighted by
>   $1 - D_\\text{diff}$ also sends gradient *into* $D_\\text{diff}$, so the network could
>   lower its photometric loss by making depths inconsistent where the colours disagree;
>   $L_G$ (weight 0.5) pulls the other way. Their later Lightning rewrite detaches it.
>   The library follows the release (`self_discovered_mask` keeps the gradient).
> * **$M_a$ per directed pair, on L1 only:** the release compares channel-mean L1 errors
>   *before* mixing in SSIM; the warp error is clamped to $[0,1]$, the identity error is
>   not; there is no minimum over the two source frames (Monodepth2 takes one) and no noise
>   to break ties. Everything is computed on the **normalised** images.
> * **$M_a$ also masks $L_G$:** the release averages the geometry term over the same
>   `valid · M_a` mask, where the paper's Eq. 6 averages over $\\mathcal V$.
> * **The masked-mean guard:** the release returns 0 unless the mask covers more than
>   10000 channel-pixels; with small images (or a static pair under the official profile,
>   above) whole terms vanish. The clean profile has no guard.
> * The auto-mask is not in the conference version of SC-Depth; the IJCV paper adds it,
>   taken from Monodepth2.
""")

md("""
## Summary

* $M_s = 1 - D_\\text{diff}$ (Eq. 7) is a free by-product of the geometry-consistency
  check: a soft weight that is 1 on consistent, rigid, visible surfaces and lower on
  moving objects and occlusion boundaries. With exact depth its dip on a moving object is
  the object's *relative* depth change, a few per cent; with predicted depth it depends on
  what the network makes of the object.
* $M_a$ (Eq. 8) is a strict "warp beats identity" test. It deletes the static world of a
  static-camera pair entirely (but not the moving object in it), and also drops parts of
  objects whose motion the rigid warp cannot explain.
* $M_s$ weights the photometric map (Eq. 9); $M_a \\cdot$ valid defines the pixels every
  mean runs over.

**Exercises:** `exercises/ch05_masks.ipynb` (`exercises/ch05_*.ipynb`) — write
`self_discovered_mask`, `auto_mask` and the masked photometric loss yourself and check them
against the library with `check(...)`.

Next: chapter 06 builds the networks that produce the depth and pose we have been
taking from the ground truth.
""")

code("""
print(f"chapter run time: {time.perf_counter() - T_START:.1f} s")
""")


TARGET, render = CH.target, CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
