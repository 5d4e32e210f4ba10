"""Generate book/02_inverse_warping.ipynb (run: .venv/bin/python book/_build/make_ch02.py)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402
from nbgen import code, md  # noqa: E402

TARGET = "02_inverse_warping.ipynb"

CELLS = [
    md(r"""
    # 02 · Differentiable inverse warping

    **What we build:** `inverse_warp` — given the source image $I_b$, the target depth $D_a$ and
    the pose $P_{ab}$, synthesise the target view $I'_a$ by pulling, for every target pixel, the
    colour the source camera saw at the same 3-D point.

    **Why:** this is the engine of unsupervised depth learning (§3.1–3.2 of the paper, after
    Jaderberg et al.'s spatial transformer). If depth and pose are right, $I'_a$ matches the real
    $I_a$; the mismatch (chapter 03) is the training signal, and because every step — unproject,
    transform, project, bilinear sampling — is differentiable, that signal flows back into both
    networks. The same sampling also carries the source *depth* across for the geometry
    consistency loss (Fig. 3, chapter 04).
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
    from scdepth_mini.data import render_sequence, sequence_tensors
    from scdepth_mini.viz import image_grid

    FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")
    torch.set_num_threads(2)
    H, W = (128, 416) if FAST else (256, 832)
    seq = render_sequence("corridor", 3, H, W, seed=0)
    st = sequence_tensors(seq)
    tgt, src = 1, 0
    img_tgt, img_src = st.img[tgt:tgt + 1], st.img[src:src + 1]          # (1,3,H,W) in [0,1]
    depth_tgt, depth_src = st.depth[tgt:tgt + 1], st.depth[src:src + 1]  # (1,1,H,W) metres
    T_src_tgt = st.relative_pose(src=src, tgt=tgt)                      # (1,4,4) GT
    K = st.K
    print(f"FAST={FAST}: corridor {H}x{W}, target frame {tgt}, source frame {src}")
    """),
    md(r"""
    ## The equation

    For a target pixel $p = (u, v)$, its projection into the source camera is (homogeneous
    coordinates, $\sim$ = equal up to the scale $z$):

    $$p_{b} \sim K \left( R\; D_a(p)\, K^{-1} \begin{bmatrix}u\\ v\\ 1\end{bmatrix} + t \right),
    \qquad T_{ba} = \begin{bmatrix} R & t \\ 0 & 1 \end{bmatrix} = \texttt{T\_src\_tgt},$$

    and the synthesised target is the source **sampled** there, $I'_a(p) = I_b\langle p_b\rangle$,
    with bilinear interpolation because $p_b$ falls between pixel centres. Note the direction:
    we *pull* from the source into the target grid (inverse warping), so every target pixel gets
    exactly one colour — no holes, unlike the forward splatting of chapter 01.
    """),
    code(r"""
    result = sm.inverse_warp(img_src, depth_tgt, T_src_tgt, K, depth_src=depth_src)
    for name in ("img", "valid", "depth_computed", "depth_sampled", "uv_src"):
        print(f"{name:>15}: {tuple(getattr(result, name).shape)}")
    print(inspect.signature(sm.inverse_warp))
    """),
    md(r"""
    `WarpResult` holds the warped image $I'_a$, the **valid mask** (1 where $p_b$ lands inside the
    source image — the paper's set $\mathcal{V}$ of Eq. 2), the depth of the target points *in the
    source camera* ($D_b^a$) and the source depth sampled there ($D'_b$) for chapter 04, and the
    source coordinates themselves.
    """),
    code(r"""
    def l1(a, b, mask):  # per-pixel channel-mean |a - b|, zeroed outside the mask
        return (a - b).abs().mean(1, keepdim=True) * mask

    wrong = sm.inverse_warp(img_src, depth_tgt, sm.inverse_pose(T_src_tgt), K)   # pose the wrong way round
    zero = sm.inverse_warp(img_src, depth_tgt, torch.eye(4)[None], K)              # "the camera did not move"
    flow = (result.uv_src - sm.pixel_grid(1, H, W)).norm(dim=1, keepdim=True)     # how far each pixel moved
    err_opts = {"vmax": 0.15}
    image_grid([
        ("target $I_a$", img_tgt, "rgb"), ("source $I_b$ (one frame earlier)", img_src, "rgb"),
        ("warped $I'_a$ (GT depth + pose)", result.img, "rgb"), (f"valid: {100 * float(result.valid.mean()):.1f}%", result.valid, "mask"),
        ("|I_a − I'_a|, GT pose", l1(img_tgt, result.img, result.valid), "error", err_opts),
        ("|I_a − I'_a|, inverse pose (wrong)", l1(img_tgt, wrong.img, wrong.valid), "error", err_opts),
        ("|I_a − I_b| (zero pose)", l1(img_tgt, zero.img, zero.valid), "error", err_opts),
        ("pixel displacement |p_b − p| (px)", flow, "error"),
    ], ncols=4, panel_size=(4.2, 1.7))
    """),
    md(r"""
    Read the figure:

    * With the truth, the error is near zero on the static scene. What is left: the **moving
      car** (it moved between the frames; no camera motion explains that), thin **occlusion**
      edges (surfaces the source did not see), and 8-bit rounding.
    * With the pose the wrong way round, the error is everywhere and the valid mask shrinks:
      the direction of `T_src_tgt` is not a detail.
    * The displacement map shows the parallax of chapter 01: near pixels (the road at the
      bottom, the walls) move several pixels per frame, far ones almost nothing. Far, textured
      regions therefore say little about depth — one reason the smoothness prior exists.
    """),
    code(r"""
    def mean_error(w):
        return float(l1(img_tgt, w.img, w.valid).sum() / w.valid.sum())
    for name, w in (("GT pose", result), ("inverse pose", wrong), ("zero pose", zero)):
        print(f"{name:<13} mean |I_a - I'_a| over valid pixels = {mean_error(w):.4f}   valid {100 * float(w.valid.mean()):5.1f}%")
    """),
    md(r"""
    ## Differentiable: gradients reach the depth

    Bilinear sampling is piecewise linear in the sampling position, so the error has a gradient
    with respect to every depth value (and every pose parameter). Let us perturb the depth by
    10 % and look at the gradient of the mean photometric error: it is large where the image has
    texture across the direction of motion, and zero where the image is flat.
    """),
    code(r"""
    depth_var = (depth_tgt * 1.1).requires_grad_()
    w = sm.inverse_warp(img_src, depth_var, T_src_tgt, K)
    loss = (l1(img_tgt, w.img, w.valid)).sum() / w.valid.sum()
    loss.backward()
    grad = depth_var.grad
    g = float(grad.abs().max()) / 4
    display(image_grid([
        ("target", img_tgt, "rgb"),
        ("∂ loss / ∂ depth (depth 10% too far; red: make it nearer)", grad, "error", {"cmap": "coolwarm", "vmin": -g, "vmax": g}),
    ], ncols=2, panel_size=(5.5, 2.0)))
    moved = grad != 0
    print(f"loss {float(loss.detach()):.4f}; {100 * float(moved.float().mean()):.0f}% of pixels get a gradient, "
          f"{100 * float((grad[moved] > 0).float().mean()):.0f}% of those ask for a nearer depth")
    """),
    md(r"""
    ## Try it: the warp explorer

    Six pose sliders for `T_src_tgt` (metres, radians; they start at the GT pose) and a depth
    scale (`scdepth_mini.viz.widgets.warp_explorer`). The panels update the warped source and
    its error map. Things to try: start from the GT pose and nudge $t_z$ — the error appears
    first at near, textured pixels; scale the depth by 0.5 or 2 — the error grows, but with the
    translation scaled by the same factor it would vanish again (the scale ambiguity of
    chapter 04); set all six to zero and you get $|I_a - I_b|$, the "camera did not move"
    error that chapter 05's auto-mask compares against.
    """),
    code(r"""
    from scdepth_mini.viz import widgets as sw

    explorer = sw.warp_explorer(seq, tgt=tgt, src=src)      # sliders start at the GT pose
    display(explorer)
    gt_tz = explorer.controls["tz"].value
    print(f"GT pose: loss {explorer.result.loss:.4f}")
    explorer.controls["tz"].value = gt_tz + 0.2               # what a drag does: recompute and redraw
    print(f"t_z {gt_tz:.3f} -> {gt_tz + 0.2:.3f} m: loss {explorer.result.loss:.4f}")
    """),
    md(r"""
    ## The `align_corners` story: official vs clean

    `grid_sample` takes coordinates normalised to $[-1, 1]$. There are two conventions for what
    $-1$ and $+1$ mean:

    * `align_corners=True`: the **centres** of the first and last pixels, $x_n = 2u/(W-1) - 1$;
    * `align_corners=False`: the **outer edges** of the first and last pixels, $x_n = (2u+1)/W - 1$.

    The authors' release normalises with the first formula but samples with
    `align_corners=False`. The pixel it actually reads is then $u_\text{read} = \frac{(x_n+1)W-1}{2}
    = u\frac{W}{W-1} - \frac12$: a stretch about the centre, so even a **zero pose does not return
    the image** — interior pixels are resampled up to half a pixel off, and the border rows and
    columns are blended with the zero padding. The library's `official` profile keeps that pairing
    (to reproduce the release's numbers); `clean` (the default) pairs the formula with
    `align_corners=True`, so a zero pose is exactly the identity. A tiny example, an image whose
    rows are $0, 1, \dots, 5$:
    """),
    code(r"""
    tiny = torch.arange(6.0).repeat(3, 1)[None, None]        # (1,1,3,6): each row is 0..5
    ones, eye = torch.ones(1, 1, 3, 6), torch.eye(4)[None]
    for profile in ("clean", "official"):
        out = sm.inverse_warp(tiny, ones, eye, torch.eye(3), profile=profile).img[0, 0]
        print(f"{profile:>8}, zero pose:")
        print(np.array2string(out.numpy(), precision=2, suppress_small=True))
    u = np.arange(6)
    print("official reads columns u*W/(W-1) - 1/2 =", (u * 6 / 5 - 0.5).round(2))
    """),
    md(r"""
    The middle row of the official result is $[0, 0.7, 1.9, 3.1, 4.3, 2.5]$: column 1 is read at
    $0.7$, column 5 at $5.5$ — half inside, half padding, hence $2.5$. The top and bottom rows are
    read half a pixel outside vertically, so they are additionally halved:
    $[0, .35, .95, 1.55, 2.15, 1.25]$. On a real image this is a slight zoom plus darkened borders:
    """),
    code(r"""
    zero_off = sm.inverse_warp(img_tgt, depth_tgt, eye, K, profile="official")
    zero_clean = sm.inverse_warp(img_tgt, depth_tgt, eye, K, profile="clean")
    e_off, e_clean = l1(img_tgt, zero_off.img, zero_off.valid), l1(img_tgt, zero_clean.img, zero_clean.valid)
    display(image_grid([
        (f"official, zero pose: |I − warp(I)|, mean {float(e_off.mean()):.4f}", e_off, "error", {"vmax": 0.1}),
        (f"clean, zero pose: |I − warp(I)|, max {float(e_clean.max()):.1e}", e_clean, "error", {"vmax": 0.1}),
    ], ncols=2, panel_size=(5.5, 2.0)))
    gt_off = sm.inverse_warp(img_src, depth_tgt, T_src_tgt, K, profile="official")
    print(f"GT pose, mean error: clean {mean_error(result):.4f}   official {mean_error(gt_off):.4f}")
    """),
    md(r"""
    The official profile adds a small, texture-dependent error even with perfect depth and pose,
    largest at the image border (where the sample mixes with the zero padding). Networks trained
    with it still work — the error is nearly the same for every depth, so it barely moves the
    minimum — but it is a floor under the photometric loss, and it breaks the clean test "a zero
    pose is the identity" that the library's geometry tests rely on.

    > **Paper vs released code: inverse warping.**
    > * **align_corners**: the release normalises with $2u/(W-1)-1$ (the `align_corners=True`
    >   convention) and calls `grid_sample(..., align_corners=False)`. Profile `official`
    >   reproduces this; `clean` (default) uses `align_corners=True` — zero pose = identity.
    > * **Out-of-range samples**: with zero padding, the release moves every normalised coordinate
    >   with $|x_n| > 1$ to 2, so such samples read pure zeros rather than a blend with the border;
    >   the valid mask is $\max(|x_n|, |y_n|) \le 1$. Both profiles do the same.
    > * **Points behind the camera**: the projected $z$ is clamped to $\ge 10^{-3}$ (both profiles).
    > * The authors' later Lightning rewrite drops the clamp and the forcing, and guesses validity
    >   from non-zero pixel values instead of geometry — a truly black pixel then counts as
    >   invalid. The paper itself only says "valid points that are successfully projected".
    """),
    md(r"""
    ## Summary

    * Inverse warping pulls a source colour into every target pixel: unproject with $D_a$,
      transform with `T_src_tgt`, project with $K$, sample bilinearly.
    * With GT depth and pose the warp explains every static, visible pixel; moving objects and
      occlusions remain — chapter 05's masks exist for them.
    * The valid mask is the paper's $\mathcal{V}$; the pose direction matters; gradients reach
      depth and pose through the sampling.
    * `profile="official"` reproduces the release's `align_corners` mismatch (a zero pose is *not*
      the identity); `clean` fixes it.

    **Exercises:** `exercises/ch02_*.ipynb` — implement the inverse warp from `unproject`,
    `project` and `grid_sample` and check it against `sm.inverse_warp`.
    """),
]


CH = nbgen.Chapter("02", TARGET, CELLS)
render = CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
