"""Generate book/00_welcome.ipynb (run: .venv/bin/python book/_build/make_ch00.py)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402
from nbgen import code, md  # noqa: E402

TARGET = "00_welcome.ipynb"

CELLS = [
    md(r"""
    # 00 · Welcome: SC-Depth from scratch

    This course rebuilds **SC-Depth** — *Unsupervised Scale-consistent Depth Learning from Video*
    (Bian, Zhan, Wang, Li, Zhang, Shen, Cheng, Reid; IJCV 2021) — one idea per chapter, on tiny
    synthetic videos that run on a laptop CPU.

    The paper's question: can a network learn **depth from a single image** and **camera motion
    from two images** using nothing but unlabeled video? Yes, if we let the two networks explain
    each video frame from its neighbours (a *photometric* loss) — and SC-Depth's contribution is to
    make the predicted depth **scale-consistent** across the video (a *geometry consistency* loss
    $L_G$ and a *self-discovered mask* $M_s$), so that the depth and pose can feed a SLAM system
    (*Pseudo-RGBD SLAM*).

    In this chapter we fix the conventions the whole book uses, look at the data, and take a tour
    of the one-command demo that shows every loss term at once.
    """),
    md(r"""
    ## The course map

    | chapter | what we build | paper |
    |---|---|---|
    | **00** welcome (this one) | conventions, the data, a tour of the demo | §3.1, Eq. 1 |
    | **01** pinhole camera and pose vectors | `project` / `unproject`, Euler vs axis-angle, `T_a_b` | §3.1, §5.1 |
    | **02** inverse warping | synthesise $I'_a$ from $I_b$ with depth + pose; valid mask; `align_corners` | §3.1–3.2, Fig. 3 |
    | **03** photometric loss | L1, SSIM, NCC, the 0.85 / 0.15 mix, edge-aware smoothness | §3.2, Eq. 2–4 |
    | **04** geometry consistency | $D_\text{diff}$, $L_G$, scale consistency, registration fitness | §3.3, Eq. 5–6 |
    | 05 masks | self-discovered mask $M_s$, auto-mask $M_a$ | §3.4, Eq. 7–9 |
    | 06 networks | DepthNet, PoseNet | §5.1 |
    | 07 data | synthetic scenes, snippets, augmentation with intrinsics | §5.1 |
    | 08 training | the full objective, Eq. 1 | §3.1, §5.1 |
    | 09 evaluation | depth metrics, the ablation in miniature | §5.2, Tables 2 and 6 |
    | 10–13 | visual odometry, Pseudo-RGBD SLAM, TSDF fusion, your own video | §4, §5.3 |

    Every chapter has the same skeleton: what we build and why, the equation, a picture, then the
    code — calling the library `scdepth_mini`, never pasting it (run `inspect.getsource(fn)` to read
    an implementation). A **"paper vs released code"** box marks each place where the authors'
    released code (SC-SfMLearner-Release) does something the paper does not say. After the chapter,
    the exercises ask you to write the pieces yourself and check them against the library.
    """),
    md(r"""
    ### Fast mode

    Every chapter reads the environment variable `SCDEPTH_FAST`. The test suite sets
    `SCDEPTH_FAST=1`: smaller images and fewer frames, so the whole chapter runs in well under a
    minute. Without it you get the real experiment. Long loops show a progress bar.
    """),
    code(r"""
    %matplotlib inline
    import inspect
    import os
    import tempfile
    from pathlib import Path

    import ipywidgets as widgets
    import numpy as np
    import torch
    from IPython.display import Image, display

    import scdepth_mini as sm
    from scdepth_mini.data import denormalize, normalize, render_sequence, sequence_tensors
    from scdepth_mini.demo import format_table, run_foundation_demo
    from scdepth_mini.viz import image_grid

    FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")
    torch.set_num_threads(2)
    NUM_FRAMES = 6 if FAST else 30
    print(f"FAST={FAST}: {NUM_FRAMES} frames per sequence")
    """),
    md(r"""
    ## Conventions, decided once

    The library states its conventions in one place, the docstring of `scdepth_mini.geometry`.
    Every function, test and chapter follows them:
    """),
    code(r"""
    print(sm.geometry.__doc__)
    """),
    md(r"""
    In short:

    | quantity | name | shape | notes |
    |---|---|---|---|
    | image | `img_tgt`, `img_src` | (B,3,H,W) | floats in [0, 1]; `normalize()` gives $(x-0.45)/0.225$ |
    | depth | `depth_tgt` | (B,1,H,W) | z-depth in metres (along the optical axis), > 0 |
    | intrinsics | `K` | (B,3,3) or (3,3) | pixels; pixel centres at integer coordinates |
    | rigid transform | `T_a_b` | (B,4,4) | $X_a = T_{ab} X_b$ — subscripts cancel: $T_{ac} = T_{ab} T_{bc}$ |
    | pose vector | `pose_vec` | (B,6) | $[t_x,t_y,t_z,r_x,r_y,r_z]$, Euler radians, $R = R_x R_y R_z$ |
    | masks | `valid`, `self_mask`, ... | (B,1,H,W) | floats |

    Camera frames are OpenCV's: **x right, y down, z forward**. Trajectories are camera-to-world,
    `T_w_c`. The paper's *reference* frame $I_a$ is our **target** (`tgt`, the frame we reconstruct)
    and its *source* $I_b$ is our **source** (`src`, the frame we sample from).
    """),
    md(r"""
    ## The data: tiny synthetic videos with exact ground truth

    Real videos have no ground-truth depth at every pixel. Our ray-cast scenes do: every frame
    comes with RGB, z-depth, the camera pose, $K$ and a mask of independently moving objects. Two
    scenes imitate the paper's data sets: `corridor` (a KITTI-like drive) and `room` (an NYU-like
    hand-held camera). Each pixel gets the colour of the one ray through its centre; a camera's
    pixel averages the light over its area, and `render_sequence(..., antialias=True)` does that
    too (chapter 9 shows what the difference does to far surfaces).
    """),
    code(r"""
    seq = render_sequence("corridor", NUM_FRAMES, 128, 416, seed=0)
    st = sequence_tensors(seq)  # numpy -> torch, images in [0, 1]
    for name in ("img", "depth", "T_w_c", "K", "motion"):
        x = getattr(st, name)
        print(f"{name:>6}: {tuple(x.shape)} {x.dtype}")
    """),
    code(r"""
    i = NUM_FRAMES // 2
    image_grid([
        (f"frame {i} (RGB)", st.img[i], "rgb"),
        ("GT z-depth", st.depth[i], "depth"),
        ("GT moving-object mask", st.motion[i], "mask"),
        ("normalised image, channel 0", normalize(st.img[i])[0], "error", {"vmin": -2, "vmax": 2, "cmap": "coolwarm"}),
    ], ncols=2, panel_size=(5.0, 2.0))
    """),
    md(r"""
    The depth colour map shows **inverse** depth (near = bright): that is how the networks see it,
    and it keeps the far road readable. The last panel is what the networks and — in the released
    code — the losses actually receive: the image shifted by 0.45 and divided by 0.225.

    > **Paper vs released code: the colours the losses see.**
    > The paper writes its losses on "the image". The release normalises every image,
    > $(x - 0.45)/0.225$, and feeds that tensor to both networks **and** to every loss (the
    > photometric L1 and SSIM, the auto-mask, the smoothness edge weights). A colour error of 0.1
    > in [0, 1] units is therefore 0.44 in the loss, and the clamp of the L1 term to [0, 1]
    > (chapter 03) bites sooner. The library keeps the two apart: images in [0, 1] everywhere,
    > `normalize()` right before a loss when we want the release's numbers.
    """),
    md(r"""
    ### Try it: scrub through the video

    Move the slider. Watch the oncoming car (white in the motion mask) grow, and the depth of the
    road stay fixed in the image while the walls stream past: the camera drives forward.
    """),
    code(r"""
    from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

    def show_frame(frame=0):
        return image_grid([
            (f"frame {frame}", st.img[frame], "rgb"),
            ("depth", st.depth[frame], "depth", {"vmin": 1.0, "vmax": 80.0}),
            (f"moving: {100 * float(st.motion[frame].mean()):.1f}% of pixels", st.motion[frame], "mask"),
        ], ncols=3, panel_size=(4.0, 1.6))

    scrubber = figure_app(show_frame, frame=widgets.IntSlider(value=0, min=0, max=NUM_FRAMES - 1, description="frame"))
    display(scrubber)
    scrubber.controls["frame"].value = NUM_FRAMES - 1  # what a drag does: the callback redraws the panels
    """),
    md(r"""
    ## `T_a_b`: subscripts cancel

    A transform `T_a_b` takes points **from** frame b **into** frame a. Chain two and the inner
    subscripts cancel. The relative pose that the warp needs (chapter 02) is

    $$T_{\text{src}\leftarrow\text{tgt}} = T_{\text{src},w}\,T_{w,\text{tgt}} = (T_{w,\text{src}})^{-1}\,T_{w,\text{tgt}},$$

    written `T_src_tgt = inverse_pose(T_w_src) @ T_w_tgt`. Let us check it on one point.
    """),
    code(r"""
    T_w_tgt, T_w_src = st.T_w_c[i:i + 1], st.T_w_c[i - 1:i]
    T_src_tgt = sm.inverse_pose(T_w_src) @ T_w_tgt        # (1,4,4)
    X_tgt = torch.tensor([[1.0, 0.5, 10.0, 1.0]], dtype=torch.float64).T  # a point 10 m ahead, homogeneous
    via_world = sm.inverse_pose(T_w_src)[0] @ (T_w_tgt[0] @ X_tgt)       # tgt -> world -> src
    direct = T_src_tgt[0] @ X_tgt
    print("X_src via the world:", via_world[:3, 0].numpy().round(4))
    print("X_src with T_src_tgt:", direct[:3, 0].numpy().round(4))
    print("same:", torch.allclose(via_world, direct), f"  z_src - z_tgt = {float(direct[2, 0] - X_tgt[2, 0]):+.3f} m")
    print("the same thing, ready-made:", torch.allclose(st.relative_pose(src=i - 1, tgt=i).double(), T_src_tgt, atol=1e-6))
    """),
    md(r"""
    Read the numbers against your intuition: the source is the **earlier** frame and the car
    drives forward, so the source camera is about 0.6 m behind the target camera and a point
    ahead of the target is *farther* from the source: $z_\text{src} > z_\text{tgt} = 10$ m.
    This habit — predict the sign, then look — catches pose-direction bugs, the most common bug
    in this field.
    """),
    md(r"""
    ## A tour of the demo

    `make demo` (or `scdepth-mini demo`) renders a 3-frame snippet and evaluates the full
    SC-Depth objective with **ground-truth** depth and pose. With the truth, the warp is exact
    wherever the world is static and visible in both frames, so every remaining error has a cause
    we can name. We call the same function here, writing into a temporary folder.
    """),
    code(r"""
    demo_size = (64, 208) if FAST else (128, 416)
    with tempfile.TemporaryDirectory() as tmp:
        result = run_foundation_demo(tmp, scene="corridor", height=demo_size[0], width=demo_size[1], seed=0)
        display(Image(filename=str(result.figure_path), width=1000))
        metrics = result.metrics
    print(format_table(metrics))
    """),
    md(r"""
    How to read it (target ← source 0 pair), and where each panel is built:

    * **Row 1** — target, source, the source warped into the target with GT depth and pose
      (chapter 02), and its valid mask: pixels whose projection lands inside the source image.
    * **Photometric error** — near zero on the static scene; what remains is 8-bit rounding and
      bilinear resampling. The moving car breaks the static-world assumption (chapter 03).
    * **Auto-mask $M_a$, self-discovered mask $M_s$** — which pixels the loss keeps, and how much
      it trusts each (chapter 05); compare $1-M_s$ with the GT moving-object mask.
    * **$D_\text{diff}$** — zero on the static scene with GT depth; scale one source depth by 1.05
      and it lights up everywhere: that is what $L_G$ penalises (chapter 04).
    * **Zero pose** — a wrong camera motion: the photometric term reacts.
    * **Official profile** — the same loss computed the way the authors' release computes it
      (chapter 02 explains why it is not exactly zero even with the truth).

    In the table, `geometry` is $L_G$ summed over the four directed pairs: compare `gt_clean` with
    `scaled_depth`.
    """),
    code(r"""
    losses = metrics["losses"]
    print(f"L_G with GT depth:         {losses['gt_clean']['geometry']:.4f}")
    print(f"L_G with source depth x1.05: {losses['scaled_depth']['geometry']:.4f}")
    print(f"photo with GT pose: {losses['gt_no_auto_mask']['photo']:.4f}   with a zero pose: {losses['zero_pose']['photo']:.4f}")
    """),
    md(r"""
    ## The objective in one line

    Everything the demo computed is one line of the paper, Eq. 1 (§3.1):

    $$L = \alpha\,L_P^M + \beta\,L_S + \gamma\,L_G, \qquad \alpha = 1,\ \beta = 0.1,\ \gamma = 0.5 \ \text{(§5.1)}.$$

    $L_P^M$ is the photometric loss weighted by the self-discovered mask, $L_S$ the edge-aware
    smoothness, $L_G$ the geometry consistency loss. The library's `LossConfig` holds these switches
    and weights:
    """),
    code(r"""
    print(sm.LossConfig())
    print(sm.LossConfig.official())
    """),
    md(r"""
    > **Paper vs released code: two profiles.**
    > The library reproduces the authors' release to the last bit when asked
    > (`profile="official"`, `LossConfig.official()`), and is *clean* by default. They differ in
    > exactly two places: how `grid_sample`'s coordinates are normalised (chapter 02) and a guard
    > that makes a masked mean over fewer than 10 000 values return 0 (chapter 03). Everything
    > else — SSIM window, weights, the summed four pairs, the masks — is the release's choice in
    > both profiles.
    """),
    md(r"""
    ## Summary

    * Shapes (B,C,H,W); z-depth; OpenCV camera frames; `T_a_b` maps b into a and subscripts cancel;
      `T_src_tgt = inverse_pose(T_w_src) @ T_w_tgt`.
    * The synthetic scenes give exact depth, pose, $K$ and moving-object masks.
    * With ground truth every SC-Depth loss term is near zero; each perturbation lights up the term
      built to catch it.

    **Next:** chapter 01 builds the camera model that all of this rests on.
    Exercises start with chapter 01: `exercises/ch01_*.ipynb`.
    """),
]


CH = nbgen.Chapter("00", TARGET, CELLS)
render = CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
