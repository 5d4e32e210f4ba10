"""Dense TSDF fusion of depth maps with known poses (REFERENCE_FACTS §11; numpy).

The volume is an axis-aligned grid in WORLD coordinates: voxel (i,j,k) has its centre at
``origin + (idx + 0.5) · voxel_size``. ``integrate`` moves the centres into the camera,
``X_c = T_c_w p`` (``T_c_w = inverse(T_w_c)``), skips z ≤ 0, reads the NEAREST pixel
(u = column, v = row, centres at integers), takes ``sdf = d(u,v) − z`` (z-depth along the
optical axis), and where ``d > 0`` and ``sdf > −trunc`` averages ``tsdf = min(1, sdf/trunc)``
into the voxel with weight +1 per observation (the colour too, same weights).

Only the voxels inside the frame's view frustum (up to its farthest depth + trunc) are
visited, in slabs of at most ``CHUNK_VOXELS``, so a frame costs time in proportion to the
frustum, not the volume. Memory is what the caller's volume size asks for: 8 bytes per
voxel (tsdf + weight float32), 20 with colour, refused above ``max_bytes`` (default
``DEFAULT_MAX_BYTES`` = 2 GiB) before anything is allocated. Speed (2 shared CPU cores):
about 50-90 ms per million voxels in the frustum; benchmarks/bench_fusion.py measures
~90 ms/frame in the corridor (0.2 m voxels, 15 m range) and ~180-300 ms/frame in the room
(0.03 m voxels, the whole 3.3 M-voxel room in view).
"""
from __future__ import annotations

import numpy as np
import torch

from scdepth_mini.fusion.mesh import Mesh, mesh_from_grid
from scdepth_mini.metrics.registration import backproject
from scdepth_mini.metrics.trajectory import as_poses

DEFAULT_MAX_BYTES = 2 * 1024 ** 3  # 2 GiB
DEFAULT_TRUNC_VOXELS = 4.0  # truncation distance when none is given, in voxels
CHUNK_VOXELS = 1 << 20  # voxels projected at once: bounds the temporary arrays of integrate


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name}: expected a finite number > 0, got {value!r}")
    return float(value)


def _vector3(name: str, x) -> np.ndarray:
    v = np.asarray(x, np.float64)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{name}: expected 3 finite numbers, got {v.tolist() if v.size <= 6 else v.shape}")
    return v


def check_intrinsics(K) -> np.ndarray:
    """K as float64 (3,3): finite, fx, fy > 0, last row [0, 0, 1]."""
    K = np.asarray(K.detach().cpu() if isinstance(K, torch.Tensor) else K, np.float64)
    if K.shape != (3, 3):
        raise ValueError(f"K: expected shape (3,3), got {K.shape}")
    if not np.isfinite(K).all() or K[0, 0] <= 0 or K[1, 1] <= 0 or K[1, 0] != 0 or not np.allclose(K[2], [0, 0, 1]):
        raise ValueError(f"K: expected finite pinhole intrinsics [[fx,s,cx],[0,fy,cy],[0,0,1]] with fx, fy > 0, got {K.tolist()}")
    return K


def check_depth(name: str, depth, num: "int | None" = None) -> np.ndarray:
    """Depth (H,W), or (num,H,W) when ``num`` is given, as float32: finite, ≥ 0 (0 = no measurement)."""
    d = np.asarray(depth.detach().cpu() if isinstance(depth, torch.Tensor) else depth)
    want = "(H,W)" if num is None else f"({num},H,W)"
    if d.dtype.kind not in "fiu" or d.ndim != (2 if num is None else 3) or (num is not None and len(d) != num):
        raise ValueError(f"{name}: expected a real array of shape {want}, got {d.dtype} {d.shape}")
    d = d.astype(np.float32, copy=False)
    if not np.isfinite(d).all():
        raise ValueError(f"{name}: expected finite depths (0 = no measurement), got "
                         f"{int((~np.isfinite(d)).sum())} non-finite values")
    if (d < 0).any():
        raise ValueError(f"{name}: expected depths ≥ 0 (0 = no measurement), got minimum {float(d.min()):.4g}")
    return d


def check_image(img, hw) -> np.ndarray:
    """RGB (H,W,3) uint8 for a depth map of size hw = (H, W), as float32."""
    if not isinstance(img, np.ndarray) or img.dtype != np.uint8 or img.shape != (*hw, 3):
        got = f"{img.dtype} {img.shape}" if isinstance(img, np.ndarray) else type(img).__name__
        raise ValueError(f"img: expected a uint8 numpy array of shape {(*hw, 3)}, got {got}")
    return img.astype(np.float32)


class TSDFVolume:
    """Truncated signed distance volume with colour (see the module docstring for the maths).

    Args:
        origin: (3,) world corner of voxel (0,0,0), metres.
        shape: (nx, ny, nz) voxels along world x, y, z.
        voxel_size: edge length, metres.
        trunc: truncation distance, metres (default ``DEFAULT_TRUNC_VOXELS`` voxels).
        max_bytes: refuse a volume whose arrays would exceed this (default 2 GiB).
        color: keep a per-voxel colour (then every ``integrate`` needs an image).
    Attributes: tsdf (nx,ny,nz) float32 in [-1, 1] (1 where never observed), weight
    (nx,ny,nz) float32 observation counts, color (nx,ny,nz,3) float32 RGB or None.
    """

    def __init__(self, origin, shape, voxel_size: float, trunc: "float | None" = None,
                 max_bytes: int = DEFAULT_MAX_BYTES, color: bool = True):
        self.origin = _vector3("origin", origin)
        if len(tuple(shape)) != 3 or any(isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2
                                         for n in shape):
            raise ValueError(f"shape: expected 3 integers ≥ 2 (voxels along x, y, z), got {tuple(shape)!r}")
        self.shape = tuple(int(n) for n in shape)
        self.voxel_size = _positive("voxel_size", voxel_size)
        self.trunc = DEFAULT_TRUNC_VOXELS * self.voxel_size if trunc is None else _positive("trunc", trunc)
        need = self.bytes_needed(self.shape, color)
        if need > _positive("max_bytes", max_bytes):
            raise ValueError(f"shape: a {self.shape[0]}x{self.shape[1]}x{self.shape[2]} volume needs "
                             f"{need / 2**20:.1f} MiB, over max_bytes = {max_bytes / 2**20:.1f} MiB; "
                             f"use a larger voxel_size, smaller bounds or a larger max_bytes")
        self.tsdf = np.ones(self.shape, np.float32)
        self.weight = np.zeros(self.shape, np.float32)
        self.color = np.zeros(self.shape + (3,), np.float32) if color else None

    @staticmethod
    def bytes_needed(shape, color: bool = True) -> int:
        """Bytes of the arrays of a volume of ``shape``: 8 per voxel, 20 with colour."""
        return int(np.prod(shape, dtype=np.int64)) * (20 if color else 8)

    @classmethod
    def from_bounds(cls, lo, hi, voxel_size: float, **kwargs) -> "TSDFVolume":
        """The volume covering the world box [lo, hi] (3,) metres; other arguments as ``TSDFVolume``."""
        lo, hi = _vector3("lo", lo), _vector3("hi", hi)
        if not (hi > lo).all():
            raise ValueError(f"hi: expected every coordinate > lo = {lo.tolist()}, got {hi.tolist()}")
        voxel = _positive("voxel_size", voxel_size)
        shape = np.maximum(np.ceil((hi - lo) / voxel - 1e-9), 2).astype(np.int64)
        return cls(lo, tuple(shape), voxel, **kwargs)

    @property
    def num_observed(self) -> int:
        """Voxels with weight > 0."""
        return int(np.count_nonzero(self.weight))

    def integrate(self, depth, img, K, T_w_c, max_depth: "float | None" = None) -> None:
        """Fuse one frame: depth (H,W) z-depth metres (0 = none), img (H,W,3) uint8 RGB (None
        only without colour), K (3,3) pixels, T_w_c (4,4) camera-to-world. Depths beyond
        ``max_depth`` (metres) are ignored."""
        d = check_depth("depth", depth)
        rgb = None
        if self.color is not None:
            if img is None:
                raise ValueError("img: expected a (H,W,3) uint8 image: this volume keeps colour (color=True)")
            rgb = check_image(img, d.shape)
        elif img is not None:
            raise ValueError("img: expected None: this volume was made with color=False")
        K = check_intrinsics(K)
        T_c_w = np.linalg.inv(as_poses("T_w_c", np.asarray(T_w_c, np.float64)[None], min_len=1)[0])
        if max_depth is not None:
            d = np.where(d <= _positive("max_depth", max_depth), d, np.float32(0))
        if not (d > 0).any():
            return
        block = self._frustum_block(K, T_c_w, d.shape, float(d.max()) + self.trunc)
        if block is None:
            return
        (i0, i1), (j0, j1), (k0, k1) = block
        step = max(1, CHUNK_VOXELS // ((j1 - j0) * (k1 - k0)))  # x-slabs of at most CHUNK_VOXELS
        for a in range(i0, i1, step):
            self._integrate_block((slice(a, min(a + step, i1)), slice(j0, j1), slice(k0, k1)), d, rgb, K, T_c_w)

    def _frustum_block(self, K, T_c_w, hw, z_far):
        """Voxel index ranges [(i0,i1), (j0,j1), (k0,k1)] of the AABB of the frame's frustum up
        to z_far (pixel edges -0.5 .. W-0.5), or None when it misses the volume."""
        h, w = hw
        corners = np.array([[u, v, 1.0] for u in (-0.5, w - 0.5) for v in (-0.5, h - 0.5)]).T  # (3,4)
        rays = np.linalg.solve(K, corners) * z_far  # (3,4) camera frame, z = z_far
        T_w_c = np.linalg.inv(T_c_w)
        pts = np.concatenate([np.zeros((3, 1)), rays], 1)  # (3,5) apex + far corners
        pts_w = T_w_c[:3, :3] @ pts + T_w_c[:3, 3:]
        lo = np.floor((pts_w.min(1) - self.origin) / self.voxel_size - 0.5).astype(np.int64) - 1
        hi = np.ceil((pts_w.max(1) - self.origin) / self.voxel_size - 0.5).astype(np.int64) + 2
        lo, hi = np.maximum(lo, 0), np.minimum(hi, self.shape)
        if (hi <= lo).any():
            return None
        return list(zip(lo.tolist(), hi.tolist()))

    def _integrate_block(self, sl, d, rgb, K, T_c_w) -> None:
        """Update the voxels of the index slices ``sl`` (3 slices) from depth d (H,W)."""
        axes = [(self.origin[n] + (np.arange(s.start, s.stop) + 0.5) * self.voxel_size) for n, s in enumerate(sl)]
        x, y, z = np.meshgrid(*axes, indexing="ij")  # (bx,by,bz) world voxel centres
        R, t = T_c_w[:3, :3], T_c_w[:3, 3]
        xc, yc, zc = (R[r, 0] * x + R[r, 1] * y + R[r, 2] * z + t[r] for r in range(3))  # camera frame
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.floor((K[0, 0] * xc + K[0, 1] * yc) / zc + K[0, 2] + 0.5)  # nearest pixel column
            v = np.floor(K[1, 1] * yc / zc + K[1, 2] + 0.5)
        h, w = d.shape
        sel = np.flatnonzero((zc > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h))
        pix = v.ravel()[sel].astype(np.int64) * w + u.ravel()[sel].astype(np.int64)
        sdf = d.ravel()[pix] - zc.ravel()[sel]
        keep = (d.ravel()[pix] > 0) & (sdf > -self.trunc)
        sel, pix, sdf = sel[keep], pix[keep], sdf[keep]
        tsdf, weight = self.tsdf[sl], self.weight[sl]  # views into the volume
        w_old = weight.ravel()[sel]
        new = np.minimum(1.0, sdf / self.trunc)
        idx = np.unravel_index(sel, tsdf.shape)
        tsdf[idx] = (tsdf[idx] * w_old + new) / (w_old + 1)
        weight[idx] = w_old + 1
        if rgb is not None:
            col = self.color[sl]
            col[idx] = (col[idx] * w_old[:, None] + rgb.reshape(-1, 3)[pix]) / (w_old[:, None] + 1)

    def extract_mesh(self) -> Mesh:
        """Mesh of the zero level set, world coordinates (``fusion.mesh.mesh_from_grid``).

        Raises ValueError when nothing has been integrated (no voxel observed); returns an
        empty Mesh (0 vertices) when observed voxels hold no surface crossing.
        """
        if self.num_observed == 0:
            raise ValueError("extract_mesh: nothing integrated yet (every voxel has weight 0); "
                             "call integrate() with frames that see the volume first")
        return mesh_from_grid(self.tsdf, self.weight, self.color, self.origin, self.voxel_size)


def frustum_bounds(depths, K, T_w_c, max_depth: "float | None" = None, stride: int = 4,
                   margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """World box (lo (3,), hi (3,)) holding every measured point and camera centre.

    Args: depths (N,H,W) z-depth metres (0 = none; beyond ``max_depth`` ignored), K (3,3),
    T_w_c (N,4,4) camera-to-world; every ``stride``-th pixel is back-projected
    (``metrics.registration.backproject``); ``margin`` metres are added on every side.
    """
    T = as_poses("T_w_c", np.asarray(T_w_c, np.float64), min_len=1)
    d = check_depth("depths", depths, len(T))
    K = check_intrinsics(K)
    if max_depth is not None:
        d = np.where(d <= _positive("max_depth", max_depth), d, np.float32(0))
    lo, hi = T[:, :3, 3].min(0), T[:, :3, 3].max(0)
    for depth, T_i in zip(d, T):
        pts = backproject(depth, K, stride) @ T_i[:3, :3].T + T_i[:3, 3]  # (M,3) world
        if len(pts):
            lo, hi = np.minimum(lo, pts.min(0)), np.maximum(hi, pts.max(0))
    margin = 0.0 if margin == 0 else _positive("margin", margin)
    return lo - margin, hi + margin


def fuse(depths, images, K, T_w_c, voxel_size: float, *, bounds=None, trunc: "float | None" = None,
         max_depth: "float | None" = None, max_bytes: int = DEFAULT_MAX_BYTES,
         progress: bool = False) -> TSDFVolume:
    """Fuse a sequence into a new TSDFVolume.

    Args:
        depths: (N,H,W) z-depth metres, 0 = no measurement (mask moving objects with 0).
        images: (N,H,W,3) uint8 RGB, or None (a volume without colour).
        K: (3,3) pixels; T_w_c: (N,4,4) camera-to-world poses.
        voxel_size: metres; trunc: metres (default 4 voxels).
        bounds: (lo (3,), hi (3,)) world box; default ``frustum_bounds`` of the frames plus
            trunc + one voxel on every side.
        max_depth: ignore depths beyond it (metres) in the bounds and the fusion.
        progress: show a tqdm progress bar.
    """
    T = as_poses("T_w_c", np.asarray(T_w_c, np.float64), min_len=1)
    d = check_depth("depths", depths, len(T))
    if images is not None and (not isinstance(images, np.ndarray) or images.shape != d.shape + (3,)):
        got = images.shape if isinstance(images, np.ndarray) else type(images).__name__
        raise ValueError(f"images: expected a uint8 array of shape {d.shape + (3,)} or None, got {got}")
    voxel = _positive("voxel_size", voxel_size)
    tr = DEFAULT_TRUNC_VOXELS * voxel if trunc is None else _positive("trunc", trunc)
    if bounds is None:
        bounds = frustum_bounds(d, K, T, max_depth, margin=tr + voxel)
    elif len(bounds) != 2:
        raise ValueError(f"bounds: expected (lo, hi), two (3,) world points, got {len(bounds)} items")
    vol = TSDFVolume.from_bounds(*bounds, voxel, trunc=tr, max_bytes=max_bytes, color=images is not None)
    frames = range(len(T))
    if progress:
        from tqdm.auto import tqdm
        frames = tqdm(frames, desc="fuse")
    for i in frames:
        vol.integrate(d[i], None if images is None else images[i], K, T[i], max_depth)
    return vol
