"""Write book/13_your_own_video.ipynb: no outputs, nbformat 4.5, stable cell ids.

Run from anywhere: ``.venv/bin/python book/_build/make_ch13.py``. ``--check`` only compares. The
notebook is the generated artefact; edit this script, not the notebook.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402  (book/_build/nbgen.py: render() and main() shared by the chapters)

CH = nbgen.Chapter("13", "13_your_own_video.ipynb")
md, code = CH.md, CH.code


md("""
# 13 · Your own video

Everything so far trained and tested on rendered scenes with ground truth. SC-Depth's
selling point is that it needs none: any monocular video will do, and the paper shows its
KITTI-trained networks running on a self-captured Adelaide drive (Fig. 1, §5.4
"Generalization on real-world videos") and zero-shot on KAIST (Table 8). This chapter is
the path from a video file to a trained model:

* read a **video file** or an **image folder** (`scdepth_mini.data.folders`), choose a
  **frame step**, and guess **intrinsics** from a field of view when you have none;
* find **static spans** (a camera that stops teaches nothing, §3.4's auto-mask exists for
  exactly this) and split the clip around them;
* a short **training run** on the clip with `TrainConfig(data=...)` (a few steps in fast mode);
* **zero-shot**: the shipped model of the *other* scene on this video;
* a checklist of what to verify with real data.

So that the notebook runs offline and has an answer key, "your" video is written here
with OpenCV from a rendered room scene in which the camera stops for a while.
""")

code("""
%matplotlib inline
import os
import tempfile
import time
from pathlib import Path

FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")

import cv2
import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import display

from scdepth_mini.data import (check_motion, describe, load_image_folder, load_training_data, load_video,
                               render_sequence, static_spans)
from scdepth_mini.data.folders import STATIC_THRESHOLD, fov_intrinsics, frame_differences
from scdepth_mini.data.tensors import images_to_tensor
from scdepth_mini.demo_model import shipped_checkpoint
from scdepth_mini.evaluate import evaluate_checkpoint
from scdepth_mini.metrics import depth_errors
from scdepth_mini.inference import predict_depths
from scdepth_mini.train import TrainConfig, train
from scdepth_mini.viz import image_grid
from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

torch.set_num_threads(2)
T_START = time.perf_counter()
print("fast mode:", FAST)
""")

md("""
## 1 · Make a video file

A room video at 128×160 whose camera stands still for a stretch in the middle
(`render_sequence(..., static_spans=...)`; the moving object keeps moving), written as an
MJPG `.avi` at 30 frames per second. Replace `video_path` with your own file to use a real
clip (and skip the cells that compare with the rendered ground truth).
""")

code("""
FRAMES = 48 if FAST else 300
STOP = (20, 30) if FAST else (120, 160)                    # frames in which the camera does not move
truth = render_sequence("room", FRAMES, 128, 160, seed=1000, static_spans=[STOP], progress=not FAST)
video_path = Path(tempfile.mkdtemp()) / "my_room.avi"
writer = cv2.VideoWriter(str(video_path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (160, 128))
for img in truth.images:
    writer.write(cv2.cvtColor(img, cv2.COLOR_RGB2BGR))     # OpenCV wants BGR
writer.release()
print(f"wrote {video_path} ({video_path.stat().st_size / 1e6:.2f} MB, {FRAMES} frames, camera still in frames {STOP[0]}..{STOP[1] - 1})")
""")

md("""
## 2 · Load it: frame step, intrinsics, static spans

`load_video(path, K=None, fov_deg=None, step=1, max_frames=None, resize=None)` decodes the
file into (N,H,W,3) uint8 RGB. Without `K` it builds one from a horizontal field of view
(60° unless you say otherwise): $f = (W/2)/\\tan(\\text{fov}/2)$, principal point at the image
centre — and says so in `intrinsics_note`. Every pixel-level geometry of chapters 01–04
goes through $K$, so a wrong guess bends the learned depth and poses; if you can, calibrate
(OpenCV's chessboard calibration) or read the focal length from the camera's metadata.

`step` keeps every k-th frame: what matters is how far the camera moves between the frames
of a snippet (KITTI's 10 fps at driving speed moves about a metre; a hand-held 30 fps clip
much less). `check_motion` / `static_spans` flag pairs whose mean grey-level difference
(after downscaling to 64 px, which averages away sensor noise) is below 0.5.
""")

code("""
video = load_video(video_path)                               # K guessed from a 60° field of view
print(describe(video))
true_fov = np.degrees(2 * np.arctan(160 / 2 / truth.K[0, 0]))
print(f"\\ntrue K: fx={truth.K[0, 0]:.1f} (a {true_fov:.1f}° field of view); the 60° guess is off by "
      f"{100 * (video.K[0, 0] / truth.K[0, 0] - 1):+.1f} % in focal length")
video = load_video(video_path, fov_deg=true_fov)            # what you would do once you know the camera
report = check_motion(video)
print(f"static spans {report.static_spans}, {report.fraction_static:.0%} of the pairs static")
print("the JPEG round trip changed pixels by", f"{np.abs(video.images.astype(int) - truth.images).mean():.2f} grey levels on average")
""")

md("""
**Explore:** the frame step and the static threshold. A larger step makes every pair move
more (and halves the frames); the still stretch stays static whatever the step, because
nothing moves except the object. A threshold set too high would flag slow but real motion.
""")

code("""
def motion_view(step=1, threshold=STATIC_THRESHOLD):
    imgs = video.images[::step]
    diff = frame_differences(imgs)
    spans = static_spans(imgs, threshold)
    fig, ax = plt.subplots(figsize=(8, 2.6), layout="constrained")
    ax.plot(np.arange(1, len(imgs)) * step, diff, "o-", ms=3, label="mean |I_i − I_{i−1}| (grey levels, 64 px wide)")
    ax.axhline(threshold, color="C3", ls="--", label=f"threshold {threshold:g}")
    for a, b in spans:
        ax.axvspan(a * step - 0.5, (b - 1) * step + 0.5, color="0.85", zorder=0)
    ax.set(xlabel="original frame index", ylabel="difference", yscale="log",
           title=f"step {step}: {len(imgs)} frames, static spans (kept-frame indices) {spans}")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8)
    return fig


motion_widget = figure_app(motion_view, step=widgets.IntSlider(value=1, min=1, max=4, description="step"),
                                    threshold=widgets.FloatSlider(value=STATIC_THRESHOLD, min=0.1, max=5.0, step=0.1,
                                                                  description="threshold"))
display(motion_widget)
motion_widget.controls["step"].value = 2      # set once in code: every 2nd frame
""")

md("""
The same clip as a folder of images (what `ffmpeg -i clip.mp4 frames/%05d.png` would give
you) reads with `load_image_folder`; both return a `VideoFrames`.
""")

code("""
folder = video_path.parent / "frames"
folder.mkdir(exist_ok=True)
for i, img in enumerate(video.images[:12]):
    cv2.imwrite(str(folder / f"{i:05d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
as_folder = load_image_folder(folder, fov_deg=true_fov, step=2)
print(describe(as_folder))
""")

md("""
## 3 · Train on it

Snippets must not straddle the still stretch (a static pair gives every depth the same
photometric error; the auto-mask of §3.4 would discard most of it anyway), so the clip is
cut into its moving runs (`moving_runs`), and snippets never cross from one run to the next.
`TrainConfig(data=...)` does all of this from a path: a video file, a folder of frames (with
a `cam.txt` beside them if you have one) or an SC-Depth prepared folder, with `data_step`
and `data_fov` playing the parts of `load_video`'s `step` and `fov_deg`, and every frame
resized to the training size with $K$ following; `train()` prints what it read
(`load_training_data` returns the same as a `TrainingData`). From a shell, the same run is

    scdepth-mini train --preset cpu-tiny --data my_clip.mp4 --data-step 3 --fov 65 --size 128x160 --out runs/mine

Only a prepared folder's `val.txt` scenes give a validation split; without ground truth,
validation reports Eq. 1's terms on them (what the release's `validate_without_gt` does).
The preset `cpu-tiny` is the small network of chapter 08; in fast mode it takes two steps,
which only shows that the pipeline runs.
""")

code("""
found = load_training_data(video_path, (128, 160), fov_deg=true_fov)
print("moving runs:", [f"{run.name}: {len(run)} frames" for run in found.train])

cfg = TrainConfig.preset("cpu-tiny", data=str(video_path), data_fov=float(true_fov), height=128, width=160,
                         steps=2 if FAST else 200, batch_size=1 if FAST else 2, lr=5e-4, seed=0)
result = train(cfg)
depth_net, history = result.depth_net, result.history

fig, ax = plt.subplots(figsize=(7, 2.6), layout="constrained")
for term in ("total", "photo", "geometry", "smooth"):
    ax.plot([h[term] for h in history], label=term)
ax.set(xlabel="step", ylabel="loss", title=f"training on {video.name} ({cfg.steps} steps)")
ax.legend(fontsize=8)
plt.show()
""")

md("""
With a real clip there is no GT to score against; here there is (the rendered depth of the
same frames), so we can say how far the few steps got — on the *training* frames, which is
a lenient test.
""")

code("""
moving = np.array([i for i in range(len(video)) if not any(a <= i < b for a, b in report.static_spans)])
sample = moving[:: max(1, len(moving) // 12)]
pred = predict_depths(depth_net, images_to_tensor(video.images[sample]))
gt = torch.from_numpy(truth.depths[sample])[:, None]
err = depth_errors(gt, pred, "nyu", "paper")
flat = depth_errors(gt, torch.ones_like(pred), "nyu", "paper")   # the bar: a constant depth map, median-scaled
print(f"own model after {cfg.steps} steps, {len(sample)} frames of its own clip: AbsRel {err.abs_rel:.3f}, δ1 {err.a1:.3f}; "
      f"a constant depth map scores AbsRel {flat.abs_rel:.3f} — "
      + ("the model beats it" if err.abs_rel < flat.abs_rel else "the model does NOT beat it: no depth learned yet"))
i = len(sample) // 2
display(image_grid([("frame", video.images[sample[i]], "rgb"), ("GT depth", truth.depths[sample[i]], "depth"),
                    ("prediction (own model)", pred[i, 0].numpy(), "depth")], ncols=3, panel_size=(3.2, 2.4)))
""")

md("""
## 4 · Zero-shot: the model of the other scene

The paper's Table 8 runs KITTI-trained networks on KAIST without fine-tuning. In miniature:
the shipped **corridor** model (a street-like scene, 64×224) on held-out **room** video,
against the shipped **room** model on the same scene. Depth is median-scaled per frame
(chapter 09), so this measures the *shape* of the depth, not its unit.
""")

code("""
ZS_FRAMES = 8 if FAST else 40
rows = {}
for name, ckpt in (("room model on room (in domain)", shipped_checkpoint("room", "full")),
                   ("corridor model on room (zero-shot)", shipped_checkpoint("corridor", "full"))):
    ev = evaluate_checkpoint(ckpt, scene="room", frames=ZS_FRAMES, seed=1000)
    rows[name] = ev
    print(f"{name:<36} AbsRel {ev.errors['abs_rel']:.3f}  δ1 {ev.errors['a1']:.3f}  scale std {ev.scale_std:.3f}  "
          f"Table 5 fitness {ev.consistency['fitness']:.3f}")
a, b = rows.values()
print("zero-shot is " + ("worse" if b.errors["abs_rel"] > a.errors["abs_rel"] else "NOT worse")
      + f" than in-domain here (AbsRel {b.errors['abs_rel']:.3f} vs {a.errors['abs_rel']:.3f})")
""")

md("""
## 5 · A checklist for your own data

* **Intrinsics.** Known $K$ beats a field-of-view guess; if you resize or crop, $K$ must
  follow (`resize=` does it exactly). Fisheye or strongly distorted lenses need undistorting
  first: the warp of chapter 02 is a pinhole model.
* **Motion per frame.** Choose `step` so that consecutive kept frames move visibly but still
  overlap mostly; check `frame_differences`. Cut out static spans (`check_motion`).
* **Rotation-heavy, hand-held video** is hard for PoseNet (the paper's NYUv2 experiments
  remove the rotation between pairs; chapter 07's weak rectification, Table 4).
* **Moving objects** are handled by the masks of chapter 05 only when they cover a small part
  of the image; a video dominated by one moving object teaches its motion, not depth.
* **Exposure and colour** changes break photometric constancy; lock the exposure if you can.
* **Image size:** multiples of 32 for the networks (the DispNet decoder); keep the aspect
  ratio of training at test time.
* **Scale:** the trained depth has an arbitrary unit. SC-Depth makes it *consistent* along
  a video, not metric; one known distance (or an IMU, as the paper's limitations say)
  fixes it.
* **Evaluate** on frames you did not train on, and look at the depth of a few frames before
  trusting any number.
""")

md("""
> **Paper vs released code — data preparation**
>
> * The release trains from **prepared folders** in the SfMLearner layout
>   (`root/<scene>/*.jpg`, a `cam.txt` with $K$, `train.txt` / `val.txt` listing the
>   scenes); `data.load_prepared_folder` reads exactly that. For a raw video you would
>   extract frames, write `cam.txt` and drop static frames yourself; `load_video`,
>   `fov_intrinsics` and `check_motion` do these steps in memory here.
> * The paper's real-world demo (Fig. 1) runs the KITTI models **without fine-tuning**; our
>   zero-shot test above is the same idea between two synthetic scenes.
> * The release trains only from prepared folders (and validates on their `val.txt` scenes);
>   `TrainConfig(data=...)` also takes a video file or a plain folder of frames, and cuts
>   out the stops the release expects you to have removed.
""")

md("""
## Summary

* `load_video` / `load_image_folder` → `VideoFrames` (images + $K$, with a note on where $K$
  came from); `step` sets the motion per pair; `check_motion` finds static spans to cut.
* `TrainConfig(data=path)` (`scdepth-mini train --data`) trains on a video, a folder of frames
  or a prepared folder, cut into its moving runs (`moving_runs`, `load_training_data`).
  `scdepth-mini predict --checkpoint C --data clip.mp4 --out DIR` then writes the depth of
  every frame (`.npy`, and a colour `.png` to look at). `scdepth-mini slam --data clip.mp4 --checkpoint C --init posenet
  --out DIR` runs chapter 11's pseudo-RGBD SLAM on it (`pseudo_rgbd.run_frames`), and
  `scdepth-mini eval --data frames/ --gt depth/` scores it where you do have depth.
* Zero-shot from one scene to another works only as far as the scenes look alike — compare
  with an in-domain model before concluding anything.

**Exercises:** none graded for this chapter — the checklist above is the exercise: run it
on a clip of your own. The graded data exercises are in `exercises/ch07_data.ipynb`.
""")

code("""
print(f"chapter run time: {time.perf_counter() - T_START:.1f} s")
""")


TARGET, render = CH.target, CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
