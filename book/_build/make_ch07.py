"""Write book/07_scenes_snippets_augmentation.ipynb: no outputs, nbformat 4.5, stable cell ids.

Run from anywhere: ``.venv/bin/python book/_build/make_ch07.py``. ``--check`` only compares. The
notebook is the generated artefact; edit this script, not the notebook.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402  (book/_build/nbgen.py: render() and main() shared by the chapters)

CH = nbgen.Chapter("07", "07_scenes_snippets_augmentation.ipynb")
md, code = CH.md, CH.code



md("""
# 07 · Synthetic scenes, 3-frame snippets and augmentation

Training needs video. The course renders its own, because a renderer gives what real
datasets rarely give all at once: exact depth, exact poses, exact intrinsics and a mask of
everything that moves. This chapter covers the data side of SC-Depth:

* the two **synthetic scenes** (`corridor`: KITTI-like driving; `room`: NYU-like hand-held);
* **3-frame snippets** $[I_{t-k}, I_t, I_{t+k}]$ with the middle frame as the target
  (paper §5.1, *Training details*: "a snippet of three sequential video frames");
* **augmentation** by random scaling, cropping and horizontal flips — with the
  intrinsics $K$ updated, or the warp of chapter 02 stops matching the images;
* **weak rectification** of hand-held video (paper Table 4, "WR"), which removes the
  rotation between training frames.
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

from scdepth_mini.data import DEFAULT_SIZES, images_to_tensor, render_sequence, sequence_tensors
from scdepth_mini.data.rectify import estimate_rotation, rectified_sources
from scdepth_mini.data.snippets import SnippetDataset, augment
from scdepth_mini.geometry import inverse_pose
from scdepth_mini.viz import image_grid
from scdepth_mini.warp import inverse_warp
from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

torch.set_num_threads(2)
T_START = time.perf_counter()
print("fast mode:", FAST)
""")

md("""
## 1 · Two scenes with exact ground truth

A small vectorised ray caster intersects camera rays with planes, boxes, spheres and
cylinders carrying smooth solid textures defined in world coordinates, so a surface point
has the same colour from every view — the brightness-constancy assumption of the
photometric loss holds by construction (unless you ask for `brightness_change`).
`render_sequence` is deterministic for a seed and returns images, z-depth, camera-to-world
poses `T_w_c`, `K` and the moving-object masks.
""")

code("""
N = 16 if FAST else 40
seqs = {}
for scene in ("corridor", "room"):
    h, w = DEFAULT_SIZES[scene] if not FAST or scene == "room" else (64, 224)
    seqs[scene] = render_sequence(scene, N, h, w, seed=0, num_moving=1)
    s = seqs[scene]
    print(f"{scene:<9} {len(s)} frames {h}x{w}, depth {s.depths.min():.2f}..{s.depths.max():.1f} m, "
          f"fx = {s.K[0, 0]:.1f}, cx = {s.K[0, 2]:.1f}")
panels = []
for scene, s in seqs.items():
    i = N // 2
    panels += [(f"{scene}, frame {i}", s.images[i], "rgb"), ("GT depth", s.depths[i], "depth"),
               ("moving objects", s.motion_masks[i].astype(np.float32), "mask")]
image_grid(panels, ncols=3, panel_size=(4.0, 1.6))
""")

code("""
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), layout="constrained")
for ax, (scene, s) in zip(axes, seqs.items()):
    c = s.T_w_c[:, :3, 3]                            # camera centres (N,3), world y points down
    fwd = s.T_w_c[:, :3, 2]                          # optical axes (N,3)
    ax.plot(c[:, 0], c[:, 2], "o-", ms=3)
    L = 0.15 * max(np.ptp(c[:, 0]), np.ptp(c[:, 2]), 1e-3)   # arrow length: 15 % of the path's extent
    ax.quiver(c[::3, 0], c[::3, 2], L * fwd[::3, 0], L * fwd[::3, 2], angles="xy", scale_units="xy", scale=1,
              width=0.004, color="C3")
    step = np.linalg.norm(np.diff(c, axis=0), axis=1).mean()
    yaw = np.degrees(np.arctan2(fwd[:, 0], fwd[:, 2]))
    ax.set(title=f"{scene}: {step:.3f} m/frame, yaw range {np.ptp(yaw):.0f} deg", xlabel="x (m)", ylabel="z (m)")
    ax.set_aspect("equal", adjustable="datalim")
fig.suptitle("camera paths seen from above (arrows: viewing direction)")
plt.show()
""")

md("""
The corridor moves forward ~0.6 m per frame with little rotation, like a car; the room
camera barely translates (~3 cm per frame) but turns a lot, like a hand-held phone. That
difference matters below: rotation gives the warp no depth information (a pure rotation
moves pixels independently of depth), and it is hard for PoseNet to learn.

## 2 · 3-frame snippets

`SnippetDataset` cuts a video into snippets: target $t$, sources $t \\pm k$ (`offset=k`).
Each item holds the images in $[0, 1]$, $K$, and — because the video is rendered — the
target's GT depth and the GT poses $T_{src,tgt}$ of both sources. A video of $N$ frames
gives $N - 2k$ snippets; snippets never cross from one video into another.
""")

code("""
seq = seqs["corridor"]
for k in (1, 2, 3):
    print(f"offset {k}: {len(SnippetDataset(seq, offset=k))} snippets from {len(seq)} frames")
ds = SnippetDataset(seq, offset=1)
snip = ds[5]
print("img_tgt", tuple(snip.img_tgt.shape), " imgs_src", tuple(snip.imgs_src.shape), " K", tuple(snip.K.shape),
      " depth_tgt", tuple(snip.depth_tgt.shape), " T_src_tgt", tuple(snip.T_src_tgt.shape))
print("GT forward motion target -> each source (m):", np.round(snip.T_src_tgt[:, 2, 3].numpy(), 3))
image_grid([(f"source t-1 (frame {snip.index - 1})", snip.imgs_src[0], "rgb"),
            (f"target t (frame {snip.index})", snip.img_tgt, "rgb"),
            (f"source t+1 (frame {snip.index + 1})", snip.imgs_src[1], "rgb")], ncols=3, panel_size=(4.0, 1.4))
""")

md("""
## 3 · Augmentation with the intrinsics updated

The release's recipe (all frames of a snippet together): a horizontal flip with
probability 0.5, then a random up-scale $x_s, y_s \\sim U(1, 1.15)$ per axis and a random
crop back to $H \\times W$. Each step changes the camera, so $K$ must follow:

| step | image | intrinsics (clean profile) |
|---|---|---|
| flip | $u \\to W - 1 - u$ | $c_x' = W - 1 - c_x$, and the motion is mirrored, $T' = M T M$, $M = \\mathrm{diag}(-1,1,1,1)$ |
| resize by $s$ | pixel centres at $(u + 0.5)s - 0.5$ | $f' = s f$, $c' = (c + 0.5) s - 0.5$ |
| crop at (left, top) | shift | $c_x' = c_x - \\text{left}$, $c_y' = c_y - \\text{top}$ |

The proof that it is right: warp an augmented source with the augmented $K$, the
(equally augmented) GT target depth and the GT pose — it must still reconstruct the
augmented target. The test below does that for several snippets, and compares with the
release's intrinsics (`official`) and with a **stale** $K$ (the original, not updated).
""")

code("""
ds_clean = SnippetDataset(seq, augment=True, profile="clean", seed=0)
ds_official = SnippetDataset(seq, augment=True, profile="official", seed=0)   # same draws, other K update


def reconstruction_error(s, K):
    \"\"\"Mean |I_t - I'_t| (in [0,1] units) over valid pixels, warping source 0 with GT depth and pose.\"\"\"
    with torch.no_grad():
        w = inverse_warp(s.imgs_src[0:1], s.depth_tgt[None], s.T_src_tgt[0:1], K)
    return float(((s.img_tgt[None] - w.img).abs().mean(1, keepdim=True) * w.valid).sum() / w.valid.sum())


rows = []
for i in range(4 if FAST else 12):
    c, o = ds_clean[i], ds_official[i]
    rows.append([reconstruction_error(c, c.K), reconstruction_error(c, o.K), reconstruction_error(c, torch.from_numpy(seq.K).float()),
                 float((c.img_tgt - c.imgs_src[0]).abs().mean())])
rows = np.array(rows)
for name, col in zip(("augmented K (clean)", "augmented K (official)", "stale K (not updated)", "no warp at all"), rows.T):
    print(f"{name:<24} mean L1 {col.mean():.4f}   (per snippet: {np.round(col, 4)})")
""")

md("""
With the augmented $K$ the reconstruction error stays at the level of an un-augmented
pair (the remainder is resampling, depth edges and the moving car). A stale $K$ is
consistently worse; on these smooth textures the difference is modest for the mild
1–1.15 zoom of the recipe, and it grows quickly with the zoom — try it below. The
official update differs from the exact one by about a pixel at most, invisible here.

### Augmentation explorer

Draw an augmentation (the seed) with a larger zoom range than the release's 1.15 and
compare the warps with the updated and the stale intrinsics.
""")

code("""
base = SnippetDataset(seq, offset=1)[5]
frames0 = np.stack([seq.images[t] for t in (base.index, base.index - 1, base.index + 1)])  # (3,H,W,3) tgt, src0, src1
MIRROR = torch.diag(torch.tensor([-1.0, 1.0, 1.0, 1.0]))                                   # a flip mirrors x


def augment_and_warp(seed=0, max_scale=1.15):
    frames, K_aug, depth_aug, flipped = augment(frames0, seq.K, np.random.default_rng(seed), "clean",
                                                seq.depths[base.index], max_scale=max_scale)
    imgs = images_to_tensor(frames)                                   # (3,3,H,W)
    T = base.T_src_tgt[0:1]
    T = MIRROR @ T @ MIRROR if flipped else T                         # motion in the flipped world
    depth = torch.from_numpy(np.ascontiguousarray(depth_aug))[None, None]
    panels = [(f"augmented target ({'flipped, ' if flipped else ''}seed {seed})", imgs[0], "rgb")]
    for name, K in (("updated K", K_aug), ("stale K", seq.K)):
        with torch.no_grad():
            w = inverse_warp(imgs[1:2], depth, T, torch.as_tensor(K).float())
        err = (imgs[0:1] - w.img).abs().mean(1, keepdim=True) * w.valid
        panels.append((f"|I_t − I'_t|, {name}: mean {float(err.sum() / w.valid.sum()):.4f}", err, "error", {"vmax": 0.2}))
    return (image_grid(panels, ncols=3, panel_size=(4.0, 1.6),
                       title=f"fx {seq.K[0, 0]:.1f} -> {K_aug[0, 0]:.1f}, cx {seq.K[0, 2]:.1f} -> {K_aug[0, 2]:.1f}"))


aug_widget = figure_app(
    augment_and_warp, seed=widgets.IntSlider(value=0, min=0, max=20, description="seed"),
    max_scale=widgets.FloatSlider(value=1.15, min=1.0, max=1.6, step=0.05, description="max zoom"))
display(aug_widget)
aug_widget.controls["max_scale"].value = 1.5     # set once in code: a strong zoom makes the stale K fail visibly
""")

md("""
The same check with the library's `warp_explorer` (`scdepth_mini.viz.widgets`, chapter 02),
pointed at an **augmented** pair: a two-frame sequence made of the augmented source and
target, the augmented $K$ and depth, and the (mirrored, if flipped) GT pose. The sliders
start at that pose, where the explorer's photometric loss (its own L1 + SSIM mix, so not the
plain L1 printed above) is low; set `tz` to 0 (done once in code) and it jumps — the
augmented geometry is consistent only with the true motion.
""")

code("""
from dataclasses import replace

from scdepth_mini.viz import widgets as sw

frames, K_aug, depth_aug, flipped = augment(frames0, seq.K, np.random.default_rng(3), "clean", seq.depths[base.index])
T = base.T_src_tgt[0].double()
T = MIRROR.double() @ T @ MIRROR.double() if flipped else T
aug_seq = replace(seq, images=np.stack([frames[1], frames[0]]),            # frame 0 = source, frame 1 = target
                  depths=np.stack([depth_aug, depth_aug]).astype(np.float32), K=K_aug,
                  T_w_c=np.stack([torch.linalg.inv(T).numpy(), np.eye(4)]),   # T_w_tgt = I, T_w_src = T_src_tgt^-1
                  motion_masks=np.zeros((2, *depth_aug.shape), bool))
warp_app = sw.warp_explorer(aug_seq, tgt=1, src=0)
display(warp_app)
print(f"augmented snippet (flipped: {flipped}), GT pose: photometric loss {warp_app.result.loss:.4f}")
warp_app.controls["tz"].value = 0.0                  # set once in code: pretend the camera did not move
print(f"same pair, tz = 0: photometric loss {warp_app.result.loss:.4f}")
""")

md("""
## 4 · Weak rectification for hand-held video

In the room, most of the motion between frames is **rotation**. Following Bian et al.
(2020), the paper's NYU results (Table 4, "WR") remove it before training: estimate each
pair's relative rotation $R$ (ORB matches + essential matrix) and re-render the source as
if its camera had the target's orientation, with the pure-rotation homography
$K R K^{-1}$. What remains between target and derotated source is (almost) a translation,
which carries all of the depth information and is easy for PoseNet.
`SnippetDataset(..., rectify="orb")` does this per pair (`"gt"` uses the true rotation).
At 128×160 with smooth textures ORB is the weak link: the cell counts how many pairs get a
usable estimate; a failed pair falls back to the identity and is simply not derotated.
""")

code("""
room = seqs["room"]
t, s = 2, 1                                      # a pair with a clear rotation (~1.7 deg) and enough ORB inliers
T_src_tgt = inverse_pose(torch.from_numpy(room.T_w_c[s:s + 1])) @ torch.from_numpy(room.T_w_c[t:t + 1])


def angle_deg(R):
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))


est = estimate_rotation(room.images[t], room.images[s], room.K)
print(f"GT rotation target->source {angle_deg(T_src_tgt[0, :3, :3].numpy()):.2f} deg, "
      f"translation {float(T_src_tgt[0, :3, 3].norm()):.3f} m")
print(f"ORB + essential matrix: {angle_deg(est.R):.2f} deg from {est.num_inliers} inliers, "
      f"error vs GT {angle_deg(est.R.T @ T_src_tgt[0, :3, :3].numpy()):.2f} deg")
ok = [estimate_rotation(room.images[i], room.images[i - 1], room.K).ok for i in range(1, len(room))]
print(f"ORB estimate usable (enough inliers) for {sum(ok)} of {len(ok)} adjacent pairs of this video; "
      "the others fall back to the identity (no derotation)")
derot_orb, _ = rectified_sources(room, t, (s,), "orb")
derot_gt, _ = rectified_sources(room, t, (s,), "gt")
tgt = room.images[t].astype(np.float32) / 255


def l1(img):
    return float(np.abs(tgt - img.astype(np.float32) / 255).mean())


image_grid([("target", room.images[t], "rgb"), (f"source: L1 to target {l1(room.images[s]):.3f}", room.images[s], "rgb"),
            (f"derotated (ORB): {l1(derot_orb[0]):.3f}", derot_orb[0], "rgb"),
            (f"derotated (GT R): {l1(derot_gt[0]):.3f}", derot_gt[0], "rgb")], ncols=4, panel_size=(3.0, 2.4))
""")

code("""
ds_wr = SnippetDataset(room, rectify="gt")
item = ds_wr[t - 1]                               # target t
print("remaining rotation after GT rectification (deg):",
      [round(angle_deg(T[:3, :3].numpy().astype(np.float64)), 4) for T in item.T_src_tgt])
print("remaining translation (m):", np.round(item.T_src_tgt[:, :3, 3].numpy(), 4))
print(f"share of each derotated source that holds picture (content_src): "
      f"{[f'{float(c.mean()):.1%}' for c in item.content_src]}")
""")

md("""
Two consequences, both handled by the library:

* **The black border.** A derotated source has no picture where its rays leave the original
  image. Those pixels are black but inside the frame, so the warp's out-of-view mask does not
  catch them. Each snippet carries them as `content_src` (1 = picture), and the objective
  drops every target pixel that has no picture or lands on none. Left in, they give the
  self-discovered mask something to hide: in a room run with sources 6 frames apart, $L_G$
  climbed from 0.1 to 0.8 as the depths there turned inconsistent.
* **Inference.** A PoseNet trained on rectified pairs has never seen a rotation, so at test
  time each pair is derotated the same way and the rotation is put back:
  `inference.predict_relative_poses(pose_net, images, rotations, K)` with
  `inference.inference_rotations(cfg, images, K)` (ORB rotations); `network_video(..., rotations=, K=)` does
  it for the odometry and SLAM chapters.

The shipped room checkpoints train with sources 6 frames apart and WR from the true rotation
(`--offset 6 --rectify gt`, what a phone's gyroscope would give): one frame apart, the room's
3 cm steps leave a constant depth map almost as good as the true one, and such runs learn no
depth at all.
""")

md("""
> **Paper vs released code — data and augmentation**
>
> * **Flip intrinsics:** the release sets $c_x' = W - c_x$ after a flip; the exact value
>   for pixel centres at integers is $W - 1 - c_x$ (one pixel apart). The library's
>   `official` profile keeps the release's value, `clean` the exact one.
> * **Scale intrinsics:** the release multiplies the first two rows of $K$ by the drawn
>   $x_s, y_s$; the resized image has `int(W·x_s)` columns, and pixel centres move by
>   $(s-1)/2$. `clean` uses the realised ratio and the half-pixel correction.
> * **No colour augmentation** in the release, although photometric losses usually get it.
> * **Normalisation:** images are normalised `(x − 0.45)/0.225` and that tensor goes to
>   both networks *and* every loss term; the paper does not mention it.
> * **Weak rectification** is not part of SC-Depth's own pipeline description; the paper
>   adopts it from Bian et al. (2020) for NYU (Table 4). Here it is a dataset option.
""")

md("""
## Summary

* The synthetic scenes give exact depth, poses, $K$ and motion masks; `corridor` is
  translation-dominated, `room` rotation-dominated.
* A snippet is $[I_{t-k}, I_t, I_{t+k}]$; the middle frame is the target.
* Augmentation changes the camera: flip, zoom and crop must update $K$ (and a flip mirrors
  the motion). Warping an augmented snippet with its augmented $K$, depth and pose still
  reconstructs the target — that is the test the library runs, and this chapter's figure.
* Weak rectification derotates each source by $K R K^{-1}$, leaving a pure translation;
  the black border it leaves is masked, and a model trained on it is derotated at inference too.

**Exercises:** `exercises/ch07_data.ipynb` (`exercises/ch07_*.ipynb`) — intrinsics under
scaling, flipping and the whole augmentation, and the release's `normalize`.
Next, chapter 08 puts data, networks and losses together and trains.
""")

code("""
print(f"chapter run time: {time.perf_counter() - T_START:.1f} s")
""")


TARGET, render = CH.target, CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
