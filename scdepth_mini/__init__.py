"""scdepth_mini: a small, faithful PyTorch re-implementation of SC-Depth (IJCV 2021).

The names below are the stable, notebook-facing API (re-exports only). Conventions
(shapes, camera frames, ``T_a_b``) are written once in :mod:`scdepth_mini.geometry`.
"""
from scdepth_mini.geometry import (
    as_matrix, axis_angle_to_mat, crop_intrinsics, euler_to_mat, flip_intrinsics,
    inverse_pose, mat_to_euler, mat_to_pose_vec, pixel_grid, pose_vec_to_mat, project,
    scale_intrinsics, transform, unproject,
)
from scdepth_mini.losses import (
    depth_inconsistency, ground_contact_loss, masked_mean, ncc_loss_map, photometric_map, smoothness_loss,
    ssim_loss_map,
)
from scdepth_mini.masks import auto_mask, floating_mask, floating_pixels, self_discovered_mask
from scdepth_mini.objective import TABLE2_VARIANTS, LossConfig, LossTerms, PairTerms, pair_terms, snippet_loss
from scdepth_mini.warp import WarpResult, inverse_warp, uv_to_grid

__version__ = "0.1.0"

# Heavier parts (OpenCV, scikit-image, the networks) load on first use, so that
# ``import scdepth_mini`` stays quick: ``scdepth_mini.run_slam`` imports slam.system then.
_LAZY = {
    "PseudoRGBDSLAM": "scdepth_mini.slam.system", "SlamResult": "scdepth_mini.slam.system",
    "run_slam": "scdepth_mini.slam.system", "TrackerConfig": "scdepth_mini.slam.tracking",
    "MonoVO": "scdepth_mini.slam.mono_vo", "run_mono_vo": "scdepth_mini.slam.mono_vo",
    "TSDFVolume": "scdepth_mini.fusion", "Mesh": "scdepth_mini.fusion", "fuse": "scdepth_mini.fusion",
    "frustum_bounds": "scdepth_mini.fusion", "write_ply": "scdepth_mini.fusion", "read_ply": "scdepth_mini.fusion",
    "run_scene": "scdepth_mini.pseudo_rgbd", "network_video": "scdepth_mini.pseudo_rgbd",
    "render_sequence": "scdepth_mini.data", "DepthNet": "scdepth_mini.models", "PoseNet": "scdepth_mini.models",
    "depth_errors": "scdepth_mini.metrics", "ate": "scdepth_mini.metrics.trajectory",
    "umeyama_alignment": "scdepth_mini.metrics.trajectory", "rpe": "scdepth_mini.metrics.trajectory",
    "kitti_odometry_errors": "scdepth_mini.metrics.odometry", "registration_metrics": "scdepth_mini.metrics",
    "TrainConfig": "scdepth_mini.train", "load_checkpoint": "scdepth_mini.train",
    "predict_depths": "scdepth_mini.inference", "predict_relative_poses": "scdepth_mini.inference",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'scdepth_mini' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_LAZY))
