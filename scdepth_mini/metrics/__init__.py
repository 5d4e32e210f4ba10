"""Evaluation metrics (layer 2): depth errors, registration and trajectory errors."""
from scdepth_mini.metrics.depth import (
    DepthErrorSum, DepthErrors, ScaleConsistency, crop_box, depth_errors, resize_pred, scale_consistency,
    valid_mask,
)
from scdepth_mini.metrics.registration import (
    RegistrationResult, backproject, depth_consistency, registration_metrics,
)
from scdepth_mini.metrics.trajectory import (
    ATEResult, RPEResult, ate, ate_result, rpe, umeyama_alignment,
)
from scdepth_mini.metrics.odometry import (
    KittiErrors, SnippetPoseError, kitti_odometry_errors, snippet_pose_error,
)
from scdepth_mini.metrics.trajectory_io import Trajectory, read_trajectory, write_trajectory

__all__ = [
    "DepthErrorSum", "DepthErrors", "ScaleConsistency", "crop_box", "depth_errors", "resize_pred",
    "scale_consistency", "valid_mask",
    "RegistrationResult", "backproject", "depth_consistency", "registration_metrics",
    "ATEResult", "RPEResult", "ate", "ate_result", "rpe", "umeyama_alignment",
    "KittiErrors", "SnippetPoseError", "kitti_odometry_errors", "snippet_pose_error",
    "Trajectory", "read_trajectory", "write_trajectory",
]
