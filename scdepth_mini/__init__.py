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
    depth_inconsistency, masked_mean, ncc_loss_map, photometric_map, smoothness_loss,
    ssim_loss_map,
)
from scdepth_mini.masks import auto_mask, self_discovered_mask
from scdepth_mini.objective import LossConfig, LossTerms, PairTerms, pair_terms, snippet_loss
from scdepth_mini.warp import WarpResult, inverse_warp, uv_to_grid

__version__ = "0.1.0"
