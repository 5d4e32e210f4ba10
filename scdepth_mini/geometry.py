"""Pinhole geometry and rigid transforms (layer 0: imports only torch and ``validate``).

Conventions, decided once for the whole project:

* Camera frame: OpenCV, x right, y down, z forward. Depth is z-depth (along the optical
  axis), in metres, > 0. Shapes: image (B,3,H,W), depth (B,1,H,W), K (B,3,3) pixels.
* Pixel coordinates ``uv`` (B,2,H,W): u = column, v = row, pixel centres at integers.
* Rigid transforms ``T_a_b`` (B,4,4) map points of frame b into frame a:
  ``X_a = T_a_b @ X_b``; subscripts cancel, ``T_a_c = T_a_b @ T_b_c``. Trajectories are
  camera-to-world ``T_w_c``. For a target and a source view,
  ``T_src_tgt = inverse_pose(T_w_src) @ T_w_tgt`` moves target points into the source.
* Pose vectors ``pose_vec`` (B,6) = ``[tx, ty, tz, rx, ry, rz]``: translation in metres,
  Euler angles in radians with ``R = Rx(rx) @ Ry(ry) @ Rz(rz)`` (the authors' convention),
  or an axis-angle vector with ``rotation="axis_angle"``. PoseNet(img_tgt, img_src)
  predicts the pose vector of ``T_src_tgt``.
"""
from __future__ import annotations

import torch

from scdepth_mini import validate

ROTATIONS = ("euler", "axis_angle")
PROFILES = ("clean", "official")


def pixel_grid(batch: int, height: int, width: int, device=None, dtype=torch.float32) -> torch.Tensor:
    """Pixel-centre coordinates (B,2,H,W): channel 0 is u (column), channel 1 is v (row)."""
    v, u = torch.meshgrid(torch.arange(height, device=device, dtype=dtype),
                          torch.arange(width, device=device, dtype=dtype), indexing="ij")
    return torch.stack([u, v]).unsqueeze(0).expand(batch, 2, height, width)


def intrinsics(K: torch.Tensor, batch: int, name: str = "K") -> torch.Tensor:
    """Return K as (B,3,3), accepting (3,3) (shared by the batch) or (B,3,3)."""
    if isinstance(K, torch.Tensor) and K.dim() == 2:
        validate.tensor(name, K, (3, 3))
        return K.unsqueeze(0).expand(batch, 3, 3)
    validate.tensor(name, K, (None, 3, 3))
    validate.same_size(name, K.shape[0], batch, "batch size", "the image batch")
    return K


def unproject(depth: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """Back-project every pixel to 3-D: ``pts = depth · K⁻¹ [u, v, 1]ᵀ``.

    Args: depth (B,1,H,W) z-depth > 0; K (B,3,3) or (3,3).
    Returns: pts (B,3,H,W), points in the camera frame of ``depth``.
    """
    validate.tensor("depth", depth, (None, 1, None, None))
    b, _, h, w = depth.shape
    K = intrinsics(K, b)
    validate.same_kind("depth", depth, K=K)
    ones = torch.ones(b, 1, h, w, device=depth.device, dtype=depth.dtype)
    pix = torch.cat([pixel_grid(b, h, w, depth.device, depth.dtype), ones], 1).reshape(b, 3, h * w)
    rays = (torch.linalg.inv(K) @ pix).reshape(b, 3, h, w)  # (B,3,H,W), z = 1
    return rays * depth


def transform(T_b_a: torch.Tensor, pts_a: torch.Tensor) -> torch.Tensor:
    """Move points of frame a into frame b: ``X_b = R X_a + t``.

    Args: T_b_a (B,4,4) or (B,3,4); pts_a (B,3,H,W) or (B,3,N).
    Returns: pts_b with the shape of ``pts_a``.
    """
    T = as_matrix(T_b_a, "T_b_a")
    flat = pts_a.reshape(pts_a.shape[0], 3, -1)
    return (T[:, :3, :3] @ flat + T[:, :3, 3:]).reshape(pts_a.shape)


def project(pts: torch.Tensor, K: torch.Tensor, T: "torch.Tensor | None" = None,
            min_depth: float = 1e-3) -> tuple[torch.Tensor, torch.Tensor]:
    """Project camera-frame points to pixels.

    Args:
        pts: (B,3,H,W) points in frame a.
        K: (B,3,3) or (3,3) intrinsics of the camera we project into.
        T: optional (B,4,4)/(B,3,4) ``T_b_a``; points are moved into frame b first. The
            product is formed as ``(K R) X + K t`` (the order of the authors' code, so the
            official profile matches it to the last bit).
        min_depth: z is clamped to at least this before dividing (a point behind the
            camera lands far away instead of dividing by ~0).
    Returns: uv (B,2,H,W) pixel coordinates and z (B,1,H,W), the clamped z-depth.
    """
    validate.tensor("pts", pts, (None, 3, None, None))
    b, _, h, w = pts.shape
    K = intrinsics(K, b)
    validate.same_kind("pts", pts, K=K)
    flat = pts.reshape(b, 3, h * w)
    if T is None:
        p = K @ flat
    else:
        P = K @ as_matrix(T, "T")[:, :3, :]  # (B,3,4) camera-to-pixel projection
        p = P[:, :, :3] @ flat + P[:, :, 3:]
    z = p[:, 2].clamp(min=min_depth)
    uv = torch.stack([p[:, 0] / z, p[:, 1] / z], 1)
    return uv.reshape(b, 2, h, w), z.reshape(b, 1, h, w)


def reproject(depth: torch.Tensor, K: torch.Tensor, T_src_tgt: torch.Tensor, profile: str = "clean",
              min_depth: float = 1e-3) -> tuple[torch.Tensor, torch.Tensor]:
    """Where every target pixel lands in the source camera, and at which depth.

    Args:
        depth: (B,1,H,W) target z-depth > 0; K: (B,3,3) or (3,3) (shared by both views);
        T_src_tgt: (B,4,4), (B,3,4) or (B,6) target → source.
        profile: the arithmetic order. "official" = the release: ``K⁻¹[u,v,1]·d``, then
            ``(K R) X + K t`` and a division by the clamped z. "clean" = the same quantity
            in flow form, ``uv + K₂ₓ₂ (q/q_z − ray)`` with ``ray = K⁻¹[u,v,1]`` and
            ``q = R ray + t/d``: mathematically equal, and exactly ``uv`` for the identity
            pose (every rounding step then multiplies by 1 or adds 0).
        min_depth: the source z is clamped to at least this (points behind the camera).
    Returns: uv_src (B,2,H,W) in source pixels and z_src (B,1,H,W) (paper D_b^a), clamped.
    """
    validate.choice("profile", profile, PROFILES)
    if profile == "official":
        return project(unproject(depth, K), K, T_src_tgt, min_depth)
    validate.tensor("depth", depth, (None, 1, None, None))
    b, _, h, w = depth.shape
    K = intrinsics(K, b)
    T = as_matrix(T_src_tgt, "T_src_tgt")
    validate.same_kind("depth", depth, K=K, T_src_tgt=T)
    rays = unproject(torch.ones_like(depth), K).reshape(b, 3, h * w)  # (B,3,N), z = 1
    d = depth.reshape(b, 1, h * w)
    q = T[:, :3, :3] @ rays + T[:, :3, 3:] / d  # (B,3,N) = X_src / d
    qz = torch.maximum(q[:, 2:], min_depth / d)
    flow = K[:, :2, :2] @ (q[:, :2] / qz - rays[:, :2])  # (B,2,N) pixels
    uv = pixel_grid(b, h, w, depth.device, depth.dtype).reshape(b, 2, h * w)
    return (uv + flow).reshape(b, 2, h, w), (qz * d).reshape(b, 1, h, w)


def _axis_rotations(angles: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Rx, Ry, Rz (each (B,3,3)) for Euler angles (B,3) = (rx, ry, rz)."""
    c, s = torch.cos(angles), torch.sin(angles)
    one, zero = torch.ones_like(c[:, 0]), torch.zeros_like(c[:, 0])
    def mat(*rows):
        return torch.stack([torch.stack(r, -1) for r in rows], -2)
    rx = mat((one, zero, zero), (zero, c[:, 0], -s[:, 0]), (zero, s[:, 0], c[:, 0]))
    ry = mat((c[:, 1], zero, s[:, 1]), (zero, one, zero), (-s[:, 1], zero, c[:, 1]))
    rz = mat((c[:, 2], -s[:, 2], zero), (s[:, 2], c[:, 2], zero), (zero, zero, one))
    return rx, ry, rz


def euler_to_mat(angles: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (B,3,3) ``R = Rx(rx) @ Ry(ry) @ Rz(rz)`` from angles (B,3), radians."""
    validate.tensor("angles", angles, (None, 3))
    rx, ry, rz = _axis_rotations(angles)
    return rx @ ry @ rz


def mat_to_euler(R: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`euler_to_mat` for |ry| < π/2: angles (B,3) from R (B,3,3)."""
    validate.tensor("R", R, (None, 3, 3))
    ry = torch.asin(R[:, 0, 2].clamp(-1.0, 1.0))
    rx = torch.atan2(-R[:, 1, 2], R[:, 2, 2])
    rz = torch.atan2(-R[:, 0, 1], R[:, 0, 0])
    return torch.stack([rx, ry, rz], -1)


def axis_angle_to_mat(vec: torch.Tensor) -> torch.Tensor:
    """Rodrigues' formula: rotation matrices (B,3,3) from axis-angle vectors (B,3), radians."""
    validate.tensor("vec", vec, (None, 3))
    theta2 = (vec * vec).sum(-1, keepdim=True)[..., None]  # (B,1,1)
    theta = theta2.clamp_min(1e-12).sqrt()
    small = theta2 < 1e-8  # Taylor expansions keep the result and its gradient finite at 0
    a = torch.where(small, 1 - theta2 / 6, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24, (1 - torch.cos(theta)) / theta2.clamp_min(1e-12))
    x, y, z = vec.unbind(-1)
    zero = torch.zeros_like(x)
    k = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(-1, 3, 3)
    eye = torch.eye(3, device=vec.device, dtype=vec.dtype).expand_as(k)
    return eye + a * k + b * (k @ k)


def pose_vec_to_mat(pose_vec: torch.Tensor, rotation: str = "euler") -> torch.Tensor:
    """Rigid transforms (B,4,4) from pose vectors (B,6) ``[tx,ty,tz, r1,r2,r3]``.

    ``rotation="euler"``: r = (rx, ry, rz) with R = Rx Ry Rz (official); ``"axis_angle"``:
    r is a rotation vector. PoseNet's output is the pose vector of ``T_src_tgt``.
    """
    validate.tensor("pose_vec", pose_vec, (None, 6))
    validate.choice("rotation", rotation, ROTATIONS)
    R = euler_to_mat(pose_vec[:, 3:]) if rotation == "euler" else axis_angle_to_mat(pose_vec[:, 3:])
    top = torch.cat([R, pose_vec[:, :3].unsqueeze(-1)], 2)  # (B,3,4)
    bottom = torch.zeros_like(top[:, :1]).index_fill(2, torch.tensor([3], device=top.device), 1.0)
    return torch.cat([top, bottom], 1)


def mat_to_pose_vec(T: torch.Tensor) -> torch.Tensor:
    """Euler pose vectors (B,6) from rigid transforms (B,4,4)/(B,3,4); inverse of pose_vec_to_mat."""
    T = as_matrix(T, "T")
    return torch.cat([T[:, :3, 3], mat_to_euler(T[:, :3, :3])], -1)


def as_matrix(pose: torch.Tensor, name: str = "pose", rotation: str = "euler") -> torch.Tensor:
    """Return a pose given as (B,6) vector, (B,3,4) or (B,4,4) matrix as a (B,4,4) matrix."""
    if not isinstance(pose, torch.Tensor) or pose.dim() not in (2, 3):
        shape = tuple(pose.shape) if isinstance(pose, torch.Tensor) else type(pose).__name__
        raise ValueError(f"{name}: expected a pose of shape (B,6), (B,3,4) or (B,4,4), got {shape}")
    if pose.dim() == 2:
        if pose.shape[1] != 6:
            raise ValueError(f"{name}: expected a pose of shape (B,6), (B,3,4) or (B,4,4), got {tuple(pose.shape)}")
        return pose_vec_to_mat(pose, rotation)
    if tuple(pose.shape[1:]) == (4, 4):
        return pose
    if tuple(pose.shape[1:]) != (3, 4):
        raise ValueError(f"{name}: expected a pose of shape (B,6), (B,3,4) or (B,4,4), got {tuple(pose.shape)}")
    validate.tensor(name, pose, (None, 3, 4))
    bottom = torch.zeros_like(pose[:, :1]).index_fill(2, torch.tensor([3], device=pose.device), 1.0)
    return torch.cat([pose, bottom], 1)


def inverse_pose(T: torch.Tensor) -> torch.Tensor:
    """Inverse of rigid transforms: ``T_b_a`` (B,4,4)/(B,3,4) → ``T_a_b`` (B,4,4), via Rᵀ, -Rᵀt."""
    T = as_matrix(T, "T")
    Rt = T[:, :3, :3].transpose(1, 2)
    out = torch.cat([Rt, -Rt @ T[:, :3, 3:]], 2)
    return as_matrix(out, "T")


def scale_intrinsics(K: torch.Tensor, sx: float, sy: float, profile: str = "clean") -> torch.Tensor:
    """Intrinsics (…,3,3) after resizing the image by (sx, sy).

    clean: exact for pixel centres at integers, ``cx' = (cx + 0.5)·sx − 0.5``;
    official: the authors' ``K[0] *= sx, K[1] *= sy`` (off by (s−1)/2 pixels).
    """
    validate.choice("profile", profile, PROFILES)
    out = K.clone()
    out[..., 0, :] = K[..., 0, :] * sx
    out[..., 1, :] = K[..., 1, :] * sy
    if profile == "clean":
        out[..., 0, 2] = (K[..., 0, 2] + 0.5) * sx - 0.5
        out[..., 1, 2] = (K[..., 1, 2] + 0.5) * sy - 0.5
    return out


def crop_intrinsics(K: torch.Tensor, left: float, top: float) -> torch.Tensor:
    """Intrinsics (…,3,3) after cropping ``left`` columns and ``top`` rows off the image."""
    out = K.clone()
    out[..., 0, 2] = K[..., 0, 2] - left
    out[..., 1, 2] = K[..., 1, 2] - top
    return out


def flip_intrinsics(K: torch.Tensor, width: int, profile: str = "clean") -> torch.Tensor:
    """Intrinsics (…,3,3) after a horizontal flip of a ``width``-pixel image.

    Pixel u maps to W−1−u, so the exact principal point is ``W − 1 − cx`` (clean);
    the authors' release uses ``W − cx`` (official).
    """
    validate.choice("profile", profile, PROFILES)
    out = K.clone()
    out[..., 0, 2] = (width - 1 if profile == "clean" else width) - K[..., 0, 2]
    return out
