"""Which surface each pixel of a rendered corridor video shows, and a video's AbsRel cut by surface.

``surface_labels`` casts the rays of a rendered ``Sequence`` again (the same layout, poses and
movers as ``render_sequence``) and names what each pixel hits: the road, the sky, the right
(inner) or left (outer) wall, a building, a parked car or the moving car. ``surface_split``
then cuts the paper-protocol AbsRel (per-frame median scaling) into one part per surface,
parts that add up to it, as ``heldout.error_split`` does by depth range. A diagnostic of the
long benchmarks (book chapter 9: where self-supervision loses against the true depth).
"""
from __future__ import annotations

import numpy as np

SURFACES = ("road", "sky", "right wall", "left wall", "building", "parked car", "mover")
CAR_HALF_HEIGHT = 1.2  # m: the corridor's parked cars are at most 0.8 m half-high, its buildings at least 1.5


def _kind(prim) -> int:
    """Index into SURFACES of one static corridor primitive (raycast's Plane, Cylinder or Box)."""
    from scdepth_mini.data.raycast import Box, Cylinder, Plane
    if isinstance(prim, Plane):
        return 0 if prim.normal_w[1] < 0 else 1  # the road faces up (-y), the sky down
    if isinstance(prim, Cylinder):
        return 3 if prim.inside else 2  # the camera is inside the outer (left) wall
    if isinstance(prim, Box):
        return 4 if prim.half[1] > CAR_HALF_HEIGHT else 5
    raise ValueError(f"surface_labels: no corridor surface kind for a {type(prim).__name__}")


def surface_labels(seq) -> np.ndarray:
    """(N,H,W) int8 index into SURFACES of what each pixel of the corridor Sequence ``seq`` shows
    (its rays cast again through ``seq.T_w_c`` and ``seq.K`` against the layout of ``seq.seed``
    with ``seq.params``' movers; the mover's label is ``seq.motion_masks``)."""
    from scdepth_mini.data.raycast import cast, screen_windows
    from scdepth_mini.data.scenes import build_layout
    from scdepth_mini.data.synthetic import pixel_rays
    if seq.scene != "corridor":
        raise ValueError(f"surface_labels: seq: expected a corridor Sequence, got scene {seq.scene!r}")
    static, movers = build_layout("corridor", seq.seed, seq.params["num_moving"], seq.params["object_speed"])
    kinds = np.array([_kind(p) for p in static] + [SURFACES.index("mover")], np.int8)
    n, h, w = seq.depths.shape
    rays, out = pixel_rays(seq.K, h, w), np.empty((n, h, w), np.int8)
    for i, T_w_c in enumerate(seq.T_w_c):
        prims = static + [m.place(i) for m in movers]
        dirs = rays @ T_w_c[:3, :3].T.astype(np.float32)
        _, idx = cast(prims, T_w_c[:3, 3].copy(), dirs, screen_windows(prims, np.linalg.inv(T_w_c), seq.K, h, w))
        out[i] = kinds[np.minimum(idx, len(static))]
    return out


def surface_split(pred, seq, labels: "np.ndarray | None" = None, dataset: str = "kitti") -> list:
    """The video ``seq``'s paper-protocol AbsRel cut by surface: parts that add up to it.

    pred: (N,1,h,w) predicted depth (resized as ``depth_errors`` does); labels: (N,H,W) from
    :func:`surface_labels` (computed when None). Returns, for each surface with valid pixels,
    {"surface", "pixels" (its fraction of the valid pixels), "part" (its share of the AbsRel, a mean
    over frames of its |rel| sum / the frame's valid pixels), "abs_rel" (its own mean |rel|),
    "log_bias" (its mean log(D̂·s/D); > 0: too far), "a1_fail" (its fraction failing δ < 1.25)}.
    """
    from heldout import region_split  # benchmarks/heldout.py: the split by depth range is the same sum
    labels = surface_labels(seq) if labels is None else labels
    _, parts = region_split("surface_split", pred, seq.depths, labels, SURFACES, dataset)
    return [{"surface": p.pop("region"), **p} for p in parts if p["pixels"] > 0]


def depth_floor_share(pred, mask: np.ndarray) -> float:
    """Fraction of the pixels in ``mask`` (N,H,W) bool where DepthNet's depth ``pred`` (N,1,H,W) of
    the mask's size sits at its least value 1/(α+β) (within 0.1 %): pixels it cannot bring nearer."""
    import torch
    from scdepth_mini.models.depth_net import DISP_ALPHA, DISP_BETA
    pred = torch.as_tensor(pred)[:, 0].numpy()
    if pred.shape != np.shape(mask):
        raise ValueError(f"depth_floor_share: expected pred (N,1,H,W) and mask (N,H,W) of one size, "
                         f"got {tuple(torch.as_tensor(pred).shape)} and {np.shape(mask)}")
    return float((pred[np.asarray(mask, bool)] <= 1.001 / (DISP_ALPHA + DISP_BETA)).mean())
