"""Image grids of RGB frames, depth maps, masks and error maps (matplotlib object API).

A panel is ``(title, array, kind)`` or ``(title, array, kind, options)``:

============  ===================  =====================================================
kind          array                shown as
============  ===================  =====================================================
``"rgb"``     (3,H,W) or (H,W,3)   the colours; floats are clipped to [0, 1], uint8 as is
``"depth"``   (H,W) or (1,H,W)     inverse depth in ``magma`` (near = bright); the colour
                                   bar is labelled in metres
``"mask"``    (H,W) or (1,H,W)     ``gray`` with vmin 0, vmax 1 (white = kept)
``"error"``   (H,W) or (C,H,W)     channel mean in ``viridis``, vmin 0, vmax = 99th
                                   percentile unless given; with a colour bar
============  ===================  =====================================================

``options`` may set ``vmin``/``vmax`` (for ``"depth"``: the nearest/farthest depth in
metres) and ``cmap``; a ``None`` panel leaves its slot empty. Nothing here picks a
backend: the figures are plain ``matplotlib.figure.Figure`` objects.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

KINDS = ("rgb", "depth", "mask", "error")
DEPTH_TICKS = (0.5, 0.75, 1, 1.5, 2, 2.5, 3, 4, 5, 7, 10, 15, 20, 30, 50, 80, 100)  # metres, on depth colour bars
CMAPS = {"depth": "magma", "mask": "gray", "error": "viridis"}
Panel = "tuple[str, Any, str] | tuple[str, Any, str, dict] | None"


def to_numpy_image(x) -> np.ndarray:
    """A tensor or array image as a numpy array ready for ``imshow``.

    Args: x of shape (3,H,W), (H,W,3), (1,H,W), (H,W,1) or (H,W); a leading batch
        dimension of size 1 is dropped too, e.g. (1,3,H,W). Torch tensors are detached
        and moved to the CPU.
    Returns: (H,W,3) for colour, (H,W) for one channel; uint8 stays uint8, everything
        else becomes float32. Channel-first wins when the first axis is 1 or 3.
    """
    if hasattr(x, "detach"):  # a torch tensor; viz does not need to import torch for this
        x = x.detach().cpu().numpy()
    a = np.asarray(x)
    if a.ndim == 4 and a.shape[0] == 1:
        a = a[0]
    if a.ndim == 3 and a.shape[0] in (1, 3):
        a = np.moveaxis(a, 0, -1)  # (C,H,W) -> (H,W,C)
    if a.ndim == 3 and a.shape[-1] == 1:
        a = a[..., 0]
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[-1] != 3):
        raise ValueError(f"x: expected an image of shape (3,H,W), (H,W,3), (1,H,W) or (H,W), "
                         f"got {tuple(np.shape(x))}")
    return a if a.dtype == np.uint8 else a.astype(np.float32)


def _single_channel(title: str, a: np.ndarray, kind: str) -> np.ndarray:
    if a.ndim == 3:
        if kind != "error":
            raise ValueError(f"panel {title!r}: expected a one-channel (H,W) map for kind "
                             f"{kind!r}, got shape {a.shape}")
        a = a.mean(-1)  # (H,W,C) -> (H,W): per-pixel channel mean
    return a.astype(np.float32)


def _depth_ticks(near: float, far: float) -> "list[float] | None":
    """Inverse-depth positions of the round depths in [near, far], at least 18% of the bar apart."""
    span, kept = 1.0 / near - 1.0 / far, []
    for d in DEPTH_TICKS:
        if near <= d <= far and (not kept or kept[-1] - 1.0 / d >= 0.18 * span):
            kept.append(1.0 / d)
    return kept or None


def _colorbar(fig: Figure, ax, im, **kwargs):
    """A thin colour bar beside ``ax`` exactly as tall as the image (an inset axes)."""
    cax = ax.inset_axes([1.02, 0.0, 0.025, 1.0])
    return fig.colorbar(im, cax=cax, **kwargs)


def _draw(fig: Figure, ax, title: str, array, kind: str, opts: dict) -> None:
    """Draw one panel on ``ax`` (and its colour bar, for every kind but rgb)."""
    a = to_numpy_image(array)
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    if kind == "rgb":
        if a.ndim == 2:
            a = np.repeat(a[..., None], 3, -1)
        ax.imshow(a if a.dtype == np.uint8 else np.clip(a, 0, 1), interpolation="nearest")
        return
    a = _single_channel(title, a, kind)
    cmap = opts.get("cmap", CMAPS[kind])
    finite = a[np.isfinite(a)]
    if kind == "depth":
        positive = finite[finite > 0]
        near = opts.get("vmin", float(positive.min()) if positive.size else 1.0)
        far = opts.get("vmax", float(positive.max()) if positive.size else 1.0)
        inv = np.where(a > 0, 1.0 / np.maximum(a, 1e-12), 0.0)  # (H,W) inverse depth
        im = ax.imshow(inv, cmap=cmap, vmin=1.0 / far, vmax=1.0 / near, interpolation="nearest")
        ticks = _depth_ticks(near, far)
        bar = _colorbar(fig, ax, im, ticks=ticks)
        bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{1 / v:.3g}" if v > 0 else "inf"))
        bar.set_label("depth (m)", fontsize=7)
    elif kind == "mask":
        im = ax.imshow(a, cmap=cmap, vmin=opts.get("vmin", 0.0), vmax=opts.get("vmax", 1.0),
                       interpolation="nearest")
        bar = _colorbar(fig, ax, im, ticks=[0, 0.5, 1])
    else:
        vmax = opts.get("vmax", float(np.percentile(finite, 99)) if finite.size else 1.0)
        vmin = opts.get("vmin", 0.0)
        im = ax.imshow(a, cmap=cmap, vmin=vmin, vmax=max(vmax, vmin + 1e-6), interpolation="nearest")
        bar = _colorbar(fig, ax, im)
    bar.ax.tick_params(labelsize=7)


def _check_panel(i: int, panel) -> tuple[str, Any, str, dict]:
    if not isinstance(panel, (tuple, list)) or len(panel) not in (3, 4):
        raise ValueError(f"panels[{i}]: expected (title, array, kind) or (title, array, kind, options), "
                         f"got {type(panel).__name__}")
    title, array, kind, *rest = panel
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS} (panels[{i}], {title!r}), got {kind!r}")
    return str(title), array, kind, dict(rest[0]) if rest else {}


def image_grid(panels: Sequence[Panel], ncols: int = 4, *, panel_size: tuple[float, float] = (4.0, 2.2),
               figsize: "tuple[float, float] | None" = None, dpi: float = 110,
               title: "str | None" = None) -> Figure:
    """A figure with one image panel per entry of ``panels``, row-major, ``ncols`` wide.

    Args:
        panels: ``(title, array, kind[, options])`` tuples (see the module docstring for
            the shapes each kind accepts) or ``None`` for an empty slot.
        ncols: panels per row; the number of rows is ``ceil(len(panels) / ncols)``.
        panel_size: inches per panel, used when ``figsize`` is None.
        figsize, dpi: the figure's size in inches and resolution.
        title: optional figure title.
    Returns: a ``matplotlib.figure.Figure`` (constrained layout) with one image axes per
        non-empty panel, plus a colour-bar axes for each depth, mask and error panel.
    Raises: ValueError naming ``kind`` for an unknown kind, ``ncols`` for ncols < 1.
    """
    if not isinstance(ncols, int) or ncols < 1:
        raise ValueError(f"ncols: expected an int >= 1, got {ncols!r}")
    checked = [None if p is None else _check_panel(i, p) for i, p in enumerate(panels)]
    if not checked:
        raise ValueError("panels: expected at least one panel, got none")
    ncols = min(ncols, len(checked))
    nrows = -(-len(checked) // ncols)
    if figsize is None:
        figsize = (ncols * panel_size[0], nrows * panel_size[1])
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    for i, panel in enumerate(checked):
        if panel is None:
            continue
        ax = fig.add_subplot(nrows, ncols, i + 1)
        _draw(fig, ax, panel[0], panel[1], panel[2], panel[3])
    if title:
        fig.suptitle(title, fontsize=12)
    return fig


def save_figure(fig: Figure, path, dpi: "float | None" = None) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix), creating missing folders.

    The image is ``figsize · dpi`` pixels (no tight bounding box, so the size is known).
    Returns the path as a ``Path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi if dpi is not None else fig.dpi)
    return path


def training_curves(history: Sequence[dict], validation: Sequence = (), *, smooth: int = 20,
                    figsize: tuple[float, float] = (12.0, 3.6), dpi: float = 110) -> Figure:
    """Loss terms per step (left, running mean over ``smooth`` steps) and validation metrics (right).

    history: one dict per step with "total", "photo", "geometry", "smooth" (train.py's format;
    its "pose_cycle", when there, is not drawn);
    validation: (step, {"abs_rel": .., "a1": ..}) pairs. Returns a Figure with 2 axes.
    """
    if not history:
        raise ValueError("history: expected at least one step, got none")
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    ax, av = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    steps = np.arange(1, len(history) + 1)
    k = max(1, min(smooth, len(history)))
    for name in ("total", "photo", "geometry", "smooth"):
        values = np.array([h[name] for h in history], dtype=float)
        ax.plot(steps[k - 1:], np.convolve(values, np.ones(k) / k, mode="valid"), label=name)
    ax.set(xlabel="step", ylabel="loss", title=f"training loss (running mean of {k})")
    ax.legend(fontsize=8)
    if validation:
        vs = [s for s, _ in validation]
        av.plot(vs, [m["abs_rel"] for _, m in validation], "o-", label="AbsRel")
        av.plot(vs, [m["a1"] for _, m in validation], "s-", label="δ1")
        av.legend(fontsize=8)
    av.set(xlabel="step", title="held-out depth (paper protocol, median scaling)")
    return fig


def error_map(err, title: str = "error", *, vmax: "float | None" = None, cmap: str = "viridis",
              figsize: tuple[float, float] = (5.0, 2.4), dpi: float = 110) -> Figure:
    """One error map (H,W) or (C,H,W) (channel mean) with a colour bar from 0 to ``vmax``
    (default: the 99th percentile). Returns a Figure with one image axes (the bar is its inset)."""
    opts = {"cmap": cmap} if vmax is None else {"cmap": cmap, "vmax": float(vmax)}
    return image_grid([(title, err, "error", opts)], ncols=1, figsize=figsize, dpi=dpi)


def _positions(name: str, T) -> np.ndarray:
    """Camera centres (N,3) of camera-to-world poses (N,4,4) or (N,3,4)."""
    a = np.asarray(T.detach().cpu() if hasattr(T, "detach") else T, dtype=float)
    if a.ndim != 3 or a.shape[1:] not in ((4, 4), (3, 4)):
        raise ValueError(f"{name}: expected camera-to-world poses (N,4,4) or (N,3,4), got {a.shape}")
    return a[:, :3, 3]


def trajectory_top_view(gt=None, est=None, *, upto: "int | None" = None, labels=("GT", "estimate"),
                        ax=None, figsize: tuple[float, float] = (4.5, 4.5), dpi: float = 110) -> Figure:
    """Top view (world x right, z up the page; the world's y points down) of T_w_c trajectories.

    gt, est: (N,4,4) or (N,3,4) camera-to-world poses (either may be None); ``upto``: draw
    frames 0..upto only, with a dot at the current camera. Returns the Figure (``ax``'s if
    given); one Line2D per trajectory, labelled ``labels``.
    """
    if gt is None and est is None:
        raise ValueError("gt: expected at least one of gt and est, got neither")
    fig = ax.figure if ax is not None else Figure(figsize=figsize, dpi=dpi, layout="constrained")
    ax = ax if ax is not None else fig.add_subplot(1, 1, 1)
    for name, T, label, style in (("gt", gt, labels[0], "k--"), ("est", est, labels[1], "C1-")):
        if T is None:
            continue
        p = _positions(name, T)[: None if upto is None else upto + 1]
        (line,) = ax.plot(p[:, 0], p[:, 2], style, lw=1.5, label=label)
        if upto is not None and len(p):
            ax.plot(p[-1:, 0], p[-1:, 2], "o", color=line.get_color(), ms=5)
    ax.set(xlabel="x (m)", ylabel="z (m)", title="trajectory, top view", aspect="equal")
    ax.legend(fontsize=8)
    return fig


def tracked_keypoints(frames: Sequence[dict], *, figsize: tuple[float, float] = (8.0, 2.6),
                      dpi: float = 110) -> Figure:
    """Tracked keypoints and inliers per frame, keyframes marked, lost frames shaded.

    frames: one dict per frame with "frame", "tracked", "inliers" and optionally "keyframe"
    (bool) and "state" ("LOST" frames are shaded), the SLAM run's frames.json rows.
    """
    if not frames:
        raise ValueError("frames: expected at least one frame, got none")
    missing = [k for k in ("frame", "tracked", "inliers") if k not in frames[0]]
    if missing:
        raise ValueError(f"frames: expected keys frame, tracked, inliers in each row, missing {missing}")
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    x = np.array([f["frame"] for f in frames])
    ax.plot(x, [f["tracked"] for f in frames], "C0-", label="tracked")
    ax.plot(x, [f["inliers"] for f in frames], "C2-", label="inliers")
    kf = [f["frame"] for f in frames if f.get("keyframe")]
    if kf:
        ax.vlines(kf, 0, 1, transform=ax.get_xaxis_transform(), colors="C3", lw=0.8, alpha=0.6, label="keyframe")
    for f in frames:
        if str(f.get("state", "")).upper() == "LOST":
            ax.axvspan(f["frame"] - 0.5, f["frame"] + 0.5, color="0.8", lw=0)
    ax.set(xlabel="frame", ylabel="keypoints", title="tracking")
    ax.legend(fontsize=8)
    return fig


def ablation_bars(results: dict, metrics: Sequence[str] = ("abs_rel", "a1"), *,
                  figsize: tuple[float, float] = (7.0, 3.0), dpi: float = 110) -> Figure:
    """Grouped bars, one group per metric (an axes each), one bar per variant.

    results: {variant name: {metric: value}} (e.g. {"full": {...}, "no L_G": {...}}).
    Returns a Figure with ``len(metrics)`` axes; bar heights are the values, labelled.
    """
    if not results:
        raise ValueError("results: expected at least one variant, got none")
    for name, row in results.items():
        absent = [m for m in metrics if m not in row]
        if absent:
            raise ValueError(f"results[{name!r}]: expected metrics {list(metrics)}, missing {absent}")
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    names = list(results)
    for i, m in enumerate(metrics):
        ax = fig.add_subplot(1, len(metrics), i + 1)
        bars = ax.bar(range(len(names)), [float(results[n][m]) for n in names], color=[f"C{j}" for j in range(len(names))])
        ax.bar_label(bars, fmt="%.3g", fontsize=7)
        ax.set_xticks(range(len(names)), names, rotation=20, fontsize=8)
        ax.set_title(m, fontsize=9)
    return fig
