"""The full SC-Depth objective over a 3-frame snippet (layer 2: uses warp, masks, losses; its
switches and weights, LossConfig, in loss_config).

Eq. 1 of the paper: ``L = α L_P^M + β L_S + γ L_G``. For each source frame the release
evaluates two directed pairs, target ← source (pose ``T_src_tgt``) and source ← target
(pose ``T_tgt_src``, a second PoseNet pass), and SUMS the four pair values (it does not
average them). Each pair: warp, D_diff (Eq. 5), auto-mask (Eq. 8) times the valid mask,
photometric map (Eq. 2) weighted by M_s = 1 − D_diff (Eq. 7, 9), masked means.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch
import torch.nn.functional as F

from scdepth_mini import geometry, losses, masks, validate, warp
from scdepth_mini.loss_config import TABLE2_VARIANTS, LossConfig  # noqa: F401 (re-exported)
from scdepth_mini.losses import pose_cycle  # noqa: F401 (re-exported: objective.pose_cycle)
from scdepth_mini.warp import WarpResult

Depths = "torch.Tensor | Sequence[torch.Tensor]"


@dataclass(frozen=True)
class PairTerms:
    """One directed pair target ← source.

    photo, geometry: scalars, the pair's L_P^M (Eq. 9) and L_G (Eq. 6).
    photo_map: (B,C,H,W) photometric error after the M_s weighting.
    mask: (B,1,H,W) the pixels the means run over: valid · M_a.
    diff_depth: (B,1,H,W) D_diff (Eq. 5). self_mask: (B,1,H,W) M_s (ones when off).
    warp: the :class:`WarpResult`. auto_mask: (B,1,H,W) M_a, or None when off.
    """
    photo: torch.Tensor
    geometry: torch.Tensor
    photo_map: torch.Tensor
    mask: torch.Tensor
    diff_depth: torch.Tensor
    self_mask: torch.Tensor
    warp: WarpResult
    auto_mask: "torch.Tensor | None" = None


@dataclass(frozen=True)
class LossTerms:
    """Scalars of Eq. 1 for a snippet, and the directed pairs they came from.

    total = w_photo·photo + w_smooth·smooth + w_geometry·geometry + w_pose_cycle·pose_cycle
    + w_contact·contact (the last two not in the paper, off by default; pose_cycle is reported
    either way, contact — the ground-contact term of the target's depth at each loss scale, a mean
    over the scales — is 0 without floating_margin).
    ``pairs`` is in the release's order: for each source i, for each scale s: (tgt ← src_i),
    (src_i ← tgt).
    """
    total: torch.Tensor
    photo: torch.Tensor
    geometry: torch.Tensor
    smooth: torch.Tensor
    pose_cycle: torch.Tensor
    contact: torch.Tensor
    pairs: tuple[PairTerms, ...]


def pair_terms(img_tgt: torch.Tensor, img_src: torch.Tensor, depth_tgt: torch.Tensor,
               depth_src: torch.Tensor, T_src_tgt: torch.Tensor, K: torch.Tensor,
               cfg: LossConfig = LossConfig(), content_tgt: "torch.Tensor | None" = None,
               content_src: "torch.Tensor | None" = None) -> PairTerms:
    """Loss terms of one directed pair: reconstruct ``img_tgt`` from ``img_src``.

    img_tgt, img_src: (B,3,H,W) (normalised as the networks see them, in the release);
    depth_tgt, depth_src: (B,1,H,W) > 0; T_src_tgt: (B,4,4)/(B,3,4)/(B,6) target → source;
    K: (B,3,3) or (3,3). content_tgt, content_src: optional (B,1,H,W), 1 where the image
    holds picture content and 0 where it does not (the black border of a derotated source,
    data.rectify): target pixels without content, or whose projection lands on none in the
    source, leave the valid mask. Returns :class:`PairTerms`.
    """
    return stacked_pairs(img_tgt, img_src, depth_tgt, depth_src, T_src_tgt, K, cfg, 1, content_tgt, content_src)[0]


def stacked_pairs(img_tgt: torch.Tensor, img_src: torch.Tensor, depth_tgt: torch.Tensor,
                  depth_src: torch.Tensor, T_src_tgt: torch.Tensor, K: torch.Tensor, cfg: LossConfig,
                  groups: int, content_tgt: "torch.Tensor | None" = None,
                  content_src: "torch.Tensor | None" = None) -> list[PairTerms]:
    """:func:`pair_terms` of ``groups`` directed pairs stacked along the batch (arguments as
    pair_terms', of batch G·B, rows g·B … (g+1)·B − 1 pair g): one warp, mask and photometric
    map for all of them in fewer, larger operations, then each pair's masked means and maps
    (G :class:`PairTerms` of batch B, what G separate calls give up to float rounding)."""
    validate.tensor("img_tgt", img_tgt, ("B", "C", "H", "W"))
    validate.tensor("img_src", img_src, tuple(img_tgt.shape))
    validate.same_kind("img_tgt", img_tgt, img_src=img_src)
    w = warp.inverse_warp(img_src, depth_tgt, T_src_tgt, K, depth_src, cfg.padding_mode, cfg.profile)
    diff_depth = losses.depth_inconsistency(w.depth_computed, w.depth_sampled)
    valid = _with_content(w, content_tgt, content_src, cfg)
    if cfg.floating_margin is not None:  # NOT in the paper: the target's floating pixels leave the loss
        valid = valid * masks.floating_mask(depth_tgt, K, cfg.floating_margin)
    mask, a_mask = valid, None
    if cfg.use_auto_mask:
        a_mask = masks.auto_mask(img_tgt, img_src, w.img)
        mask = a_mask * valid
    structure = cfg.structure if cfg.use_ssim else None
    photo_map = losses.photometric_map(img_tgt, w.img, cfg.ssim_weight, structure)
    self_mask = masks.self_discovered_mask(diff_depth) if cfg.use_self_mask else torch.ones_like(diff_depth)
    if cfg.use_self_mask:
        photo_map = photo_map * self_mask
    photo = losses.grouped_masked_mean(photo_map, mask, groups, cfg.min_count)
    geometry_term = losses.grouped_masked_mean(diff_depth, mask, groups, cfg.min_count)
    parts = [photo_map, mask, diff_depth, self_mask, w.img, w.valid, w.depth_computed, w.depth_sampled,
             w.uv_src, a_mask]
    rows = zip(*([None] * groups if t is None else t.chunk(groups) for t in parts))  # per pair: its 10 slices
    return [PairTerms(p, gt, *r[:4], WarpResult(*r[4:9]), r[9]) for p, gt, r in zip(photo, geometry_term, rows)]


def _with_content(w: WarpResult, content_tgt, content_src, cfg: LossConfig) -> torch.Tensor:
    """The warp's valid mask (B,1,H,W) without the target pixels that have no picture content
    or whose projection samples any source pixel without it (bilinear weight < 1)."""
    valid = w.valid
    if content_tgt is not None:
        valid = valid * (content_tgt > 0.5).to(valid.dtype)
    if content_src is not None:
        grid, align = warp.uv_to_grid(w.uv_src, cfg.profile, cfg.padding_mode)
        seen = warp.sample(content_src.to(valid.dtype), grid, align, "zeros")
        valid = valid * (seen > 0.999).to(valid.dtype)
    return valid


def _scales(name: str, depth: Depths, size: tuple[int, int], n: int, upsample: bool = True) -> list[torch.Tensor]:
    """The first ``n`` scales of a depth list, each upsampled (nearest) to ``size`` (as they are
    with ``upsample=False``)."""
    levels = [depth] if isinstance(depth, torch.Tensor) else list(depth)
    if not levels:
        raise ValueError(f"{name}: expected a depth tensor or a non-empty list of them, got an empty list")
    out = []
    for s, d in enumerate(levels[:n]):
        validate.tensor(f"{name}[{s}]", d, (None, 1, None, None))
        out.append(d if tuple(d.shape[-2:]) == size or not upsample else F.interpolate(d, size, mode="nearest"))
    return out


def at_size(size: tuple[int, int], img_tgt, img_src, K, content, profile: str) -> tuple:
    """(img_tgt, img_src, K, content) for a depth map of ``size`` (h, w): unchanged at the images'
    own size, else the images (B,3,H,W) and content (B,1,H,W, or None) area-downsampled and K
    ((B,)3,3) scaled to match (``geometry.scale_intrinsics`` in ``profile``): what a coarse scale
    of ``LossConfig(pyramid=True)`` compares."""
    full = tuple(img_tgt.shape[-2:])
    if size == full:
        return img_tgt, img_src, K, content
    if size[0] > full[0] or size[1] > full[1]:
        raise ValueError(f"depth scale of size {size}: expected at most the images' size {full}")
    K = geometry.scale_intrinsics(K, size[1] / full[1], size[0] / full[0], profile)
    content = None if content is None else F.interpolate(content, size, mode="area")
    return F.interpolate(img_tgt, size, mode="area"), F.interpolate(img_src, size, mode="area"), K, content


def snippet_loss(img_tgt: torch.Tensor, imgs_src: Sequence[torch.Tensor], depth_tgt: Depths,
                 depths_src: Sequence[Depths], T_src_tgt: Sequence[torch.Tensor],
                 T_tgt_src: Sequence[torch.Tensor], K: torch.Tensor,
                 cfg: LossConfig = LossConfig(), content_src: "Sequence[torch.Tensor] | None" = None) -> LossTerms:
    """Eq. 1 over a snippet: 2 directed pairs per source frame, summed, plus smoothness.

    Args:
        img_tgt: (B,3,H,W) target image; imgs_src: list of (B,3,H,W) source images.
        depth_tgt: (B,1,H,W), or a list over scales (index 0 full size, coarser ones are
            upsampled; with ``cfg.pyramid`` each is compared at its own size, the images
            area-downsampled and K scaled, :func:`at_size`). depths_src: one such entry per
            source frame, its scales of the target's sizes.
        T_src_tgt: per source, (B,4,4)/(B,3,4)/(B,6) target → source;
        T_tgt_src: per source, source → target (the release's second PoseNet pass).
        K: (B,3,3) or (3,3). cfg: :class:`LossConfig`.
        content_src: optional, per source (B,1,H,W) 1 where it holds picture content (see
            :func:`pair_terms`; a weakly rectified source's black border is 0).
    Smoothness uses the full-size depth of the target and of every source. The pose cycle
    (:func:`pose_cycle`) is summed over the sources, as photo and geometry are. Each scale's
    pairs are computed as two stacks of S·B rows (every target ← source, every source ← target,
    :func:`stacked_pairs`): the per-pair calls' values, in fewer, larger operations.
    """
    n_src = _count_sources(imgs_src, depths_src, T_src_tgt, T_tgt_src, content_src)
    size, B = tuple(img_tgt.shape[-2:]), img_tgt.shape[0]
    d_tgt = _scales("depth_tgt", depth_tgt, size, cfg.num_scales, not cfg.pyramid)
    d_src = [_scales(f"depths_src[{i}]", d, size, cfg.num_scales, not cfg.pyramid) for i, d in enumerate(depths_src)]
    for i, d in enumerate(d_src):
        if len(d) != len(d_tgt):
            raise ValueError(f"depths_src[{i}]: expected {len(d_tgt)} scale(s), as depth_tgt gives, got {len(d)}")
    srcs, content = _stacked_sources(img_tgt, imgs_src, content_src)
    fwd_T, bwd_T = (torch.cat([_pose(f"{name}[{i}]", T, B) for i, T in enumerate(seq)])
                    for name, seq in (("T_src_tgt", T_src_tgt), ("T_tgt_src", T_tgt_src)))
    per_scale, contact = [], []
    for s, dt in enumerate(d_tgt):
        fwd, bwd, c = _scale_pairs(img_tgt, srcs, dt, [d[s] for d in d_src], fwd_T, bwd_T, K, content, cfg)
        per_scale.append((fwd, bwd))
        contact += [] if c is None else [c]
    pairs = [p for i in range(n_src) for fwd, bwd in per_scale for p in (fwd[i], bwd[i])]
    photo = torch.stack([p.photo for p in pairs]).sum()
    geometry_term = torch.stack([p.geometry for p in pairs]).sum()
    named = [("depth_tgt", depth_tgt)] + [(f"depths_src[{i}]", d) for i, d in enumerate(depths_src)]
    full = torch.cat([_scales(name, d, size, 1)[0] for name, d in named])  # every frame's full-size depth
    # each frame's smoothness is a mean over its B images: their sum is (1+S)x the stack's mean
    smooth = (1 + n_src) * losses.smoothness_loss(full, torch.cat([img_tgt, srcs]))
    cycle = sum(pose_cycle(a, b) for a, b in zip(T_src_tgt, T_tgt_src))
    total = cfg.w_photo * photo + cfg.w_smooth * smooth + cfg.w_geometry * geometry_term
    if cfg.w_pose_cycle:
        total = total + cfg.w_pose_cycle * cycle
    contact = torch.stack(contact).mean() if contact else photo.new_zeros(())
    if cfg.w_contact:
        total = total + cfg.w_contact * contact
    return LossTerms(total, photo, geometry_term, smooth, cycle, contact, tuple(pairs))


def _count_sources(imgs_src, depths_src, T_src_tgt, T_tgt_src, content_src) -> int:
    """The number of source frames S, every per-source argument checked to hold S entries."""
    n_src = len(imgs_src)
    for name, seq in (("depths_src", depths_src), ("T_src_tgt", T_src_tgt), ("T_tgt_src", T_tgt_src)):
        if len(seq) != n_src:
            raise ValueError(f"{name}: expected one entry per source image ({n_src}), got {len(seq)}")
    if n_src == 0:
        raise ValueError("imgs_src: expected at least one source image, got none")
    if content_src is not None and len(content_src) != n_src:
        raise ValueError(f"content_src: expected one entry per source image ({n_src}), got {len(content_src)}")
    return n_src


def _scale_pairs(img_tgt, srcs, dt, ds, fwd_T, bwd_T, K, content, cfg: LossConfig) -> tuple:
    """One loss scale of :func:`snippet_loss`: the S forward pairs (target ← each source) and the
    S backward ones (PairTerms lists), and the target's ground-contact term (None when
    ``cfg.floating_margin`` is None). img_tgt (B,3,H,W); srcs (S·B,3,H,W) and content (S·B,1,H,W)
    or None stacked; dt (B,1,h,w) and ds, S of them, this scale's depths; fwd_T, bwd_T (S·B,4,4)."""
    n_src, B = len(ds), img_tgt.shape[0]
    for i, d in enumerate(ds):
        if d.shape != dt.shape:
            raise ValueError(f"depths_src[{i}]: expected the target's scale shapes, got {tuple(d.shape)} "
                             f"against {tuple(dt.shape)}")
    it, is_, Ks, cs = at_size(tuple(dt.shape[-2:]), img_tgt, srcs, K, content, cfg.profile)
    contact = None
    if cfg.floating_margin is not None:  # NOT in the paper: floating target pixels pulled onto the ground
        contact = losses.ground_contact_loss(dt, Ks, cfg.floating_margin)
    its, dts, ds, Ks = torch.cat([it] * n_src), torch.cat([dt] * n_src), torch.cat(ds), _repeat_K(Ks, B, n_src)
    return (stacked_pairs(its, is_, dts, ds, fwd_T, Ks, cfg, n_src, content_src=cs),
            stacked_pairs(is_, its, ds, dts, bwd_T, Ks, cfg, n_src, content_tgt=cs), contact)


def _stacked_sources(img_tgt, imgs_src, content_src) -> tuple:
    """The sources (S·B,3,H,W) stacked in order, each checked to have the target's shape, and
    their content masks (S·B,1,H,W) stacked, or None."""
    for i, src in enumerate(imgs_src):
        validate.tensor(f"imgs_src[{i}]", src, tuple(img_tgt.shape))
    if content_src is not None and any(c is None for c in content_src):
        raise ValueError("content_src: expected a (B,1,H,W) mask for every source image, or None for all, "
                         f"got {[None if c is None else tuple(c.shape) for c in content_src]}")
    return torch.cat(list(imgs_src)), None if content_src is None else torch.cat(list(content_src))


def _pose(name: str, T: torch.Tensor, batch: int) -> torch.Tensor:
    """A pose (B,6)/(B,3,4)/(B,4,4) as (B,4,4), its batch checked against the images'."""
    T = geometry.as_matrix(T, name)
    validate.same_size(name, T.shape[0], batch, "batch size", "img_tgt")
    return T


def _repeat_K(K: torch.Tensor, batch: int, times: int) -> torch.Tensor:
    """K (3,3) as it is (shared), or (B,3,3) repeated for ``times`` stacked pairs: (times·B,3,3)."""
    return K if K.dim() == 2 else geometry.intrinsics(K, batch).repeat(times, 1, 1)
