"""Scoring a corridor-recipe DepthNet on held-out videos (shared by the long benchmarks).

``score`` renders the held-out layouts seed 1000, 1001, … (never trained on), predicts depth
and computes the paper-protocol errors with per-frame median scaling, as ``scdepth-mini eval``
does, plus the share of the AbsRel that sits on the moving object (``mover_share``).
``error_split`` cuts one video's AbsRel into the mover's part and static depth ranges (parts
that add up to the AbsRel ``depth_errors`` reports), and ``mover_landscape`` shows the
photometric error on the mover's pixels as its predicted depth is scaled.
"""
from __future__ import annotations

import statistics

import numpy as np
import torch


def score(depth_net, cfg, eval_videos: int, frames: int = 40) -> dict:
    """Mean AbsRel / δ1 over ``eval_videos`` held-out videos of ``frames`` frames at the
    training size, seed 1000's AbsRel, and the mover's mean share of AbsRel."""
    from scdepth_mini.data import METRIC_DATASET, images_to_tensor, render_for
    from scdepth_mini.inference import predict_depths
    from scdepth_mini.metrics import depth_errors
    rows = []
    for k in range(eval_videos):
        seq = render_for(cfg, frames, 1000 + k)
        pred = predict_depths(depth_net, images_to_tensor(seq.images))  # once, for both figures
        err = depth_errors(torch.from_numpy(seq.depths)[:, None], pred, dataset=METRIC_DATASET[cfg.scene],
                           protocol="paper")
        rows.append((float(err.abs_rel), float(err.a1), mover_share(pred[:, 0].numpy(), seq.depths, seq.motion_masks)))
    return {"abs_rel": statistics.mean(r[0] for r in rows), "a1": statistics.mean(r[1] for r in rows),
            "abs_rel_seed1000": rows[0][0], "mover_share": statistics.mean(r[2] for r in rows)}


def scaled_log_ratio(p: np.ndarray, g: np.ndarray, max_depth: float = 80.0) -> np.ndarray:
    """log(D̂·s / D) of one frame's valid pixels p, g (any shape), s = median(g)/median(p), D̂·s
    clamped to [1e-3, max_depth]: the paper protocol's scale and clamp, as ``depth_errors`` applies
    them (``metrics.depth._scaled``); |exp(r) − 1| is each pixel's |D̂·s − D|/D."""
    from scdepth_mini.metrics.depth import _scaled  # one version of the per-image scale (the course's checks use it too)
    return np.log(_scaled(g, p, "paper", max_depth, True)[0] / g)


def mover_share(pred: np.ndarray, gt: np.ndarray, motion: np.ndarray) -> float:
    """Fraction of the per-pixel |D̂·s − D|/D sum (s = per-frame median ratio, 0 < D < 80, no crop)
    that falls on moving-object pixels; pred, gt, motion (N,H,W)."""
    on, total = 0.0, 0.0
    for p, g, m in zip(pred, gt, motion):
        v = (g > 1e-3) & (g < 80)
        rel = np.abs(np.expm1(scaled_log_ratio(p[v], g[v])))
        on, total = on + rel[m[v].astype(bool)].sum(), total + rel.sum()
    return float(on / total)


def frame_ratios(name: str, pred, gt: np.ndarray, motion: np.ndarray, dataset: str):
    """Per frame, over its valid pixels (crop and caps of ``dataset``): (log(D̂·s/D), D, motion's
    values) under the paper protocol; pred (N,1,h,w) resized as ``depth_errors`` does, gt (N,H,W),
    motion (N,H,W): the mover mask, or any per-pixel array (surfaces.surface_split's labels)."""
    from scdepth_mini.metrics.depth import MAX_DEPTH, resize_pred, valid_mask
    _check_shapes(name, pred, gt, motion)
    gt_t = torch.as_tensor(gt, dtype=torch.float32)[:, None]
    pred = resize_pred(torch.as_tensor(pred, dtype=torch.float32), tuple(gt_t.shape[-2:])).numpy()[:, 0]
    valid = valid_mask(gt_t, dataset).numpy()[:, 0]
    for p, g, m, v in zip(pred, gt, motion, valid):
        yield scaled_log_ratio(p[v], g[v], MAX_DEPTH[dataset]), g[v], m[v]


def _check_shapes(name: str, pred, gt, motion) -> None:
    """gt (N,H,W), motion of gt's shape, pred (N,1,h,w) with the same N; else a ValueError naming ``name``."""
    if np.ndim(gt) != 3 or np.shape(motion) != np.shape(gt) or len(pred) != len(gt):
        raise ValueError(f"{name}: expected gt (N,H,W), motion of gt's shape and pred (N,1,h,w) with the "
                         f"same N, got gt {np.shape(gt)}, motion {np.shape(motion)}, pred {tuple(np.shape(pred))}")


DEPTH_RANGES = (0.0, 5.0, 10.0, 20.0, 40.0, 80.0)  # metres: the static pixels' depth ranges of error_split


def region_split(name: str, pred, gt: np.ndarray, regions: np.ndarray, names, dataset: str = "kitti"):
    """One video's paper-protocol AbsRel (per-frame median scaling) cut by region: parts that add up to it.

    pred: (N,1,h,w) predicted depth (resized as ``depth_errors`` does); gt: (N,H,W) metres;
    regions: (N,H,W) ints, each pixel's index into ``names``. AbsRel is a mean over frames of
    per-frame means, so a region's part is the mean over frames of (its |rel| sum / the frame's
    valid pixels). Returns (frames, parts): frames [(the frame's AbsRel, each region's fraction of
    its valid pixels (len(names),))]; parts, one per name, {"region", "part", "pixels" (its mean
    fraction of the valid pixels), "abs_rel" (its own mean |rel|), "log_bias" (its mean
    log(D̂·s/D); > 0: too far), "a1_fail" (its fraction failing δ < 1.25)}. ``name`` names the
    caller in errors.
    """
    k = len(names)
    sums, counts, frames = np.zeros((5, k)), np.zeros(k), []  # part, pixels, |rel|, log r, δ1 failures
    for r, _, lab in frame_ratios(name, pred, gt, regions, dataset):
        lab = lab.astype(np.intp)
        rel, n_pix = np.abs(np.expm1(r)), np.bincount(lab, minlength=k)
        rel_sum = np.bincount(lab, rel, k)
        sums += (rel_sum / rel.size, n_pix / rel.size, rel_sum, np.bincount(lab, r, k),
                 np.bincount(lab, np.abs(r) > np.log(1.25), k))
        counts += n_pix
        frames.append((float(rel.mean()), n_pix / rel.size))
    n, c = len(frames), np.maximum(counts, 1)
    parts = [{"region": names[i], "part": float(sums[0, i] / n), "pixels": float(sums[1, i] / n),
              "abs_rel": float(sums[2, i] / c[i]), "log_bias": float(sums[3, i] / c[i]),
              "a1_fail": float(sums[4, i] / c[i])} for i in range(k)]
    return frames, parts


def error_split(pred, gt: np.ndarray, motion: np.ndarray, dataset: str = "kitti") -> dict:
    """One video's paper-protocol AbsRel cut into the mover and static depth ranges (:func:`region_split`).

    pred: (N,1,h,w) predicted depth (tensor, any size: resized as ``depth_errors`` does);
    gt: (N,H,W) metres; motion: (N,H,W) bool, the mover's pixels. Returns {"abs_rel", "frames":
    [{"abs_rel", "mover_pixels"}], "parts": region_split's parts}: the mover, then static pixels by
    ``DEPTH_RANGES``.
    """
    names = ["mover"] + [f"static {a:g}-{b:g} m" for a, b in zip(DEPTH_RANGES, DEPTH_RANGES[1:])]
    _check_shapes("error_split", pred, gt, motion)  # before the ids below broadcast them
    ranges = np.minimum(np.searchsorted(DEPTH_RANGES[1:], gt, side="right"), len(names) - 2)  # [a, b) → its index
    frames, parts = region_split("error_split", pred, gt, np.where(np.asarray(motion, bool), 0, 1 + ranges), names,
                                 dataset)
    return {"abs_rel": float(np.mean([f[0] for f in frames])),
            "frames": [{"abs_rel": a, "mover_pixels": float(fractions[0])} for a, fractions in frames], "parts": parts}


MOVER_DEPTHS = (0.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0, 20.0, 80.0)  # metres: mover_bias_by_depth's ranges


def mover_bias_by_depth(pred, gt: np.ndarray, motion: np.ndarray, dataset: str = "kitti",
                        edges=MOVER_DEPTHS) -> list:
    """The mover's mean log(D̂·s/D) (> 0: too far) by its true depth, under the paper protocol
    (per-frame median scale s over all valid pixels, crop and clamp as ``depth_errors``).
    pred (N,1,h,w) tensor or array (resized as ``depth_errors`` does); gt (N,H,W) metres; motion
    (N,H,W) bool. Returns [{"range": (lo, hi), "pixels": count, "log_bias"}] for non-empty ranges."""
    frames = list(frame_ratios("mover_bias_by_depth", pred, gt, np.asarray(motion, bool), dataset))
    r, d = (np.concatenate([f[k][f[2]] for f in frames]) for k in (0, 1))
    out = []
    for lo, hi in zip(edges, edges[1:]):
        sel = (d >= lo) & (d < hi)
        if sel.any():
            out.append({"range": (float(lo), float(hi)), "pixels": int(sel.sum()), "log_bias": float(r[sel].mean())})
    return out


def mover_depth_by_frame(pred, gt: np.ndarray, motion: np.ndarray, dataset: str = "kitti") -> list:
    """Per frame with mover pixels (inside the crop): the mover's median true depth and its median
    predicted depth D̂·s in metres (s the frame's paper-protocol median scale), and their pixel count.
    pred (N,1,h,w), gt (N,H,W) metres, motion (N,H,W) bool. Returns [{"frame", "pixels",
    "true_m", "pred_m"}]: a predicted depth that stays put while the true one falls is a network
    that learned one depth for the car's face, not its range (benchmarks/corridor_recipe.md)."""
    out = []
    for i, (r, d, m) in enumerate(frame_ratios("mover_depth_by_frame", pred, gt, np.asarray(motion, bool), dataset)):
        if m.any():
            out.append({"frame": i, "pixels": int(m.sum()), "true_m": float(np.median(d[m])),
                        "pred_m": float(np.median(d[m] * np.exp(r[m])))})
    return out


LANDSCAPE_FACTORS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.2, 1.5)


def mover_landscape(depth_net, pose_net, seq, loss_cfg, factors=LANDSCAPE_FACTORS, min_pixels: float = 0.05,
                    image_scale: int = 1, depth_range: "tuple[float, float] | None" = None) -> dict:
    """The photometric error on the mover's pixels as its predicted depth is scaled by f.

    For every frame t of ``seq`` (a rendered Sequence) whose selected mover pixels fill ≥
    ``min_pixels`` of the image, both neighbours t±1 reconstruct t (PoseNet's T_src_tgt, the
    networks' depths, the mover's pixels of target and source multiplied by f); the value is Eq. 2's
    map (before any mask; ``loss_cfg`` gives λ and the structure term) averaged over the target's
    selected pixels that land inside the source, then over those (frame, neighbour) pairs. f = 1 is
    what the network predicts. Selected: the mover's pixels whose true depth lies in
    ``depth_range`` (metres, [lo, hi); None: all). ``image_scale`` k > 1 compares at 1/k of the size
    (images area-downsampled, K scaled, depths and masks nearest), as a coarse scale of
    ``LossConfig(pyramid=True)`` does. ``true_factor`` is the median over those frames of the median
    over the mover's pixels of D / (D̂·s), s = the frame's median ratio: where f would put the mover
    at its true depth when PoseNet's scale equals s. Returns {"factors", "error", "frames", "true_factor"}.
    """
    from scdepth_mini.data import images_to_tensor
    from scdepth_mini.data.tensors import normalize
    if not (isinstance(image_scale, int) and image_scale >= 1):
        raise ValueError(f"mover_landscape: image_scale: expected an int ≥ 1, got {image_scale!r}")
    imgs, K = normalize(images_to_tensor(seq.images)), torch.as_tensor(seq.K, dtype=torch.float32)
    motion = torch.as_tensor(seq.motion_masks)[:, None].float()  # (N,1,H,W)
    lo, hi = depth_range or (0.0, np.inf)
    gt = torch.as_tensor(seq.depths)[:, None]
    chosen = motion * ((gt >= lo) & (gt < hi)).float()
    frames = [t for t in range(1, len(seq) - 1) if float(chosen[t].mean()) >= min_pixels]
    sums, pairs, truth = np.zeros(len(factors)), np.zeros(len(factors)), []
    with torch.no_grad():
        depth = {i: _full_size(depth_net(imgs[i:i + 1])) for i in sorted({j for t in frames for j in (t - 1, t, t + 1)})}
        for t in frames:
            r = scaled_log_ratio(depth[t][0, 0].numpy(), seq.depths[t])  # log(D̂·s/D), the whole frame
            truth.append(np.median(np.exp(-r[motion[t, 0].numpy() > 0.5])))
            for s in (t - 1, t + 1):
                err = _scaled_pair_errors(imgs, depth, motion, chosen[t:t + 1], t, s, pose_net(imgs[t:t + 1], imgs[s:s + 1]),
                                          K, loss_cfg, factors, image_scale)
                seen = ~np.isnan(err)  # a pair whose selected pixels all land outside the source does not count
                sums[seen], pairs[seen] = sums[seen] + err[seen], pairs[seen] + 1
    errors = sums / np.maximum(pairs, 1)
    return {"factors": list(factors), "error": [round(float(e), 4) for e in errors], "frames": frames,
            "true_factor": round(float(np.median(truth)), 3) if truth else None}


def _scaled_pair_errors(imgs, depth, motion, chosen, t, s, T_src_tgt, K, loss_cfg, factors, image_scale):
    """Eq. 2's mean over target t's ``chosen`` pixels (1,1,H,W) landing in source s, for each factor
    (the mover's depth × f in both frames), at 1/``image_scale`` of the size; NaN where none lands."""
    from scdepth_mini.losses import photometric_map
    from scdepth_mini.objective import at_size
    from scdepth_mini.warp import inverse_warp
    h, w = imgs.shape[-2] // image_scale, imgs.shape[-1] // image_scale
    img_t, img_s, K_s, _ = at_size((h, w), imgs[t:t + 1], imgs[s:s + 1], K, None, loss_cfg.profile)
    small = [torch.nn.functional.interpolate(x, (h, w), mode="nearest")
             for x in (depth[t], depth[s], motion[t:t + 1], motion[s:s + 1], chosen)]
    out = []
    for f in factors:
        warped = inverse_warp(img_s, small[0] * (1 + (f - 1) * small[2]), T_src_tgt, K_s,
                              small[1] * (1 + (f - 1) * small[3]), loss_cfg.padding_mode, loss_cfg.profile)
        err = photometric_map(img_t, warped.img, loss_cfg.ssim_weight,
                              loss_cfg.structure if loss_cfg.use_ssim else None).mean(1, keepdim=True)
        sel = (small[4] > 0.5) & (warped.valid > 0.5)
        out.append(float(err[sel].mean()) if sel.any() else np.nan)
    return np.array(out)


def _full_size(depth):
    """A DepthNet output, or its full-size entry when it returns a list over scales."""
    return depth[0] if isinstance(depth, (list, tuple)) else depth


def true_networks(seq) -> "tuple[torch.nn.Module, torch.nn.Module]":
    """Stand-ins for (DepthNet, PoseNet) that return ``seq``'s rendered depth (1,1,H,W) and true
    T_src_tgt (1,4,4, metres) for frames of ``seq`` (normalised, as :func:`mover_landscape` passes
    them): the landscape of the loss itself, without a network's errors."""
    from scdepth_mini.data import images_to_tensor
    from scdepth_mini.data.tensors import normalize
    imgs = normalize(images_to_tensor(seq.images))
    depths, T_w_c = torch.as_tensor(seq.depths)[:, None], torch.as_tensor(seq.T_w_c, dtype=torch.float32)

    def frame(img):
        return next(k for k in range(len(imgs)) if torch.equal(imgs[k], img[0]))

    class TrueDepth(torch.nn.Module):
        def forward(self, img):
            return depths[frame(img)][None]

    class TruePose(torch.nn.Module):
        def forward(self, tgt, src):
            return (torch.linalg.inv(T_w_c[frame(src)]) @ T_w_c[frame(tgt)])[None]

    return TrueDepth(), TruePose()
