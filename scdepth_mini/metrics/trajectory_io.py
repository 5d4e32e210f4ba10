"""Trajectory files: KITTI odometry and TUM RGB-D text formats.

- KITTI: one line per pose, the top 3×4 rows of T_w_c flattened row-major (12 numbers).
- TUM: ``timestamp tx ty tz qx qy qz qw`` per line (scalar-last quaternion); lines starting
  with ``#`` are comments. Quaternions are written with qw ≥ 0 (q and −q are one rotation).

Numbers are written with 17 significant digits, so a round trip is exact up to the
quaternion conversion (~1e-15).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from scdepth_mini import validate
from scdepth_mini.metrics.trajectory import as_poses

FORMATS = ("kitti", "tum")
_COLUMNS = {12: "kitti", 8: "tum"}


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A trajectory read from a file."""

    T_w_c: np.ndarray  # (N,4,4) float64 camera-to-world poses
    timestamps: "np.ndarray | None"  # (N,) float64 seconds (TUM), None for KITTI files
    fmt: str  # "kitti" or "tum"


def read_trajectory(path, fmt: "str | None" = None) -> Trajectory:
    """Read a KITTI or TUM trajectory file.

    Args:
        path: file path.
        fmt: "kitti", "tum" or None (inferred from the number of columns: 12 or 8).
    Returns: Trajectory(T_w_c (N,4,4), timestamps (N,) or None, fmt). The poses are not
        re-orthonormalised; the metrics check them (rotation tolerance 1e-6).
    """
    if fmt is not None:
        validate.choice("fmt", fmt, FORMATS)
    rows = np.loadtxt(Path(path), comments="#", ndmin=2, dtype=np.float64)
    if rows.size == 0:
        raise ValueError(f"path: expected at least one pose in {str(path)!r}, got an empty file")
    inferred = _COLUMNS.get(rows.shape[1])
    fmt = fmt or inferred
    want = {v: k for k, v in _COLUMNS.items()}
    if fmt is None or rows.shape[1] != want[fmt]:
        raise ValueError(f"path: expected {want.get(fmt, '12 (kitti) or 8 (tum)')} columns per "
                         f"line in {str(path)!r}, got {rows.shape[1]}")
    T = np.tile(np.eye(4), (len(rows), 1, 1))
    if fmt == "kitti":
        T[:, :3, :] = rows.reshape(-1, 3, 4)
        return Trajectory(T_w_c=T, timestamps=None, fmt=fmt)
    T[:, :3, 3] = rows[:, 1:4]
    T[:, :3, :3] = Rotation.from_quat(rows[:, 4:8]).as_matrix()  # (x,y,z,w), normalised
    return Trajectory(T_w_c=T, timestamps=rows[:, 0].copy(), fmt=fmt)


def write_trajectory(path, T_w_c, fmt: str = "kitti", timestamps=None) -> None:
    """Write camera-to-world poses as a KITTI or TUM file.

    Args:
        path: file path (overwritten).
        T_w_c: (N,4,4) or (N,3,4) rigid camera-to-world poses, numpy or torch.
        fmt: "kitti" or "tum".
        timestamps: (N,) seconds for TUM (default 0, 1, 2, ...); must be None for KITTI.
    """
    validate.choice("fmt", fmt, FORMATS)
    T = as_poses("T_w_c", T_w_c, min_len=1)
    if fmt == "kitti":
        if timestamps is not None:
            raise ValueError("timestamps: expected None for the KITTI format (it has no "
                             "timestamps), got values")
        np.savetxt(Path(path), T[:, :3, :].reshape(len(T), 12), fmt="%.17g")
        return
    stamps = np.arange(len(T), dtype=np.float64) if timestamps is None \
        else np.asarray(timestamps, dtype=np.float64).reshape(-1)
    validate.same_size("timestamps", len(stamps), len(T), "length", "T_w_c")
    if not np.isfinite(stamps).all():
        raise ValueError("timestamps: expected finite values, got NaN/inf")
    q = Rotation.from_matrix(T[:, :3, :3]).as_quat()  # (N,4) x, y, z, w
    q *= np.where(q[:, 3:] < 0, -1.0, 1.0)  # one sign convention: qw ≥ 0
    rows = np.concatenate([stamps[:, None], T[:, :3, 3], q], axis=1)
    np.savetxt(Path(path), rows, fmt="%.17g", header="timestamp tx ty tz qx qy qz qw")
