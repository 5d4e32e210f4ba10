"""Generate book/04_geometry_consistency.ipynb (run: .venv/bin/python book/_build/make_ch04.py)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402
from nbgen import code, md  # noqa: E402

TARGET = "04_geometry_consistency.ipynb"

CELLS = [
    md(r"""
    # 04 · Geometry consistency and scale consistency

    **What we build:** the depth inconsistency map $D_\text{diff}$ between two frames' depth maps,
    and from it the geometry consistency loss $L_G$ — SC-Depth's main contribution (§3.3 of the
    paper, Eq. 5–6, Fig. 2–3).

    **Why:** a monocular video cannot reveal the absolute scale of the world. Double every depth
    and every translation and all images stay the same, so the photometric loss is blind to
    scale. Worse, nothing stops the network from choosing a *different* scale for every frame —
    fine for a single depth map, fatal for visual odometry and SLAM, which chain frames together.
    $L_G$ asks adjacent frames' depths to describe the same 3-D structure; pairwise agreement then
    propagates along the video, and the depth becomes **scale-consistent**.
    """),
    code(r"""
    %matplotlib inline
    import os

    import ipywidgets as widgets
    import matplotlib.pyplot as plt
    import numpy as np
    import torch
    from IPython.display import display
    from tqdm.auto import tqdm

    import scdepth_mini as sm
    from scdepth_mini.data import normalize, render_sequence, sequence_tensors
    from scdepth_mini.metrics import depth_consistency
    from scdepth_mini.viz import image_grid

    FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")
    torch.set_num_threads(2)
    H, W = (128, 160) if FAST else (256, 320)
    NUM_SCALES = 13 if FAST else 41
    STRIDE = 2 if FAST else 3          # back-project every STRIDE-th pixel for the registration
    THRESHOLD = 0.05                   # metres, the registration's inlier distance
    seq = render_sequence("room", 3, H, W, seed=0)
    st = sequence_tensors(seq)
    tgt, src = 1, 0
    img_tgt, img_src = normalize(st.img[tgt:tgt + 1]), normalize(st.img[src:src + 1])
    depth_tgt, depth_src = st.depth[tgt:tgt + 1], st.depth[src:src + 1]
    T_src_tgt, K = st.relative_pose(src=src, tgt=tgt), st.K
    print(f"FAST={FAST}: room {H}x{W}; pair {tgt} <- {src}")
    """),
    md(r"""
    ## The scale ambiguity, measured

    Multiply both depth maps **and** the translation by the same $s$: every 3-D point moves along
    its ray and every projection stays put. The photometric loss — and $L_G$ — cannot see it:
    """),
    code(r"""
    cfg = sm.LossConfig(use_auto_mask=False)
    def scaled_pose(T, s):  # the same rotation, translation × s
        T = T.clone(); T[:, :3, 3] *= s; return T

    for s in (1.0, 0.5, 3.0):
        p = sm.pair_terms(img_tgt, img_src, depth_tgt * s, depth_src * s, scaled_pose(T_src_tgt, s), K, cfg)
        print(f"depths and translation x {s:3.1f}:  photometric {float(p.photo):.5f}   L_G {float(p.geometry):.5f}")
    """),
    md(r"""
    So scale is a free choice *per training pair*. What $L_G$ penalises is a mismatch between the
    scales of the **two** depth maps of a pair.

    ## The equations

    Take the target depth $D_a$, lift it to 3-D, move it into the source camera with $P_{ab}$ —
    the $z$ of those points is $D_b^a$, the depth the source camera *should* see. The source
    network's own depth, bilinearly sampled at the same projections, is $D'_b$ (the same sampling
    as the image warp of chapter 02). Eq. 5 and 6:

    $$D_\text{diff}(p) = \frac{|D_b^a(p) - D'_b(p)|}{D_b^a(p) + D'_b(p)}, \qquad
    L_G = \frac{1}{|\mathcal{V}|}\sum_{p\in\mathcal{V}} D_\text{diff}(p).$$

    Dividing by the sum makes the measure **relative** (a 10 cm error at 1 m counts like 1 m at
    10 m), **symmetric** in the two depths, and bounded to $[0, 1)$.
    """),
    code(r"""
    w = sm.inverse_warp(img_src, depth_tgt, T_src_tgt, K, depth_src=depth_src)
    D_ba, D_b = w.depth_computed, w.depth_sampled            # (1,1,H,W): D_b^a and D'_b
    diff = sm.depth_inconsistency(D_ba, D_b)                  # Eq. 5
    print(f"L_G (GT depths) = {float(sm.masked_mean(diff, w.valid)):.5f}")
    d_opts = {"vmin": float(D_ba.min()), "vmax": float(D_ba.max())}
    display(image_grid([
        ("target image", st.img[tgt], "rgb"),
        ("$D_b^a$: target points' z in the source camera", D_ba, "depth", d_opts),
        ("$D'_b$: source depth sampled there", D_b, "depth", d_opts),
        ("GT moving object (target)", st.motion[tgt], "mask"),
        ("$D_\\mathrm{diff}$ (GT depths)", diff * w.valid, "error", {"vmax": 0.2}),
        ("$D_\\mathrm{diff}$, source depth × 1.1", sm.depth_inconsistency(D_ba, D_b * 1.1) * w.valid, "error", {"vmax": 0.2}),
    ], ncols=3, panel_size=(3.6, 3.0)))
    """),
    md(r"""
    With ground truth, $D_\text{diff}$ is zero wherever the world is static and seen by both
    cameras. It lights up on the **moving ball** (its points moved, so their depth in the source
    disagrees — mostly along its outline here, as it rolls slowly) and along **occlusion** edges (the sampled source depth belongs to a different
    surface). This is exactly the information the self-discovered mask $M_s = 1 - D_\text{diff}$
    of chapter 05 uses. Scale the source depth by 1.1 and the whole image lights up evenly:
    on static pixels $D_\text{diff} = |s - 1| / (s + 1) = 0.048$.
    """),
    md(r"""
    ## Scale one frame: $L_G$ and the registration fitness react

    Now the experiment of this chapter. Keep the target depth and the GT pose, multiply the
    **source** depth by $s$, and measure:

    * $L_G$ of the pair, against the static-world prediction $|s-1|/(s+1)$;
    * the photometric loss — which does not depend on the source depth at all, except through
      $M_s$;
    * the **registration fitness** of the paper's depth-consistency table (Seq. 09: 0.689 with
      $L_G$, 0.663 without, 0.384 for Monodepth2): back-project both frames, move the source
      cloud into the target frame with the relative pose, and count the fraction of source points
      with a target point closer than 5 cm (`metrics.depth_consistency`, Open3D's
      `evaluate_registration`).
    """),
    code(r"""
    T_tgt_src = sm.inverse_pose(T_src_tgt)                   # X_tgt = T_tgt_src X_src
    cfg_on, cfg_off = sm.LossConfig(use_auto_mask=False), sm.LossConfig(use_auto_mask=False, use_self_mask=False)
    scales = np.unique(np.concatenate([np.geomspace(0.5, 2.0, NUM_SCALES), [1.0, 1.02, 1.05, 1.2]]))
    rows = []
    for s in tqdm(scales, desc="source depth scale"):
        on = sm.pair_terms(img_tgt, img_src, depth_tgt, depth_src * s, T_src_tgt, K, cfg_on)
        off = sm.pair_terms(img_tgt, img_src, depth_tgt, depth_src * s, T_src_tgt, K, cfg_off)
        reg = depth_consistency(depth_tgt, depth_src * s, K, T_tgt_src, THRESHOLD, stride=STRIDE)
        rows.append((float(on.geometry), float(on.photo), float(off.photo), reg.fitness))
    L_G, photo_ms, photo_plain, fitness = map(np.array, zip(*rows))

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.4))
    a1.plot(scales, L_G, "o-", ms=3, label="$L_G$ (measured)")
    a1.plot(scales, np.abs(scales - 1) / (scales + 1), "k--", lw=1, label="$|s-1|/(s+1)$")
    a1.plot(scales, photo_plain, "s-", ms=3, label="photometric, no $M_s$")
    a1.plot(scales, photo_ms, "^-", ms=3, label="photometric with $M_s$")
    a1.set(xscale="log", xlabel="source depth scale s", ylabel="loss", title="only $L_G$ (and $M_s$) see the scale")
    a1.legend(fontsize=8)
    a2.plot(scales, fitness, "o-", ms=3, color="C3")
    a2.set(xscale="log", xlabel="source depth scale s", ylabel=f"fitness @ {100 * THRESHOLD:.0f} cm",
           title="registration of the two clouds", ylim=(0, 1.02))
    for a in (a1, a2):
        a.axvline(1.0, color="0.6", ls=":")
    plt.show()
    for target_s in (1.0, 1.05, 1.2):
        i = int(np.argmin(np.abs(scales - target_s)))
        print(f"s = {scales[i]:.3f}: L_G {L_G[i]:.4f}   photometric (no M_s) {photo_plain[i]:.4f}   fitness {fitness[i]:.3f}")
    """),
    md(r"""
    Three lessons:

    1. $L_G$ follows $|s-1|/(s+1)$: a clean, smooth, scale-free signal with a sharp minimum at
       the consistent scale. The gradient of $L_G$ pulls the two depths towards agreement.
    2. Without the self-mask the photometric loss is **flat**: the target←source warp uses only
       the target depth. (With $M_s$ it even *falls* for a wrong scale — a large $D_\text{diff}$
       down-weights the photometric error. That is why $L_G$ must accompany $M_s$: alone, the mask
       would reward inconsistency.)
    3. The fitness collapses within a few percent of scale error: at 5 cm, a 5 % error on depths
       of 2–5 m moves points by 10–25 cm. A few percent of scale drift per frame is invisible in a
       single depth map and ruinous for dense fusion (chapter 12).
    """),
    md(r"""
    ### Try it: scale one frame's depth

    Drag the scale and the threshold. The panel shows $D_\text{diff}$ on the valid pixels, the
    pair's $L_G$ and the fitness. Try $s = 1.02$ at 5 cm and at 20 cm: how tolerant is the
    registration, and how does that compare with what $L_G$ reports?
    """),
    code(r"""
    from scdepth_mini.viz.widgets import Explorer   # controls -> compute -> figure + label, redrawn on change

    def consistency_view(scale, threshold_cm):   # -> (pair terms, registration result)
        p = sm.pair_terms(img_tgt, img_src, depth_tgt, depth_src * scale, T_src_tgt, K, cfg_on)
        return p, depth_consistency(depth_tgt, depth_src * scale, K, T_tgt_src, threshold_cm / 100, stride=STRIDE)

    def describe(r, v):
        p, reg = r
        return (f"source depth × {v['scale']:.2f}: L_G <b>{float(p.geometry):.4f}</b> &nbsp; fitness @ "
                f"{v['threshold_cm']:.0f} cm <b>{reg.fitness:.3f}</b> (inlier RMSE {100 * reg.inlier_rmse:.1f} cm)")

    consistency_app = Explorer(
        "", dict(scale=widgets.FloatSlider(1.0, min=0.8, max=1.25, step=0.01, description="src depth ×", continuous_update=False),
                 threshold_cm=widgets.FloatSlider(5.0, min=1.0, max=30.0, step=1.0, description="thr (cm)", continuous_update=False)),
        consistency_view,
        lambda r, _v: image_grid([("D_diff on valid pixels", r[0].diff_depth * r[0].warp.valid, "error", {"vmax": 0.2})],
                                 ncols=1, panel_size=(5.0, 3.2), dpi=80),
        describe)
    display(consistency_app)
    consistency_app.controls["scale"].value = 1.05     # what a drag does (the callback recomputes)
    print(consistency_app.label.value)
    """),
    md(r"""
    ## The self-mask keeps its gradient

    In the release, $M_s = 1 - D_\text{diff}$ multiplies the photometric map **without** being
    detached. So the photometric loss has a gradient with respect to the *source* depth — through
    $M_s$ — that pushes $D_\text{diff}$ **up** where the photometric error is large (a larger
    inconsistency lowers the weight of a bad pixel). $L_G$ pushes the other way. We can see both
    with autograd:
    """),
    code(r"""
    def grad_norm(term, use_self_mask):
        d_src = (depth_src * 1.05).requires_grad_()
        p = sm.pair_terms(img_tgt, img_src, depth_tgt, d_src, T_src_tgt, K,
                          sm.LossConfig(use_auto_mask=False, use_self_mask=use_self_mask))
        value = getattr(p, term)
        if not value.requires_grad:       # the term does not depend on depth_src at all
            return 0.0
        (grad,) = torch.autograd.grad(value, d_src, allow_unused=True)
        return 0.0 if grad is None else float(grad.norm())

    print(f"|d photo / d depth_src|, self-mask on : {grad_norm('photo', True):.3e}   (through M_s)")
    print(f"|d photo / d depth_src|, self-mask off: {grad_norm('photo', False):.3e}   (the warp does not use it)")
    print(f"|d L_G   / d depth_src|               : {grad_norm('geometry', True):.3e}")
    """),
    md(r"""
    > **Paper vs released code: geometry consistency.**
    > * **$D_\text{diff}$** is clamped to [0, 1]; $D_b^a$ is the projected $z$ clamped to
    >   $\ge 10^{-3}$ (chapter 02). Outside the source image $D'_b$ samples the zero padding, so
    >   $D_\text{diff} = 1$ there; the valid mask removes those pixels from the mean.
    > * **Which pixels**: $L_G$ is averaged over the same mask as the photometric term — valid
    >   **times the auto-mask** $M_a$ (chapter 05) — not over all valid pixels as Eq. 6 reads.
    > * **The self-mask is not detached** (above). The authors' Lightning rewrite detaches it, so
    >   there the photometric loss never sees the source depth.
    > * **Summed** over four directed pairs per snippet (tgt←src and src←tgt for both sources),
    >   with $\gamma = 0.5$ (0.1 in the Lightning rewrite).
    > * **Fitness**: the paper's table caption divides the inliers by the number of *target*
    >   points; Open3D's `evaluate_registration`, which produced the numbers, divides by the
    >   *source* points — and so does `metrics.registration_metrics`.
    """),
    md(r"""
    ## Summary

    * Monocular depth has a free global scale; what matters for odometry and SLAM is that it is
      the **same** scale in every frame.
    * $D_\text{diff} = |D_b^a - D'_b| / (D_b^a + D'_b)$ (Eq. 5) compares the depth a frame should
      see with the depth it predicts; $L_G$ (Eq. 6) is its mean. With GT depth it is zero on the
      static world and marks moving objects and occlusions.
    * Scaling one frame by $s$ gives $L_G \approx |s-1|/(s+1)$, leaves the unmasked photometric
      loss unchanged, and collapses the registration fitness within a few percent.
    * $M_s$ needs $L_G$: on its own the non-detached mask would reward inconsistency.

    **Exercises:** `exercises/ch04_*.ipynb` — implement the depth inconsistency and $L_G$ and check
    them against `sm.depth_inconsistency` and `pair_terms(...).geometry`.
    """),
]


CH = nbgen.Chapter("04", TARGET, CELLS)
render = CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
