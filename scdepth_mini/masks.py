"""The two masks of SC-Depth (layer 1: imports only ``validate``).

* Self-discovered mask M_s = 1 − D_diff (Eq. 7): soft weights in [0, 1] that are low where
  the two depth maps disagree (moving objects, occlusions).
* Auto-mask M_a (Eq. 8, from Monodepth2): keeps a pixel only when warping explains it
  better than not moving at all, which removes static-camera frames and objects that move
  with the camera.
"""
from __future__ import annotations

import torch

from scdepth_mini import validate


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
