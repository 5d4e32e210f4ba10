"""Evaluation metrics (layer 2): depth errors and registration (trajectory metrics follow)."""
from scdepth_mini.metrics.depth import (
    DepthErrors, ScaleConsistency, crop_box, depth_errors, resize_pred, scale_consistency,
    valid_mask,
)
from scdepth_mini.metrics.registration import (
    RegistrationResult, backproject, depth_consistency, registration_metrics,
)

__all__ = [
    "DepthErrors", "ScaleConsistency", "crop_box", "depth_errors", "resize_pred",
    "scale_consistency", "valid_mask",
    "RegistrationResult", "backproject", "depth_consistency", "registration_metrics",
]
