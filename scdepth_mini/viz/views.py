"""The computations behind the book's interactive views, as plain functions (layer 2).

Each takes arrays (numpy or torch) and returns a small frozen dataclass of numpy arrays, so
the widgets (``widgets.py``), the rerun logger (``rerun_log.py``) and pytest all share one
implementation. Images: uint8 (H,W,3) or float [0,1] (3,H,W)/(H,W,3)/(1,3,H,W); depth
(H,W), (1,H,W) or (1,1,H,W) metres; K (3,3) pixels; poses follow ``geometry.py``
(``T_src_tgt`` moves target-camera points into the source camera).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from scdepth_mini import geometry, losses
from scdepth_mini.data.tensors import normalize, sequence_tensors
from scdepth_mini.objective import LossConfig, pair_terms, snippet_loss
from scdepth_mini.warp import inverse_warp

TERMS = ("photo", "smooth", "geometry")


def as_image_tensor(name: str, img) -> torch.Tensor:
    """An image as float32 (1,3,H,W) in [0,1]; uint8 is divided by 255."""
    t = img.detach().cpu() if isinstance(img, torch.Tensor) else torch.from_numpy(np.ascontiguousarray(img))
    if t.dim() == 4 and t.shape[0] == 1:
        t = t[0]
    if t.dim() == 3 and t.shape[-1] == 3 and t.shape[0] != 3:
        t = t.movedim(-1, 0)  # (H,W,3) -> (3,H,W)
    if t.dim() != 3 or t.shape[0] != 3:
        raise ValueError(f"{name}: expected an RGB image (H,W,3), (3,H,W) or (1,3,H,W), got {tuple(t.shape)}")
    return (t.float() / 255 if t.dtype == torch.uint8 else t.float())[None]


def as_depth_tensor(name: str, depth) -> torch.Tensor:
    """A depth map as float32 (1,1,H,W); every value must be finite and > 0."""
    t = depth.detach().cpu().float() if isinstance(depth, torch.Tensor) else torch.as_tensor(np.asarray(depth, np.float32))
    while t.dim() > 2 and t.shape[0] == 1:
        t = t[0]
    if t.dim() != 2:
        raise ValueError(f"{name}: expected a depth map (H,W), (1,H,W) or (1,1,H,W), got {tuple(depth.shape)}")
    if not bool(torch.isfinite(t).all()) or not bool((t > 0).all()):
        raise ValueError(f"{name}: expected finite depths > 0 everywhere")
    return t[None, None]


def as_K(K) -> torch.Tensor:
    """Intrinsics as float32 (3,3)."""
    k = torch.as_tensor(np.asarray(K.detach().cpu() if isinstance(K, torch.Tensor) else K, np.float32))
    if tuple(k.shape) != (3, 3):
        raise ValueError(f"K: expected a (3,3) intrinsics matrix, got {tuple(k.shape)}")
    return k


def _np(t: torch.Tensor) -> np.ndarray:
    """(1,C,H,W) -> (H,W) when C == 1 else (H,W,C), float32."""
    a = t.detach()[0].cpu().numpy().astype(np.float32)
    return a[0] if a.shape[0] == 1 else np.moveaxis(a, 0, -1)


@dataclass(frozen=True, eq=False)
class WarpView:
    """The source seen from the target camera under a chosen pose and depth scale.

    warped (H,W,3) float32 in [0,1]; valid (H,W) 0/1; error_map (H,W) the photometric
    error of Eq. 2 (channel mean, on the release's normalised colours), 0 where not valid;
    loss: its mean over the valid pixels; T_src_tgt (4,4) the pose used.
    """
    warped: np.ndarray
    valid: np.ndarray
    error_map: np.ndarray
    loss: float
    T_src_tgt: np.ndarray


def warp_view(img_tgt, img_src, depth_tgt, K, pose_vec, depth_scale: float = 1.0,
              profile: str = "clean") -> WarpView:
    """Warp ``img_src`` into the target view with ``depth_scale · depth_tgt`` and ``pose_vec``.

    pose_vec: 6 numbers ``[tx,ty,tz,rx,ry,rz]`` of T_src_tgt (metres, Euler radians).
    With GT depth and the GT relative pose the error is ~0 on static, visible pixels.
    """
    tgt, src = as_image_tensor("img_tgt", img_tgt), as_image_tensor("img_src", img_src)
    if tgt.shape != src.shape:
        raise ValueError(f"img_src: expected the shape of img_tgt {tuple(tgt.shape)}, got {tuple(src.shape)}")
    depth = as_depth_tensor("depth_tgt", depth_tgt)
    if depth.shape[-2:] != tgt.shape[-2:]:
        raise ValueError(f"depth_tgt: expected {tuple(tgt.shape[-2:])} pixels like img_tgt, got {tuple(depth.shape[-2:])}")
    if not (isinstance(depth_scale, (int, float)) and depth_scale > 0):
        raise ValueError(f"depth_scale: expected a number > 0, got {depth_scale!r}")
    vec = torch.as_tensor(np.asarray(pose_vec, np.float32).reshape(-1))
    if vec.numel() != 6:
        raise ValueError(f"pose_vec: expected 6 numbers [tx,ty,tz,rx,ry,rz], got {vec.numel()}")
    T = geometry.pose_vec_to_mat(vec[None])
    with torch.no_grad():
        w = inverse_warp(src, depth * float(depth_scale), T, as_K(K), profile=profile)
        err = losses.photometric_map(normalize(tgt), normalize(w.img)).mean(1, keepdim=True) * w.valid
        loss = float(losses.masked_mean(err, w.valid))
    return WarpView(_np(w.img.clamp(0, 1)), _np(w.valid), _np(err), loss, T[0].numpy())


@dataclass(frozen=True, eq=False)
class MaskView:
    """The masks of one directed pair target ← source with GT depth and pose, (H,W) float32.

    valid: projection inside the source; auto_mask: M_a (Eq. 8); self_mask: M_s = 1 − D_diff
    (Eq. 7); diff_depth: D_diff (Eq. 5); moving: GT moving-object mask of the target;
    error_map: photometric error (channel mean) after M_s; kept: fraction of the image each
    mask keeps ("loss" = valid · M_a, what the means run over); static: whether the camera
    did not move between the two frames.
    """
    valid: np.ndarray
    auto_mask: np.ndarray
    self_mask: np.ndarray
    diff_depth: np.ndarray
    moving: np.ndarray
    error_map: np.ndarray
    kept: dict
    static: bool


def mask_view(seq, tgt: int, src: "int | None" = None, profile: str = "clean") -> MaskView:
    """Masks of the pair (tgt ← src) of a rendered ``Sequence`` (src defaults to tgt − 1)."""
    n = len(seq)
    src = tgt - 1 if src is None else src
    for name, i in (("tgt", tgt), ("src", src)):
        if not isinstance(i, (int, np.integer)) or not 0 <= i < n:
            raise ValueError(f"{name}: expected a frame index in [0, {n}), got {i!r}")
    if tgt == src:
        raise ValueError(f"src: expected a frame other than tgt={tgt}, got {src}")
    st = sequence_tensors(seq)
    cfg = LossConfig(profile=profile)
    with torch.no_grad():
        p = pair_terms(normalize(st.img[tgt:tgt + 1]), normalize(st.img[src:src + 1]), st.depth[tgt:tgt + 1],
                       st.depth[src:src + 1], st.relative_pose(src=src, tgt=tgt), st.K, cfg)
    kept = {"valid": float(p.warp.valid.mean()), "auto_mask": float(p.auto_mask.mean()),
            "loss": float(p.mask.mean()), "self_mask": float(losses.masked_mean(p.self_mask, p.warp.valid))}
    static = bool(np.allclose(seq.T_w_c[tgt], seq.T_w_c[src]))
    return MaskView(_np(p.warp.valid), _np(p.auto_mask), _np(p.self_mask), _np(p.diff_depth),
                    _np(st.motion[tgt:tgt + 1]), _np(p.photo_map.mean(1, keepdim=True)), kept, static)


@dataclass(frozen=True, eq=False)
class LossView:
    """Unweighted loss terms of a snippet and their weighted contributions to Eq. 1.

    terms: {"photo", "smooth", "geometry"} as computed; weights: the three weights;
    contributions: weight · term per name; total: their sum.
    """
    terms: dict
    weights: dict
    contributions: dict
    total: float


def snippet_terms(seq, tgt: int = 1, depth_scale: float = 1.05, profile: str = "clean") -> dict:
    """Unweighted photo / smooth / geometry terms on the snippet (tgt−1, tgt, tgt+1) of ``seq``
    with GT poses, GT target depth and both source depths scaled by ``depth_scale`` (a
    slightly wrong, scale-inconsistent depth that L_G penalises)."""
    if not 1 <= tgt <= len(seq) - 2:
        raise ValueError(f"tgt: expected a frame in [1, {len(seq) - 2}] with a frame on each side, got {tgt!r}")
    if not depth_scale > 0:
        raise ValueError(f"depth_scale: expected a number > 0, got {depth_scale!r}")
    st, srcs = sequence_tensors(seq), (tgt - 1, tgt + 1)
    one = lambda x, i: x[i:i + 1]  # noqa: E731  (1,·,H,W)
    with torch.no_grad():
        t = snippet_loss(normalize(one(st.img, tgt)), [normalize(one(st.img, s)) for s in srcs],
                         one(st.depth, tgt), [one(st.depth, s) * depth_scale for s in srcs],
                         [st.relative_pose(src=s, tgt=tgt) for s in srcs],
                         [st.relative_pose(src=tgt, tgt=s) for s in srcs], st.K, LossConfig(profile=profile))
    return {k: float(getattr(t, k)) for k in TERMS}


def weigh_terms(terms: dict, w_photo: float = 1.0, w_smooth: float = 0.1, w_geometry: float = 0.5) -> LossView:
    """Eq. 1: ``total = w_photo·photo + w_smooth·smooth + w_geometry·geometry``."""
    weights = {"photo": w_photo, "smooth": w_smooth, "geometry": w_geometry}
    for k, w in weights.items():
        if not isinstance(w, (int, float)) or w < 0:
            raise ValueError(f"w_{k}: expected a number >= 0, got {w!r}")
        if k not in terms:
            raise ValueError(f"terms: expected a value for {k!r}, got keys {sorted(terms)}")
    contributions = {k: float(weights[k] * terms[k]) for k in TERMS}
    return LossView(dict(terms), weights, contributions, float(sum(contributions.values())))
