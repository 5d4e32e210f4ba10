"""The two masks of SC-Depth (layer 1: imports ``validate`` and ``geometry``).

* Self-discovered mask M_s = 1 − D_diff (Eq. 7): soft weights in [0, 1] that are low where
  the two depth maps disagree (moving objects, occlusions).
* Auto-mask M_a (Eq. 8, from Monodepth2): keeps a pixel only when warping explains it
  better than not moving at all, which removes static-camera frames and objects that move
  with the camera.

And one that is NOT in the paper: the floating mask (:func:`floating_mask`), which drops
the pixels of an object predicted nearer than the ground beneath it, the signature of a car
driving towards the camera (the loss's own minimum puts it at c/(c+v) of its depth);
:func:`floating_pixels` also gives the ground beneath each pixel, which the ground-contact term
(``losses.ground_contact_loss``) pulls floating pixels onto.
"""
from __future__ import annotations

import torch

from scdepth_mini import geometry, validate


def self_discovered_mask(diff_depth: torch.Tensor) -> torch.Tensor:
    """M_s (B,1,H,W) = 1 − D_diff, from the depth inconsistency map (B,1,H,W) in [0, 1].

    Not detached, as in the authors' release: the photometric loss weighted by M_s also
    pushes D_diff up where the photometric error is large.
    """
    validate.tensor("diff_depth", diff_depth, (None, 1, None, None))
    return 1 - diff_depth


def auto_mask(img_tgt: torch.Tensor, img_src: torch.Tensor, img_warped: torch.Tensor) -> torch.Tensor:
    """M_a (B,1,H,W) float in {0, 1}: 1 where the warp's L1 error beats the identity's.

    Args: img_tgt, img_src, img_warped (B,C,H,W) in the same colour space (the release uses
        the normalised images). Errors are channel means; the warp error is clamped to
        [0, 1] first and the identity error is not, exactly as the release computes them.
    Per directed pair (no minimum over sources). The comparison carries no gradient.
    """
    sizes = validate.tensor("img_tgt", img_tgt, ("B", "C", "H", "W"))
    dims = (sizes["B"], sizes["C"], sizes["H"], sizes["W"])
    validate.tensor("img_src", img_src, dims)
    validate.tensor("img_warped", img_warped, dims)
    warp_err = (img_tgt - img_warped).abs().clamp(0, 1).mean(1, keepdim=True)
    identity_err = (img_tgt - img_src).abs().mean(1, keepdim=True)
    return (warp_err < identity_err).to(img_tgt.dtype)


def floating_mask(depth: torch.Tensor, K: torch.Tensor, margin: float) -> torch.Tensor:
    """(B,1,H,W) float in {0, 1}: 0 where a pixel below the horizon "floats", else 1 (NOT in the paper).

    A pixel floats when it lies below the horizon row (y > c_y of its image's K) and its depth is
    nearer, by more than ``margin`` in log depth, than the farthest pixel beneath it in its column.
    With an upright camera, nothing standing on the ground does that below the horizon (the ground
    recedes upwards, upright faces keep their depth, tops of objects recede), so static streets give
    none; an object the loss puts too near (an oncoming car at c/(c+v) of its depth) floats above the
    road at its foot. Overhangs lower than the camera (a table, a truck's bed) also float.

    Args: depth (B,1,H,W) > 0, the frame's predicted depth; K (B,3,3) or (3,3) its intrinsics at
        that size (pixels); margin > 0 (0.15: 16 % nearer). No gradient flows through the mask.
    """
    floats, _ = floating_pixels(depth, K, margin)
    return (~floats).to(depth.dtype)


def floating_pixels(depth: torch.Tensor, K: torch.Tensor, margin: float) -> "tuple[torch.Tensor, torch.Tensor]":
    """(floats, beneath), both (B,1,H,W) and detached: ``floats`` bool, True where a pixel floats
    (:func:`floating_mask`'s 0s); ``beneath`` the log of the farthest depth strictly beneath each
    pixel in its column (−inf on the bottom row): the ground a floating pixel should stand on.
    Arguments as :func:`floating_mask`'s."""
    sizes = validate.tensor("depth", depth, ("B", 1, "H", "W"))
    K = geometry.intrinsics(K, sizes["B"])  # (B,3,3)
    validate.positive_number("margin", margin, " (log depth)")
    log_d = depth.detach().clamp(min=1e-12).log()
    farthest = torch.cummax(log_d.flip(2), dim=2).values.flip(2)  # over this row and every row beneath
    beneath = torch.cat([farthest[:, :, 1:], torch.full_like(farthest[:, :, :1], -torch.inf)], 2)
    cy = K[:, 1, 2].to(depth.dtype).reshape(-1, 1, 1, 1)
    rows = torch.arange(sizes["H"], device=depth.device, dtype=depth.dtype).reshape(1, 1, -1, 1)
    return (log_d < beneath - margin) & (rows > cy), beneath
