"""Generate book/03_photometric_loss.ipynb (run: .venv/bin/python book/_build/make_ch03.py)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402
from nbgen import code, md  # noqa: E402

TARGET = "03_photometric_loss.ipynb"

CELLS = [
    md(r"""
    # 03 · The photometric loss and edge-aware smoothness

    **What we build:** the per-pixel error between the real target $I_a$ and its reconstruction
    $I'_a$ — a mix of a clamped L1 difference and a structural (SSIM) term — and the smoothness
    prior that fills in depth where the image has no texture (§3.2 of the paper, Eq. 2–4).

    **Why:** it is the only training signal for depth and pose in the whole method. Depth and pose
    are *right* exactly when the warp of chapter 02 reproduces the target; the photometric loss
    measures "how wrong", and its shape decides what the networks learn: robust to outliers (L1),
    to lighting changes (SSIM), and blind in flat regions — hence the smoothness term.
    """),
    code(r"""
    %matplotlib inline
    import inspect
    import os

    import ipywidgets as widgets
    import matplotlib.pyplot as plt
    import numpy as np
    import torch
    from IPython.display import display

    import scdepth_mini as sm
    from scdepth_mini.data import normalize, render_sequence, sequence_tensors
    from scdepth_mini.viz import image_grid

    FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")
    torch.set_num_threads(2)
    H, W = (128, 416) if FAST else (256, 832)
    NUM_SCALES = 7 if FAST else 15
    seq = render_sequence("corridor", 3, H, W, seed=0)
    st = sequence_tensors(seq)
    tgt, src = 1, 0
    # the release feeds NORMALISED colours to every loss (chapter 00); so do we in this chapter
    img_tgt, img_src = normalize(st.img[tgt:tgt + 1]), normalize(st.img[src:src + 1])   # (1,3,H,W)
    depth_tgt = st.depth[tgt:tgt + 1]
    T_src_tgt, K = st.relative_pose(src=src, tgt=tgt), st.K
    warp = sm.inverse_warp(img_src, depth_tgt, T_src_tgt, K)
    print(f"FAST={FAST}: corridor {H}x{W}; pair {tgt} <- {src}")
    """),
    md(r"""
    ## The equations

    Over the valid pixels $\mathcal{V}$ (chapter 02), Eq. 2 of the paper:

    $$L_P = \frac{1}{|\mathcal{V}|}\sum_{p\in\mathcal{V}} \Big(\lambda\,\lVert I_a(p) - I'_a(p)\rVert_1
    + (1-\lambda)\,\frac{1 - \text{SSIM}_{aa'}(p)}{2}\Big), \qquad \lambda = 0.15,$$

    with SSIM (Eq. 3) computed on $3\times3$ patches around each pixel from local means $\mu$,
    variances $\sigma^2$ and the covariance $\sigma_{xy}$:

    $$\text{SSIM}(x, y) = \frac{(2\mu_x\mu_y + C_1)(2\sigma_{xy} + C_2)}{(\mu_x^2 + \mu_y^2 + C_1)(\sigma_x^2 + \sigma_y^2 + C_2)},
    \qquad C_1 = 0.01^2,\ C_2 = 0.03^2.$$

    SSIM is 1 for identical patches; $(1-\text{SSIM})/2$ turns it into a loss in $[0, 1]$. The
    library's pieces: `ssim_loss_map` (the $(1-\text{SSIM})/2$ map), `ncc_loss_map` (SSIM's
    structure term alone — the normalised cross-correlation of the paper's "NCC instead of SSIM"
    ablation), and `photometric_map` (the mix, per pixel and channel, before any mask).
    """),
    code(r"""
    l1_map = (img_tgt - warp.img).abs().clamp(0, 1)
    ssim_map = sm.ssim_loss_map(img_tgt, warp.img)
    ncc_map = sm.ncc_loss_map(img_tgt, warp.img)
    photo_map = sm.photometric_map(img_tgt, warp.img, ssim_weight=0.85)
    print("photometric = 0.15·L1 + 0.85·SSIM map:",
          torch.allclose(photo_map, 0.15 * l1_map + 0.85 * ssim_map, atol=1e-6))
    for name, m in (("L1 (clamped)", l1_map), ("SSIM map", ssim_map), ("NCC map", ncc_map), ("photometric", photo_map)):
        print(f"{name:>13}: mean over valid {float(sm.masked_mean(m, warp.valid)):.4f}")
    v = warp.valid
    display(image_grid([
        ("target (normalised colours, shown in [0,1])", st.img[tgt], "rgb"),
        ("L1 |I_a − I'_a|, clamped to [0,1]", l1_map * v, "error", {"vmax": 0.5}),
        ("SSIM map (1 − SSIM)/2", ssim_map * v, "error", {"vmax": 0.5}),
        ("photometric 0.15·L1 + 0.85·SSIM", photo_map * v, "error", {"vmax": 0.5}),
    ], ncols=2, panel_size=(5.0, 1.9)))
    """),
    md(r"""
    With GT depth and pose most of the image is dark. Where is it not? On the moving car, along
    occlusion edges — and SSIM spreads every such error over a 3×3 neighbourhood, where L1 keeps
    it to the pixel. SSIM compares *patches*: it looks at local structure rather than raw colour.
    """),
    md(r"""
    ## A wrong depth lights the maps up

    The loss is useful only if it is smallest at the right answer. Scale the target depth by a
    factor $s$ (keeping the GT pose) and watch the maps and the means:
    """),
    code(r"""
    def terms_at(scale, src_img=img_src):
        w = sm.inverse_warp(src_img, depth_tgt * scale, T_src_tgt, K)
        maps = {"L1": (img_tgt - w.img).abs().clamp(0, 1), "SSIM": sm.ssim_loss_map(img_tgt, w.img),
                "NCC": sm.ncc_loss_map(img_tgt, w.img), "mix 0.85": sm.photometric_map(img_tgt, w.img)}
        return w, {k: float(sm.masked_mean(m, w.valid)) for k, m in maps.items()}

    panels = []
    for s in (0.7, 1.0, 1.4):
        w, _ = terms_at(s)
        panels.append((f"photometric map, depth × {s}", sm.photometric_map(img_tgt, w.img) * w.valid, "error", {"vmax": 0.5}))
    display(image_grid(panels, ncols=3, panel_size=(4.5, 1.6)))

    scales = np.geomspace(0.5, 2.0, NUM_SCALES)
    curves = {k: [] for k in ("L1", "SSIM", "NCC", "mix 0.85")}
    for s in scales:
        for k, v in terms_at(float(s))[1].items():
            curves[k].append(v)
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    for k, v in curves.items():
        ax.plot(scales, v, "o-", ms=3, label=k)
    ax.set_xscale("log"); ax.axvline(1.0, color="0.6", ls=":")
    ax.set(xlabel="depth scale s (GT pose)", ylabel="mean over valid pixels", title="every term is smallest at the true depth")
    ax.legend(fontsize=8)
    plt.show()
    """),
    md(r"""
    All curves have their minimum at $s = 1$. Too-near depth ($s<1$) errs faster than too-far:
    near points move more between frames, so a relative depth error becomes a larger pixel error.
    Far away the curves flatten: when the depth is large, the warp barely depends on it — the
    photometric loss cannot tell 60 m from 80 m.

    Gradient descent only follows the slope near where the network already is, so what matters
    is also how *far* from $s = 1$ a curve still falls towards it: the loss's basin. The basin is
    as wide as the 3×3 SSIM window and bilinear sampling reach, a pixel or two of displacement;
    for very near points a small relative depth error already moves the match further than
    that. Chapter 9 shows what this does to a car passing within a few metres, and how
    comparing on downsampled images (`LossConfig(pyramid=True)`) widens the basin.
    """),
    md(r"""
    ## Why SSIM: lighting changes

    Real cameras change exposure between frames. Make the *source* 20 % brighter or darker (a
    global gain on the [0, 1] image) and evaluate each term with the GT warp. The ideal loss
    would stay at its GT value:
    """),
    code(r"""
    def gain_terms(g, colours):
        to = normalize if colours == "normalised" else (lambda x: x)
        t, s_ = to(st.img[tgt:tgt + 1]), to((st.img[src:src + 1] * g).clamp(0, 1))
        w = sm.inverse_warp(s_, depth_tgt, T_src_tgt, K)
        return {"L1": float(sm.masked_mean((t - w.img).abs().clamp(0, 1), w.valid)),
                "SSIM": float(sm.masked_mean(sm.ssim_loss_map(t, w.img), w.valid)),
                "NCC": float(sm.masked_mean(sm.ncc_loss_map(t, w.img), w.valid))}

    for colours in ("[0,1]", "normalised"):
        print(f"colours {colours}:")
        for g in (0.7, 0.85, 1.0, 1.15, 1.3):
            print(f"  gain {g:4.2f}: " + "  ".join(f"{k} {v:.4f}" for k, v in gain_terms(g, colours).items()))
    """),
    md(r"""
    On [0, 1] colours, L1 grows twenty-fold with a 30 % gain — a brightness change looks exactly
    like a wrong depth to it — while SSIM barely moves and NCC hardly at all (it normalises each
    patch, so gain and offset cancel; what remains comes from pixels clipped at 1). That is the paper's argument for SSIM: 85 % SSIM for the
    robustness, 15 % L1 for its sharp per-pixel gradient.

    But look at the **normalised** colours, which is what the release feeds the loss: there SSIM
    suffers almost as much as L1. Its luminance factor $(2\mu_x\mu_y + C_1)/(\mu_x^2+\mu_y^2+C_1)$
    compares patch means, and normalisation moves a mid-grey (0.45) to 0: a ratio of two means
    near 0 is unstable, and with $C_1 = 10^{-4}$ nothing damps it. A consequence of combining two
    individually sensible choices — worth knowing before you blame your lighting.
    """),
    md(r"""
    ### Try it: the SSIM weight and the depth scale

    Move the SSIM weight $1-\lambda$ between pure L1 (0) and pure SSIM (1), and the depth scale.
    Watch where the error concentrates, and how the value at a wrong depth compares with the value
    at the truth (the *contrast* the optimiser sees).
    """),
    code(r"""
    from scdepth_mini.viz.widgets import Explorer   # controls -> compute -> figure + label, redrawn on change

    gt_maps = {}
    def photo_view(ssim_weight, depth_scale):   # -> (error map on valid pixels, loss, loss at the GT depth)
        w = sm.inverse_warp(img_src, depth_tgt * depth_scale, T_src_tgt, K)
        m = sm.photometric_map(img_tgt, w.img, ssim_weight=ssim_weight)
        if ssim_weight not in gt_maps:
            gt_maps[ssim_weight] = float(sm.masked_mean(sm.photometric_map(img_tgt, warp.img, ssim_weight=ssim_weight), warp.valid))
        return m * w.valid, float(sm.masked_mean(m, w.valid)), gt_maps[ssim_weight]

    photo_app = Explorer(
        "", dict(ssim_weight=widgets.FloatSlider(0.85, min=0.0, max=1.0, step=0.05, description="SSIM weight", continuous_update=False),
                 depth_scale=widgets.FloatSlider(1.0, min=0.5, max=2.0, step=0.05, description="depth ×", continuous_update=False)),
        photo_view,
        lambda r, _v: image_grid([("photometric map", r[0], "error", {"vmax": 0.5})], ncols=1, panel_size=(8.0, 2.4), dpi=80),
        lambda r, _v: f"photometric loss <b>{r[1]:.4f}</b> (at the GT depth {r[2]:.4f}: ratio {r[1] / r[2]:.1f}×)")
    display(photo_app)
    photo_app.controls["depth_scale"].value = 1.3      # a depth 30% too far: what a drag does (the callback recomputes)
    print(photo_app.label.value)
    """),
    md(r"""
    ## Edge-aware smoothness

    In flat regions (the sky, an untextured wall) every depth explains the image equally well: the
    photometric loss is blind there. A smoothness prior fills the gap by penalising depth
    gradients — except across image edges, where depth discontinuities are expected. The paper
    (Eq. 4) writes

    $$L_S = \sum_p \big(e^{-\nabla I_a(p)} \cdot \nabla D_a(p)\big)^2 .$$

    The released code (and `sm.smoothness_loss`) uses the first-order L1 form on depth divided by
    its mean, so the term does not care about the overall scale of the depth:
    """),
    code(r"""
    print(inspect.getsource(sm.smoothness_loss))
    """),
    code(r"""
    img_n = img_tgt
    gen = torch.Generator().manual_seed(0)
    cases = {
        "GT depth": depth_tgt,
        "GT depth × 3 (scale-free)": depth_tgt * 3,
        "GT depth + 5% noise": depth_tgt * (1 + 0.05 * torch.randn(depth_tgt.shape, generator=gen)),
        "constant depth": torch.full_like(depth_tgt, 10.0),
    }
    for name, d in cases.items():
        print(f"{name:<28} L_S = {float(sm.smoothness_loss(d, img_n)):.4f}")
    weight_x = torch.exp(-(img_n[..., :, :-1] - img_n[..., :, 1:]).abs().mean(1, keepdim=True))  # the x edge weight
    display(image_grid([
        ("target", st.img[tgt], "rgb"),
        ("edge weight exp(−|∂x I|): dark = image edge, smoothing relaxed", weight_x, "mask"),
    ], ncols=2, panel_size=(5.0, 1.9)))
    """),
    md(r"""
    GT depth is not zero-cost: real scenes have depth edges, and a constant depth scores best.
    That is why $\beta = 0.1$ is small: the prior breaks ties, it must not flatten the world.

    ### Try it: the three weights of Eq. 1

    `loss_weights_explorer` (from `scdepth_mini.viz.widgets`) evaluates the full snippet loss of
    Eq. 1 on a small corridor snippet with GT poses, target depth and *source* depths scaled by a
    slider (a slightly scale-inconsistent depth, chapter 04's topic), and shows each weighted
    term. Raise $\beta$ and the smoothness term, which is about the same for any depth, swamps the
    photometric and geometric differences the optimiser needs.
    """),
    code(r"""
    from scdepth_mini.viz import widgets as sw

    weights_app = sw.loss_weights_explorer()
    display(weights_app)
    weights_app.controls["w_smooth"].value = 1.0     # what a drag does
    r = weights_app.result
    print({k: round(v, 4) for k, v in r.contributions.items()}, "total", round(r.total, 4))
    """),
    md(r"""
    ## The masked-mean guard (official profile)

    Every term is a **masked mean**, $\sum(x\cdot m)/\sum m$ over the valid (and, in chapter 05,
    auto-masked) pixels. The release adds a guard: if the mask, expanded to the channels of $x$,
    sums to 10 000 or less, the mean is **exactly 0**. On KITTI-sized images that never triggers;
    on our small images it does — and silently: the loss is 0, so nothing trains. The photometric
    map has 3 channels, the depth inconsistency 1, so the geometry term switches off first:
    """),
    code(r"""
    sizes = [(32, 104), (48, 160), (64, 208), (128, 416)]
    print(f"{'size':>9} {'valid px':>9} | {'photo clean':>11} {'official':>8} | {'geom clean':>10} {'official':>8}")
    for h, w_ in sizes:
        s_ = sequence_tensors(render_sequence("corridor", 2, h, w_, seed=0))
        args = (normalize(s_.img[1:2]), normalize(s_.img[0:1]), s_.depth[1:2], s_.depth[0:1], s_.relative_pose(src=0, tgt=1), s_.K)
        c = sm.pair_terms(*args, sm.LossConfig())
        o = sm.pair_terms(*args, sm.LossConfig.official())
        print(f"{h:>4}x{w_:<4} {int(c.mask.sum()):>9} | {float(c.photo):>11.4f} {float(o.photo):>8.4f} | "
              f"{float(c.geometry):>10.4f} {float(o.geometry):>8.4f}")
    """),
    md(r"""
    > **Paper vs released code: the photometric loss.**
    > * **Weights**: the paper's $\lambda = 0.15$ weights the **L1** term and $1-\lambda = 0.85$
    >   the SSIM term; the library's `ssim_weight=0.85` is $1-\lambda$. The L1 difference is
    >   clamped to [0, 1] per channel before mixing (on normalised colours, where differences
    >   easily exceed 1).
    > * **SSIM window**: a 3×3 **average** pool (not a Gaussian) with **reflection** padding of 1,
    >   $C_1 = 0.01^2$, $C_2 = 0.03^2$, map = clamp$((1-\text{SSIM})/2, 0, 1)$ per channel. (The
    >   authors' Lightning rewrite uses a 7×7 window.)
    > * **Colours**: every term sees the normalised image $(x-0.45)/0.225$ (chapter 00) — which,
    >   as measured above, costs SSIM most of its robustness to brightness changes.
    > * **Masked-mean guard**: the release returns 0 unless the channel-expanded mask sums to more
    >   than 10 000 (`LossConfig.official()`, `min_count=10000`); the clean profile has no guard.
    > * **Smoothness**: the paper's squared term on $D$ is, in the code, a first-order L1 term on
    >   depth divided by its mean, summed over the target and both source frames.
    > * **Pairs**: the snippet loss is the **sum** (not the mean) of four directed pairs (chapter 08).
    """),
    md(r"""
    ## Summary

    * $L_P$ (Eq. 2) = $0.15\cdot$ clamped L1 + $0.85\cdot(1-\text{SSIM})/2$ over valid pixels; it is
      smallest at the true depth and flattens for far points.
    * SSIM (3×3, Eq. 3) tolerates lighting changes that L1 mistakes for wrong geometry; NCC
      ignores gain and offset entirely.
    * Edge-aware smoothness (Eq. 4; L1 on mean-normalised depth in the code) fills untextured
      regions and relaxes at image edges; keep its weight small.
    * The release's masked-mean guard zeroes the loss on images under ~10 000 valid values.

    **Exercises:** `exercises/ch03_*.ipynb` — write the SSIM loss map and the edge-aware
    smoothness and check them against `sm.ssim_loss_map` and `sm.smoothness_loss`.
    """),
]


CH = nbgen.Chapter("03", TARGET, CELLS)
render = CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
