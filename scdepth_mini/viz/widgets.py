"""Interactive ipywidgets apps of the book (layer 2): warp, masks, loss weights, SLAM scrubber.

Every app is an :class:`Explorer`, a ``VBox`` that keeps its children: ``controls`` (name →
slider), ``image`` (the figure as PNG), ``label`` (HTML text) and ``result`` (the last
computed value). Setting a control's ``.value`` in code recomputes everything at once (no
browser needed), which is how the tests and the chapters drive them:

    >>> app = warp_explorer()                      # doctest: +SKIP
    >>> app.controls["tz"].value = 0.0             # doctest: +SKIP
    >>> app.result.loss                            # doctest: +SKIP

The computations are the plain functions of :mod:`scdepth_mini.viz.views` (re-exported here).
"""
from __future__ import annotations

import io
from typing import Callable

import ipywidgets as W
import numpy as np
import torch
from matplotlib.figure import Figure

from scdepth_mini.geometry import inverse_pose, mat_to_pose_vec
from scdepth_mini.viz.plots import image_grid, trajectory_top_view
from scdepth_mini.viz.views import (LossView, MaskView, WarpView, mask_view, snippet_terms,  # noqa: F401
                                    warp_view, weigh_terms)

POSE_NAMES = ("tx", "ty", "tz", "rx", "ry", "rz")


def figure_png(fig: Figure) -> bytes:
    """The figure as PNG bytes (for an ``ipywidgets.Image``); a pyplot figure is closed, so
    the inline backend does not draw it a second time at the end of the cell."""
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


class Explorer(W.VBox):
    """A small app: ``compute(**values) -> result``, ``draw(result, values) -> Figure`` and
    ``describe(result, values) -> html`` run on every change of a control's value."""

    def __init__(self, title: str, controls: dict, compute: Callable, draw: Callable, describe: Callable):
        super().__init__()
        self.controls, self.compute, self.draw, self.describe = controls, compute, draw, describe
        self.image, self.label, self.result = W.Image(format="png"), W.HTML(), None
        head = [W.HTML(f"<b>{title}</b>")] if title else []
        self.children = head + [W.HBox(list(controls.values()), layout=W.Layout(flex_flow="row wrap")),
                                self.label, self.image]
        for w in controls.values():
            w.observe(lambda _change: self.update(), names="value")
        self.update()

    def values(self) -> dict:
        return {k: w.value for k, w in self.controls.items()}

    def update(self) -> None:
        values = self.values()
        self.result = self.compute(**values)
        self.label.value = self.describe(self.result, values)
        self.image.value = figure_png(self.draw(self.result, values))


def figure_app(draw: Callable[..., Figure], title: str = "", **controls) -> Explorer:
    """``ipywidgets.interactive`` without output capture: ``draw(**values) -> Figure`` is
    redrawn into an ``ipywidgets.Image`` whenever a control (keyword → widget) changes.

    Output capture (what ``interactive`` does) now and then leaves a notebook runner waiting
    for a reply that never comes (jupyter/nbclient#312); an Image widget does not.
    ``app.controls[name].value = v`` redraws in code; ``app.result`` is the last figure.
    """
    for name, w in controls.items():
        if not isinstance(w, W.ValueWidget):
            raise TypeError(f"{name}: expected an ipywidgets control (a ValueWidget), got {type(w).__name__}")
    return Explorer(title, controls, compute=draw, draw=lambda fig, _values: fig, describe=lambda _fig, _values: "")


def _slider(name: str, value: float, low: float, high: float, step: float, fmt: str = ".3f") -> W.FloatSlider:
    return W.FloatSlider(value=value, min=low, max=high, step=step, description=name, readout_format=fmt,
                         continuous_update=False, layout=W.Layout(width="300px"))


def _default_sequence(scene: str = "corridor", frames: int = 3, **kw):
    from scdepth_mini.data import render_sequence
    size = {"corridor": (64, 224), "room": (64, 80)}[scene]
    return render_sequence(scene, frames, *size, seed=0, **kw)


def gt_pose_vec(seq, tgt: int, src: int) -> np.ndarray:
    """The GT ``T_src_tgt = inverse(T_w_src) @ T_w_tgt`` of a Sequence as an Euler pose vector (6,)."""
    for name, i in (("tgt", tgt), ("src", src)):
        if not isinstance(i, (int, np.integer)) or not 0 <= i < len(seq):
            raise ValueError(f"{name}: expected a frame index in [0, {len(seq)}), got {i!r}")
    T = torch.from_numpy(np.asarray(seq.T_w_c, np.float64))
    return mat_to_pose_vec(inverse_pose(T[src:src + 1]) @ T[tgt:tgt + 1])[0].numpy()


def warp_explorer(seq=None, tgt: int = 1, src: int = 0, profile: str = "clean") -> Explorer:
    """Six pose sliders (T_src_tgt, initialised at the GT relative pose) and a depth scale →
    the warped source, its valid mask, the photometric error map and the loss value.
    seq: a rendered Sequence (default: 3 frames of the corridor at 64x224)."""
    seq = _default_sequence() if seq is None else seq
    gt = gt_pose_vec(seq, tgt, src)
    span_t, span_r = max(0.2, 2 * float(np.abs(gt[:3]).max())), max(0.05, 3 * float(np.abs(gt[3:]).max()))
    controls = {n: _slider(n, float(v), float(v) - s, float(v) + s, s / 200, ".3f" if i < 3 else ".4f")
                for i, (n, v, s) in enumerate(zip(POSE_NAMES, gt, [span_t] * 3 + [span_r] * 3))}
    controls["depth_scale"] = _slider("depth ×", 1.0, 0.5, 2.0, 0.01, ".2f")
    args = (seq.images[tgt], seq.images[src], seq.depths[tgt], seq.K)
    gt_loss = warp_view(*args, gt, 1.0, profile).loss

    def compute(depth_scale, **pose):
        return warp_view(*args, [pose[n] for n in POSE_NAMES], depth_scale, profile)

    def draw(r: WarpView, _values):
        return image_grid([("target", seq.images[tgt], "rgb"), ("warped source", r.warped, "rgb"),
                           ("valid", r.valid, "mask"), ("photometric error", r.error_map, "error", {"vmax": 1.0})],
                          ncols=2, dpi=80)

    def describe(r: WarpView, _values):
        return (f"photometric loss over valid pixels: <b>{r.loss:.4f}</b> (GT pose and depth: {gt_loss:.4f}); "
                f"valid {r.valid.mean():.0%}")
    return Explorer(f"warp frame {src} into frame {tgt}", controls, compute, draw, describe)


def mask_explorer(scene: str = "corridor", num_frames: int = 5, seed: int = 0) -> Explorer:
    """Camera speed, the objects' own speed (× the layout's; 0 = parked), a static span
    (frames 1..k do not move), moving objects and the pair → the auto-mask M_a and the
    self-discovered mask M_s with GT depth and pose."""
    from scdepth_mini.data import render_sequence
    from scdepth_mini.data.scenes import DEFAULT_SIZES, DEFAULT_SPEED
    h, w = {"corridor": (64, 224), "room": (64, 80)}.get(scene, DEFAULT_SIZES.get(scene, (64, 64)))
    v = DEFAULT_SPEED[scene]
    controls = {"speed": _slider("camera m/frame", v, v / 6, 3 * v, v / 30),
                "object_speed": _slider("object speed ×", 1.0, 0.0, 4.0, 0.25),
                "static_span": W.IntSlider(0, 0, num_frames - 1, description="static span", continuous_update=False),
                "num_moving": W.IntSlider(1, 0, 3, description="moving objects", continuous_update=False),
                "tgt": W.IntSlider(min(2, num_frames - 1), 1, num_frames - 1, description="target frame",
                                   continuous_update=False)}
    renders: dict = {}  # (speed, object_speed, static_span, num_moving) -> Sequence, for this app only

    def compute(speed, object_speed, static_span, num_moving, tgt):
        key = (speed, object_speed, static_span, num_moving)
        if key not in renders:
            spans = [(1, 1 + static_span)] if static_span else []
            renders[key] = render_sequence(scene, num_frames, h, w, seed, num_moving=num_moving,
                                           static_spans=spans, speed=speed, object_speed=object_speed)
        return renders[key], mask_view(renders[key], tgt)

    def draw(r, values):
        seq, m = r
        return image_grid([("target", seq.images[values["tgt"]], "rgb"), ("moving (GT)", m.moving, "mask"),
                           ("auto-mask M_a · valid", m.auto_mask * m.valid, "mask"), ("self-mask M_s", m.self_mask, "mask")],
                          ncols=2, dpi=80)

    def describe(r, values):
        m = r[1]
        note = " — <b>the camera did not move</b>: M_a drops the static world" if m.static else ""
        return (f"pair {values['tgt']} ← {values['tgt'] - 1}: M_a keeps {m.kept['auto_mask']:.0%}, "
                f"valid·M_a {m.kept['loss']:.0%}, mean M_s {m.kept['self_mask']:.3f}{note}")
    return Explorer(f"masks on the {scene} scene", controls, compute, draw, describe)


def loss_weights_explorer(seq=None, tgt: int = 1) -> Explorer:
    """w_smooth, w_geometry and a source-depth scale (a slightly wrong depth) → the terms of
    Eq. 1 and their weighted contributions on the snippet (tgt−1, tgt, tgt+1) of ``seq``."""
    seq = _default_sequence() if seq is None else seq
    controls = {"w_smooth": _slider("w_smooth β", 0.1, 0.0, 1.0, 0.01, ".2f"),
                "w_geometry": _slider("w_geometry γ", 0.5, 0.0, 2.0, 0.01, ".2f"),
                "depth_scale": _slider("src depth ×", 1.05, 0.8, 1.25, 0.01, ".2f")}
    terms: dict = {}  # depth_scale -> unweighted terms, for this app only

    def compute(w_smooth, w_geometry, depth_scale):
        if depth_scale not in terms:
            terms[depth_scale] = snippet_terms(seq, tgt, depth_scale)
        return weigh_terms(terms[depth_scale], 1.0, w_smooth, w_geometry)

    def draw(r: LossView, _values):
        fig = Figure(figsize=(5, 2.4), dpi=80, layout="constrained")
        ax = fig.add_subplot(1, 1, 1)
        bars = ax.barh(list(r.contributions), list(r.contributions.values()), color=["C0", "C1", "C2"])
        ax.bar_label(bars, fmt="%.4f", fontsize=8)
        ax.set(xlabel="weight × term", title=f"total {r.total:.4f}")
        return fig

    def describe(r: LossView, _values):
        rows = "".join(f"<tr><td>{k}</td><td>{r.terms[k]:.4f}</td><td>× {r.weights[k]:.2f}</td>"
                       f"<td>= {r.contributions[k]:.4f}</td></tr>" for k in r.terms)
        return f"<table>{rows}<tr><td><b>total</b></td><td></td><td></td><td><b>{r.total:.4f}</b></td></tr></table>"
    return Explorer("the weights of Eq. 1", controls, compute, draw, describe)


def slam_frame_text(frames_stats, i: int) -> str:
    """One line about frame i of a SLAM run: state, tracked keypoints, inliers, keyframe."""
    if not frames_stats:
        return f"frame {i}"
    f = frames_stats[i]
    kf = ", keyframe" if f.get("keyframe") else ""
    return (f"frame {f.get('frame', i)}: {f.get('state', '?')}, {f.get('tracked', '?')} tracked, "
            f"{f.get('inliers', '?')} inliers{kf}")


def slam_frame_figure(images, frames_stats, T_w_c_est, T_w_c_gt, i: int) -> Figure:
    """Frame i's image titled with :func:`slam_frame_text` and the top view up to frame i."""
    fig = Figure(figsize=(9, 3.2), dpi=80, layout="constrained")
    ax_img, ax_top = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    ax_img.imshow(np.asarray(images[i]))
    ax_img.set_title(slam_frame_text(frames_stats, i), fontsize=9)
    ax_img.set_axis_off()
    trajectory_top_view(T_w_c_gt, T_w_c_est, upto=i, ax=ax_top)
    return fig


def slam_scrubber(images, frames_stats, T_w_c_est, T_w_c_gt=None) -> Explorer:
    """A frame slider over a SLAM run → the image with its tracking statistics and the top
    view of the trajectories up to that frame. images (N,H,W,3) uint8; frames_stats: N dicts
    (frames.json rows) or None; T_w_c_est, T_w_c_gt: (N,4,4) camera-to-world."""
    n = len(images)
    for name, x in (("frames_stats", frames_stats), ("T_w_c_est", T_w_c_est), ("T_w_c_gt", T_w_c_gt)):
        if x is not None and len(x) != n:
            raise ValueError(f"{name}: expected one entry per image ({n}), got {len(x)}")
    if n == 0:
        raise ValueError("images: expected at least one image, got none")
    controls = {"frame": W.IntSlider(0, 0, n - 1, description="frame", continuous_update=False)}
    return Explorer("SLAM run", controls, lambda frame: frame,
                    lambda i, _v: slam_frame_figure(images, frames_stats, T_w_c_est, T_w_c_gt, i),
                    lambda i, _v: slam_frame_text(frames_stats, i))
