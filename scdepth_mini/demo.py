"""The foundation demo: every loss term and mask of SC-Depth on a synthetic snippet (layer 3).

With ground-truth depth and pose the warp is exact wherever the world is static and
visible in both views, so the photometric error there is ~0 (only 8-bit rounding and
bilinear resampling remain); the moving car breaks the static-world assumption and shows
up in D_diff, i.e. in 1 − M_s. Two perturbations show what the loss reacts to: a source
depth scaled by 1.05 (the scale-inconsistency L_G penalises) and a zero pose (a wrong
camera motion the photometric term penalises).

    >>> result = run_foundation_demo("outputs")        # doctest: +SKIP
    >>> print(format_table(result.metrics))            # doctest: +SKIP
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from scdepth_mini.data import denormalize, normalize, render_sequence, sequence_tensors
from scdepth_mini.objective import LossConfig, LossTerms, snippet_loss
from scdepth_mini.viz import image_grid, save_figure

NUM_FRAMES = 5           # rendered frames; the snippet is the middle three
DEPTH_SCALE = 1.05       # the perturbation of source 0's depth
FIGURE_NAME, METRICS_NAME = "demo_foundation.png", "demo_metrics.json"


@dataclass(frozen=True)
class DemoResult:
    """Where the demo wrote its figure and metrics, and the metrics themselves."""
    figure_path: Path
    metrics_path: Path
    metrics: dict


@dataclass(frozen=True)
class Snippet:
    """Target frame t and sources (t−1, t+1) as (1,·,H,W) float32 tensors.

    img: [0,1] images (1,3,H,W); depth (1,1,H,W) metres; moving (1,1,H,W) 0/1 GT masks;
    T_src_tgt / T_tgt_src: per source, (1,4,4) from the GT camera-to-world poses.
    """
    img_tgt: torch.Tensor
    imgs_src: list
    depth_tgt: torch.Tensor
    depths_src: list
    moving_tgt: torch.Tensor
    moving_src: list
    T_src_tgt: list
    T_tgt_src: list
    K: torch.Tensor
    frames: tuple


def build_snippet(scene: str, height: int, width: int, seed: int, num_moving: int) -> Snippet:
    """Render ``NUM_FRAMES`` frames and cut the middle three into a target and two sources."""
    seq = render_sequence(scene, NUM_FRAMES, height, width, seed, num_moving=num_moving)
    mid = NUM_FRAMES // 2
    frames, st = (mid - 1, mid, mid + 1), sequence_tensors(seq)
    src = [frames[0], frames[2]]
    one = lambda x, i: x[i:i + 1]  # noqa: E731  (1,·,H,W) slices
    return Snippet(one(st.img, mid), [one(st.img, s) for s in src], one(st.depth, mid),
                   [one(st.depth, s) for s in src], one(st.motion, mid), [one(st.motion, s) for s in src],
                   [st.relative_pose(src=s, tgt=mid) for s in src], [st.relative_pose(src=mid, tgt=s) for s in src],
                   st.K, frames)


def _loss(snip: Snippet, cfg: LossConfig, depths_src=None, T_src_tgt=None, T_tgt_src=None) -> LossTerms:
    """snippet_loss on the normalised images, with optional replacement depths / poses."""
    with torch.no_grad():
        return snippet_loss(normalize(snip.img_tgt), [normalize(i) for i in snip.imgs_src], snip.depth_tgt,
                            depths_src or snip.depths_src, T_src_tgt or snip.T_src_tgt,
                            T_tgt_src or snip.T_tgt_src, snip.K, cfg)


def _scalars(t: LossTerms) -> dict:
    return {k: float(getattr(t, k)) for k in ("total", "photo", "geometry", "smooth")}


def _pair_targets(snip: Snippet) -> list:
    """(img_tgt [0,1], moving mask) of every directed pair, in snippet_loss's pair order."""
    out = []
    for img_src, mov_src in zip(snip.imgs_src, snip.moving_src):
        out += [(snip.img_tgt, snip.moving_tgt), (img_src, mov_src)]
    return out


def _mean(x: torch.Tensor, m: torch.Tensor) -> "float | None":
    return float((x * m).sum() / m.sum()) if float(m.sum()) > 0 else None


def _avg(values) -> "float | None":
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def pixel_statistics(snip: Snippet, terms: LossTerms) -> dict:
    """Per-pixel statistics averaged over the directed pairs of ``terms`` (one scale).

    l1_valid_static: mean |I_t − I'_t| in [0,1] units (channel mean) over pixels that are
    valid and not on a moving object in the pair's target. kept_*: fraction of pixels
    kept by the valid mask, M_a, valid·M_a, and the mean of the soft M_s over valid pixels
    (outside the source image D'_b is 0, so M_s is 0 there). inconsistency_*: mean 1 − M_s
    over valid moving / valid static pixels (None when no moving pixel is seen).
    """
    stats = {k: [] for k in ("l1_valid_static", "kept_valid", "kept_auto_mask", "kept_loss_mask",
                             "kept_self_mask", "inconsistency_moving", "inconsistency_static")}
    for pair, (img_t, moving) in zip(terms.pairs, _pair_targets(snip)):
        valid = pair.warp.valid
        l1 = (img_t - denormalize(pair.warp.img)).abs().mean(1, keepdim=True)  # (1,1,H,W)
        stats["l1_valid_static"].append(_mean(l1, valid * (1 - moving)))
        stats["kept_valid"].append(float(valid.mean()))
        stats["kept_auto_mask"].append(None if pair.auto_mask is None else float(pair.auto_mask.mean()))
        stats["kept_loss_mask"].append(float(pair.mask.mean()))
        stats["kept_self_mask"].append(_mean(pair.self_mask, valid))
        stats["inconsistency_moving"].append(_mean(1 - pair.self_mask, valid * moving))
        stats["inconsistency_static"].append(_mean(1 - pair.self_mask, valid * (1 - moving)))
    return {k: _avg(v) for k, v in stats.items()}


def _pct(mask: torch.Tensor) -> str:
    return f"{100 * float(mask.mean()):.1f}%"


def _figure(snip: Snippet, gt, scaled, zero, official, title: str):
    """The 4×4 figure of the target ← source0 pair (index 0 of each LossTerms' pairs)."""
    p, ps, pz, po = gt.pairs[0], scaled.pairs[0], zero.pairs[0], official.pairs[0]
    warped, warped_zero = denormalize(p.warp.img).clamp(0, 1), denormalize(pz.warp.img).clamp(0, 1)
    err = (snip.img_tgt - warped).abs().mean(1)            # (1,H,W) in [0,1] units
    err_zero = (snip.img_tgt - warped_zero).abs().mean(1)
    err_opts = {"vmax": max(float(err_zero.quantile(0.99)), 1e-3)}  # one scale for both
    photo_opts = {"vmax": max(float(pz.photo_map.mean(1).quantile(0.99)), 1e-3)}
    dd_valid = p.diff_depth[p.warp.valid > 0]  # D_diff is 1 outside the source image (D'_b = 0)
    dd_opts = {"vmax": max(float(dd_valid.quantile(0.99)) if dd_valid.numel() else 1.0, 0.1)}
    depths = torch.cat([snip.depth_tgt, snip.depths_src[0]])
    depth_opts = {"vmin": float(depths.min()), "vmax": float(depths.max())}
    t, s = snip.frames[1], snip.frames[0]
    panels = [
        (f"target I_t (frame {t})", snip.img_tgt, "rgb"),
        (f"source I_s (frame {s})", snip.imgs_src[0], "rgb"),
        ("GT target depth D_t", snip.depth_tgt, "depth", depth_opts),
        ("GT source depth D_s", snip.depths_src[0], "depth", depth_opts),
        ("warped source I'_t (GT depth + pose)", warped, "rgb"),
        ("|I_t − I'_t| (channel mean, [0,1])", err, "error", err_opts),
        ("photometric map · M_s (normalised units)", p.photo_map, "error", photo_opts),
        (f"valid mask (lands in source): keeps {_pct(p.warp.valid)}", p.warp.valid, "mask"),
        (f"auto-mask M_a (warp beats no motion): {_pct(p.auto_mask)}", p.auto_mask, "mask"),
        (f"self-discovered M_s = 1 − D_diff: mean {_pct(p.self_mask)}", p.self_mask, "mask"),
        (f"GT moving-object mask (target): {_pct(snip.moving_tgt)}", snip.moving_tgt, "mask"),
        ("D_diff = 1 − M_s (GT depth)", p.diff_depth, "error", dd_opts),
        (f"D_diff, source depth × {DEPTH_SCALE}", ps.diff_depth, "error", dd_opts),
        ("warped source, zero pose", warped_zero, "rgb"),
        ("|I_t − I'_t|, zero pose (same scale)", err_zero, "error", err_opts),
        ("photometric map, official profile", po.photo_map, "error", photo_opts),
    ]
    return image_grid(panels, ncols=4, figsize=(16, 9), dpi=110, title=title)


def run_foundation_demo(out_dir="outputs", scene: str = "corridor", height: int = 128, width: int = 416,
                        seed: int = 0, num_moving: int = 1, profile: str = "clean") -> DemoResult:
    """Render a snippet, evaluate the SC-Depth objective with GT depth/pose, write figure + JSON.

    Cases (each ``snippet_loss`` over 2 sources × 2 directions): GT under the clean and the
    official profile; source 0's depth × 1.05 and a zero pose (identity T for every pair)
    under ``profile``. The zero-pose case turns the auto-mask off: with a zero pose the
    warp returns the source image itself, M_a (a strict "warp beats identity") is empty and
    the masked photometric mean would be 0; ``gt_no_auto_mask`` is its reference.
    Writes ``out_dir/demo_foundation.png`` (16×9 in at 110 dpi) and ``demo_metrics.json``.
    """
    cfg = LossConfig(profile=profile)  # validates profile
    snip = build_snippet(scene, height, width, seed, num_moving)
    eye = [torch.eye(4)[None]] * len(snip.imgs_src)
    scaled_depths = [snip.depths_src[0] * DEPTH_SCALE] + snip.depths_src[1:]
    terms = {
        "gt_clean": _loss(snip, LossConfig(profile="clean")),
        "gt_official": _loss(snip, LossConfig.official()),
        "scaled_depth": _loss(snip, cfg, depths_src=scaled_depths),
        "gt_no_auto_mask": _loss(snip, cfg.with_(use_auto_mask=False)),
        "zero_pose": _loss(snip, cfg.with_(use_auto_mask=False), T_src_tgt=eye, T_tgt_src=eye),
    }
    zero_with_auto = _loss(snip, cfg, T_src_tgt=eye, T_tgt_src=eye)
    gt = terms[f"gt_{profile}"]
    metrics = {
        "scene": scene, "size": [height, width], "seed": seed, "frames": list(snip.frames), "profile": profile,
        "moving_fraction_target": float(snip.moving_tgt.mean()),
        "losses": {name: _scalars(t) for name, t in terms.items()},
        "pixels": {name: pixel_statistics(snip, terms[f"gt_{name}"]) for name in ("clean", "official")},
        "zero_pose_auto_mask_kept": float(np.mean([float(p.mask.mean()) for p in zero_with_auto.pairs])),
    }
    out = Path(out_dir)
    title = (f"SC-Depth losses with ground truth — {scene} {height}×{width}, seed {seed}, "
             f"target ← source 0, {profile} profile")
    fig = _figure(snip, gt, terms["scaled_depth"], terms["zero_pose"], terms["gt_official"], title)
    figure_path = save_figure(fig, out / FIGURE_NAME)
    metrics_path = out / METRICS_NAME
    metrics_path.write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    return DemoResult(figure_path, metrics_path, metrics)


def _fmt(v) -> str:
    return "   n/a" if v is None else f"{v:8.4f}"


def format_table(metrics: dict) -> str:
    """A short plain-text table of the demo's metrics (what ``scdepth-mini demo`` prints)."""
    lines = [f"{'case':<16}{'total':>9}{'photo':>9}{'geometry':>9}{'smooth':>9}"]
    for name, t in metrics["losses"].items():
        lines.append(f"{name:<16}" + "".join(f"{_fmt(t[k]):>9}" for k in ("total", "photo", "geometry", "smooth")))
    px, po = metrics["pixels"]["clean"], metrics["pixels"]["official"]
    lines += ["", f"{'GT pixels (mean over 4 pairs)':<34}{'clean':>9}{'official':>9}"]
    for key, label in (("l1_valid_static", "|I_t-I'_t| valid static [0,1]"), ("kept_valid", "kept: valid"),
                       ("kept_auto_mask", "kept: auto-mask M_a"), ("kept_loss_mask", "kept: valid·M_a"),
                       ("kept_self_mask", "kept: M_s (soft)"), ("inconsistency_moving", "1-M_s on moving"),
                       ("inconsistency_static", "1-M_s on static")):
        lines.append(f"{label:<34}{_fmt(px[key]):>9}{_fmt(po[key]):>9}")
    lines.append(f"{'moving pixels in target':<34}{_fmt(metrics['moving_fraction_target']):>9}")
    lines.append(f"{'zero pose, M_a keeps':<34}{_fmt(metrics['zero_pose_auto_mask_kept']):>9}")
    return "\n".join(lines)
