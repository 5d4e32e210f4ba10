"""Generate book/01_pinhole_and_poses.ipynb (run: .venv/bin/python book/_build/make_ch01.py)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402
from nbgen import code, md  # noqa: E402

TARGET = "01_pinhole_and_poses.ipynb"

CELLS = [
    md(r"""
    # 01 · The pinhole camera and pose vectors

    **What we build:** the two maps between pixels and 3-D points — `unproject` (pixel + depth →
    point) and `project` (point → pixel) — and the rigid motion between two cameras, written as a
    6-number pose vector the way PoseNet predicts it.

    **Why:** SC-Depth learns by reconstructing one frame from another (§3.1, Fig. 3 of the paper):
    take a target pixel, lift it to 3-D with the predicted depth $D_a$, move it with the predicted
    pose $P_{ab}$, and project it into the source camera. Chapters 02–04 all stand on these three
    operations, and a sign or direction error here silently ruins everything after it.
    """),
    code(r"""
    %matplotlib inline
    import inspect
    import os
    import tempfile
    from pathlib import Path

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
    H, W = (96, 120) if FAST else (192, 240)
    NUM_FRAMES = 8 if FAST else 40
    seq = render_sequence("room", NUM_FRAMES, H, W, seed=0)
    st = sequence_tensors(seq)
    print(f"FAST={FAST}: room scene, {NUM_FRAMES} frames of {H}x{W}")
    """),
    md(r"""
    ## The pinhole model

    A camera at the origin looks down $+z$ (x right, y down). A point $X = (X, Y, Z)$ lands on the
    pixel

    $$u = f_x \frac{X}{Z} + c_x, \qquad v = f_y \frac{Y}{Z} + c_y, \qquad
    \text{i.e.}\quad Z \begin{bmatrix}u\\v\\1\end{bmatrix} = K X, \quad
    K = \begin{bmatrix} f_x & 0 & c_x\\ 0 & f_y & c_y \\ 0 & 0 & 1\end{bmatrix}.$$

    Going back needs one more number per pixel, the **z-depth** $D(p) = Z$:

    $$X = D(p)\, K^{-1} \begin{bmatrix}u\\v\\1\end{bmatrix}.$$

    This is exactly where a depth network earns its keep: an image alone fixes the ray of every
    pixel, the depth says how far along the ray the surface is. Our $K$ (pixels) for the room:
    """),
    code(r"""
    print("K =\n", st.K.numpy().round(2))
    print(f"principal point at the image centre ((W-1)/2, (H-1)/2) = ({(W - 1) / 2}, {(H - 1) / 2})")
    print(f"horizontal field of view: {2 * np.degrees(np.arctan(W / 2 / float(st.K[0, 0]))):.1f} deg")
    """),
    md(r"""
    ### Unproject: every pixel becomes a point

    `unproject(depth, K)` returns a **point map** (B,3,H,W): for every pixel its X, Y and Z in the
    camera frame. X grows to the right, Y downwards, Z is the depth itself.
    """),
    code(r"""
    f = NUM_FRAMES // 2
    depth = st.depth[f:f + 1]                   # (1,1,H,W) metres
    pts = sm.unproject(depth, st.K)             # (1,3,H,W) camera-frame points
    signed = {"cmap": "coolwarm", "vmin": -3, "vmax": 3}
    image_grid([
        (f"frame {f}", st.img[f], "rgb"),
        ("X (m): right +", pts[0, 0], "error", signed),
        ("Y (m): down +", pts[0, 1], "error", signed),
        ("Z (m) = depth", depth[0], "depth"),
    ], ncols=4, panel_size=(3.2, 2.6))
    """),
    md(r"""
    ### Project: and back again

    `project(pts, K)` divides by $Z$ and applies $K$. Projecting the point map must give back the
    pixel grid, and its $z$ the depth. This round trip is the first test of the library's geometry
    (and of yours, in the exercises):
    """),
    code(r"""
    uv, z = sm.project(pts, st.K)
    grid = sm.pixel_grid(1, H, W)
    print("max |uv - pixel grid| =", float((uv - grid).abs().max()), "px")
    print("max |z - depth|       =", float((z - depth).abs().max()), "m")
    print(inspect.signature(sm.project))
    """),
    md(r"""
    The error is float32 rounding, about $10^{-5}$ px. `project` also clamps $z$ to at least
    $10^{-3}$ before dividing, the release's guard for points that end up behind the camera
    after a motion (they then land far outside the image instead of producing infinities).
    """),
    md(r"""
    ## Rigid motion and the pose vector

    A second camera sees the same points after a rotation $R$ and a translation $t$:
    $X_\text{src} = R\,X_\text{tgt} + t$, the 4×4 transform `T_src_tgt` (subscripts: *from* tgt
    *into* src). PoseNet predicts it as six numbers,

    $$\text{pose\_vec} = [t_x, t_y, t_z, r_x, r_y, r_z], \qquad R = R_x(r_x)\,R_y(r_y)\,R_z(r_z),$$

    three translations in metres and three **Euler angles** in radians, applied in the authors'
    order. `pose_vec_to_mat` builds the matrix; `mat_to_pose_vec` goes back.
    """),
    code(r"""
    pose_vec = torch.tensor([[0.10, -0.02, 0.30, 0.05, -0.20, 0.03]])
    T = sm.pose_vec_to_mat(pose_vec)                     # (1,4,4)
    print(T[0].numpy().round(4))
    print("back to the vector:", sm.mat_to_pose_vec(T)[0].numpy().round(4))
    R = T[0, :3, :3]
    print("R is a rotation: |R^T R - I| =", float((R.T @ R - torch.eye(3)).abs().max()), " det R =", float(torch.det(R)))
    print("inverse_pose(T) @ T = I:", torch.allclose(sm.inverse_pose(T) @ T, torch.eye(4), atol=1e-6))
    """),
    md(r"""
    ### Euler angles vs axis-angle

    The same three numbers can also be read as an **axis-angle** vector (direction = rotation
    axis, length = angle), `pose_vec_to_mat(v, rotation="axis_angle")`. For the small rotations
    between neighbouring video frames the two readings agree to first order; they part ways at
    second order. How far apart are they? We rotate about random axes by growing angles and
    measure the angle of $R_\text{euler}^\top R_\text{axis-angle}$:
    """),
    code(r"""
    gen = torch.Generator().manual_seed(0)
    axes = torch.nn.functional.normalize(torch.randn(200, 3, generator=gen), dim=1)
    angles = torch.logspace(-3, 0, 13)          # 0.001 .. 1 rad

    def rotation_angle(R):  # geodesic angle of R (B,3,3), radians
        return torch.arccos(((R.diagonal(dim1=1, dim2=2).sum(-1) - 1) / 2).clamp(-1, 1))

    gap = []
    for a in angles:
        v = axes * a
        Re, Ra = sm.euler_to_mat(v.double()), sm.axis_angle_to_mat(v.double())
        gap.append(float(rotation_angle(Re.transpose(1, 2) @ Ra).mean()))

    fig, ax = plt.subplots(figsize=(5, 3.4))
    ax.loglog(angles, np.degrees(gap), "o-", label="mean gap, Euler vs axis-angle")
    ax.loglog(angles, np.degrees(angles.numpy() ** 2 / 4), "--", label=r"$\theta^2/4$ (second order)")
    ax.axvspan(0.005, 0.1, color="0.9", label="frame-to-frame rotations")
    ax.set(xlabel="rotation angle θ (rad)", ylabel="gap (deg)", title="same 3 numbers, two readings")
    ax.legend(fontsize=8)
    plt.show()
    """),
    md(r"""
    At the few degrees per frame of our hand-held room camera the gap is a few hundredths of a
    degree: for training, either parameterisation works. It matters when you *compare* poses (a
    pose read with the wrong convention is wrong at second order, which accumulates along a
    trajectory) and when you chain many frames into a trajectory (chapter 10).

    > **Paper vs released code: the pose parameterisation.**
    > The paper says only that PoseNet outputs "6-DoF parameters" (§5.1). The release, inherited
    > from SfMLearner, reads them as $[t, r]$ with Euler angles $R = R_x R_y R_z$, scales the raw
    > network output by 0.01, and obtains the inverse pose for the backward pairs by a **second
    > forward pass** `PoseNet(img_src, img_tgt)` rather than by inverting the matrix. The library
    > uses the same convention (`rotation="euler"` is the default) so shipped weights and numbers
    > carry over.
    """),
    md(r"""
    ## Relative poses from a trajectory

    The renderer gives camera-to-world poses `T_w_c`. Moving target points into the source camera
    goes target → world → source, `T_src_tgt = inverse_pose(T_w_src) @ T_w_tgt`. Let us check the
    direction with geometry instead of trust: project the target frame's points into the source
    camera and compare the depth they arrive with against the source's own depth map there.
    """),
    code(r"""
    tgt, src = f, f - 1
    T_src_tgt = st.relative_pose(src=src, tgt=tgt)          # (1,4,4)
    pts_tgt = sm.unproject(st.depth[tgt:tgt + 1], st.K)
    uv_src, z_src = sm.project(pts_tgt, st.K, T_src_tgt)    # where target pixels land in the source

    def depth_mismatch(uv, z):  # median |z - depth_src at the nearest source pixel| over pixels that land inside
        u, v = uv[0, 0].round().long(), uv[0, 1].round().long()
        inside = (u >= 0) & (u < W) & (v >= 0) & (v < H)
        d_src = st.depth[src, 0][v[inside], u[inside]]
        return float((z[0, 0][inside] - d_src).abs().median()), float(inside.float().mean())

    for name, T in (("T_src_tgt (right)", T_src_tgt), ("T_tgt_src (wrong way round)", sm.inverse_pose(T_src_tgt))):
        err, frac = depth_mismatch(*sm.project(pts_tgt, st.K, T))
        print(f"{name:<28} median depth mismatch {100 * err:6.2f} cm   lands inside: {100 * frac:.0f}%")
    print("pose vector of T_src_tgt:", sm.mat_to_pose_vec(T_src_tgt)[0].numpy().round(4))
    """),
    md(r"""
    With the right direction the projected points meet the source's surface to within a rounding
    of the nearest pixel; the inverse pose misses by centimetres. (The rotation of this hand-held
    camera, a degree or two per frame, dominates its 3 cm of translation: look at the pose vector.)
    """),
    md(r"""
    ### Try it: fly a virtual camera

    The sliders set a pose vector $[t_x,t_y,t_z,r_x,r_y,r_z]$ of a new camera relative to the
    target camera. We project every point of the target's point cloud into it and paint it with
    its colour (far points first). Things to try:

    * $t_x > 0$: the camera moves right, so the scene slides **left** — near things faster than
      far ones (parallax: this is what makes depth learnable).
    * $r_y$: pure rotation — everything slides together, no parallax, so a rotation alone says
      nothing about depth. $r_z$ rolls the image about its centre.
    * $t_z > 0$: walking in; the image expands from the centre.
    * Tick *axis-angle* with two angles set: the picture barely changes for small angles.
    """),
    code(r"""
    stride = 1 if FAST else 2
    cloud = pts_tgt[..., ::stride, ::stride]                                   # (1,3,h,w)
    colours = st.img[tgt][:, ::stride, ::stride].reshape(3, -1).T.numpy()      # (N,3)
    K_view = st.K

    from matplotlib.figure import Figure
    from scdepth_mini.viz.widgets import Explorer   # controls -> compute -> a figure in an ipywidgets.Image

    def novel_view(tx, ty, tz, rx, ry, rz, axis_angle):   # -> (pose vec, u, v, indices of points in front)
        vec = torch.tensor([[tx, ty, tz, np.radians(rx), np.radians(ry), np.radians(rz)]], dtype=torch.float32)
        T = sm.pose_vec_to_mat(vec, rotation="axis_angle" if axis_angle else "euler")
        uv, z = sm.project(cloud, K_view, T)
        u, v, z = uv[0, 0].flatten().numpy(), uv[0, 1].flatten().numpy(), z.flatten().numpy()
        order = np.argsort(-z)                          # painter's algorithm: far first
        return vec, u, v, order[z[order] > 0.05]

    def draw_view(r, _values):
        vec, u, v, keep = r
        fig = Figure(figsize=(5, 4), dpi=80)
        ax = fig.subplots()
        ax.scatter(u[keep], v[keep], c=colours[keep], s=4 * stride ** 2, marker="s", linewidths=0)
        ax.set(xlim=(0, W - 1), ylim=(H - 1, 0), aspect="equal", xticks=[], yticks=[])
        return fig

    def describe_view(r, _values):
        return f"pose vector <code>{r[0][0].numpy().round(3)}</code>: {len(r[3])} of {len(r[1])} points in front"

    slider = lambda lo, hi, step, desc: widgets.FloatSlider(0.0, min=lo, max=hi, step=step, description=desc,
                                                             continuous_update=False)
    controls = dict(tx=slider(-0.5, 0.5, 0.02, "tx (m)"), ty=slider(-0.5, 0.5, 0.02, "ty (m)"),
                    tz=slider(-0.5, 1.0, 0.02, "tz (m)"), rx=slider(-20, 20, 0.5, "rx (deg)"),
                    ry=slider(-20, 20, 0.5, "ry (deg)"), rz=slider(-30, 30, 0.5, "rz (deg)"),
                    axis_angle=widgets.Checkbox(False, description="axis-angle"))
    view = Explorer("Move the camera: the target frame's points seen from a new pose", controls,
                    novel_view, draw_view, describe_view)
    display(view)
    view.controls["tx"].value = 0.3      # tx = 30 cm: what a drag does (the callback redraws)
    print(view.label.value)
    """),
    md(r"""
    Notice the holes that open behind near objects when you move sideways: those surfaces were
    never seen by the target camera. In the next chapter we go the other way round — *inverse*
    warping pulls a colour for every target pixel from the source, so there are no holes, only
    pixels whose projection falls outside the source (the valid mask) or onto something else
    (occlusions, which the self-discovered mask of chapter 05 down-weights).
    """),
    md(r"""
    ## In 3-D: cameras and the back-projected scene (rerun)

    The rerun viewer shows the whole video at once: the camera (its pinhole frustum and image)
    moving along the GT trajectory, and each frame's depth back-projected into a coloured point
    cloud in the world frame — `T_w_c @ unproject(depth, K)`. Scrub the *frame* timeline: the
    clouds of different frames land on the same walls because depth and poses are consistent.
    That is the property SC-Depth wants from its *predicted* depth (chapter 04), and what dense
    fusion (chapter 12) needs. The recording is also saved as an `.rrd` file you can open with
    `rerun file.rrd`.
    """),
    code(r"""
    from scdepth_mini.viz import rerun_log

    rrd_path = Path(tempfile.mkdtemp()) / "ch01_room.rrd"
    rec = rerun_log.new_recording("scdepth-ch01", path=rrd_path)
    logged = rerun_log.log_sequence(rec, seq, every=1 if FAST else 2, points_stride=4)
    rec.flush()
    print(f"logged frames {logged[0]}..{logged[-1]} ({len(logged)} frames) to {rrd_path}, "
          f"{rrd_path.stat().st_size / 1e6:.1f} MB")
    rerun_log.notebook_viewer(rrd_path, width=960, height=540)
    """),
    md(r"""
    ## Summary

    * `unproject`: $X = D\,K^{-1}[u, v, 1]^\top$; `project`: divide by $Z$, apply $K$ (with a
      $10^{-3}$ clamp on $Z$). The round trip is exact to float rounding.
    * `T_src_tgt` maps target-camera points into the source camera; from camera-to-world poses it
      is `inverse_pose(T_w_src) @ T_w_tgt`. The wrong direction is a silent, plausible-looking bug:
      test it with geometry (depth agreement), as above.
    * Pose vectors are $[t, r]$ with Euler $R = R_x R_y R_z$ (the release's convention); for
      frame-to-frame rotations axis-angle differs only at second order.
    * Translation causes parallax (depth-dependent motion); rotation does not.

    **Exercises:** `exercises/ch01_*.ipynb` — write `unproject`/`project` and `euler_to_mat`
    yourself and check them with `check(...)`.
    """),
]


CH = nbgen.Chapter("01", TARGET, CELLS)
render = CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
