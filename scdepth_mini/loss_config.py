"""The objective's switches and weights (layer 2): ``LossConfig`` and the paper's ablation rows.

``LossConfig`` holds every weight and switch of :func:`scdepth_mini.objective.snippet_loss`
(``LossConfig.official()``: the authors' release), each field checked on construction;
``TABLE2_VARIANTS`` the paper's Table 2 rows as changes to it. ``scdepth_mini.objective``
re-exports both.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from scdepth_mini import geometry, losses, validate, warp


@dataclass(frozen=True)
class LossConfig:
    """Switches and weights of the objective. ``LossConfig.official()`` = the authors' release."""
    w_photo: float = 1.0          # α of Eq. 1
    w_smooth: float = 0.1         # β of Eq. 1
    w_geometry: float = 0.5       # γ of Eq. 1 (0 turns L_G off; it is still reported)
    use_ssim: bool = True         # mix a structural term into the photometric error (Eq. 2)
    structure: str = "ssim"       # that term: "ssim" (paper) or "ncc" (ablation)
    ssim_weight: float = 0.85     # 1 − λ of Eq. 2
    use_self_mask: bool = True    # weight the photometric map by M_s = 1 − D_diff (Eq. 9)
    use_auto_mask: bool = True    # drop pixels where not moving explains better (Eq. 8)
    num_scales: int = 1           # depth scales used (coarser ones upsampled, nearest, unless pyramid)
    pyramid: bool = False         # NOT the release: coarser scales compared at their own size
                                  # (images area-downsampled, K scaled; SfMLearner's multi-scale)
    padding_mode: str = "zeros"   # grid_sample padding: "zeros" or "border"
    profile: str = "clean"        # "clean" or "official" (DESIGN.md's profile table)
    min_valid: "float | None" = None  # masked-mean guard; None = 0 (clean) / 10000 (official)
    w_pose_cycle: float = 0.0     # NOT in the paper: weight of the pose-cycle term (0 = off)
    floating_margin: "float | None" = None  # NOT in the paper: drop floating pixels (masks.floating_mask; None = off)
    w_contact: float = 0.0        # NOT in the paper: weight of the ground-contact term (losses.ground_contact_loss;
                                  # needs floating_margin, its margin; 0 = off)

    def __post_init__(self):
        for name in ("w_photo", "w_smooth", "w_geometry", "ssim_weight", "w_pose_cycle", "w_contact"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ValueError(f"LossConfig.{name}: expected a finite number ≥ 0, got {value!r}")
        if not 0 <= self.ssim_weight <= 1:
            raise ValueError(f"LossConfig.ssim_weight: expected a value in [0, 1], got {self.ssim_weight}")
        validate.choice("LossConfig.structure", self.structure, losses.STRUCTURES)
        validate.choice("LossConfig.padding_mode", self.padding_mode, warp.PADDING_MODES)
        validate.choice("LossConfig.profile", self.profile, geometry.PROFILES)
        if not isinstance(self.num_scales, int) or self.num_scales < 1:
            raise ValueError(f"LossConfig.num_scales: expected an int ≥ 1, got {self.num_scales!r}")
        if self.floating_margin is not None:
            validate.positive_number("LossConfig.floating_margin", self.floating_margin, " or None (off)")
        elif self.w_contact:
            raise ValueError(f"LossConfig.w_contact: the ground-contact term needs floating_margin (its margin), "
                             f"got w_contact {self.w_contact} with floating_margin None")

    @classmethod
    def official(cls, **overrides) -> "LossConfig":
        """The release's settings: official profile, weights 1 / 0.1 / 0.5, both masks, SSIM."""
        return cls(**{"profile": "official", **overrides})

    @property
    def min_count(self) -> float:
        """Masked means are 0 unless the channel-expanded mask sum exceeds this."""
        if self.min_valid is not None:
            return self.min_valid
        return 10000 if self.profile == "official" else 0

    def term_weights(self) -> dict:
        """Each term of ``LossTerms`` with the weight it enters ``total`` by: {"photo", "geometry",
        "smooth", "pose_cycle", "contact"} -> float (snippet_loss's sum)."""
        return {"photo": self.w_photo, "geometry": self.w_geometry, "smooth": self.w_smooth,
                "pose_cycle": self.w_pose_cycle, "contact": self.w_contact}

    def with_(self, **changes) -> "LossConfig":
        """A copy with some fields changed (the ablation switches)."""
        return replace(self, **changes)


# The paper's Table 2 rows (and its two other ablations) as LossConfig changes; baseline =
# photometric + smoothness. M_s is never used without L_G: it is derived from L_G's D_diff,
# and without L_G the photometric term falls by making depths inconsistent (M_s → 0).
TABLE2_VARIANTS: dict[str, dict] = {
    "baseline": dict(w_geometry=0.0, use_self_mask=False, use_auto_mask=False),
    "+L_G": dict(use_self_mask=False, use_auto_mask=False),
    "+L_G+M_s": dict(use_auto_mask=False),
    "+L_G+M_a": dict(use_self_mask=False),
    "full": dict(),
    "full, NCC": dict(structure="ncc"),
    "full, multi-scale": dict(num_scales=4),
}
