"""Analytic primitives, solid textures and a vectorised nearest-hit ray caster (numpy).

Every ray of a frame starts at the camera centre ``origin`` (world, metres) and has the
world direction ``R_w_c @ K^-1 [u, v, 1]``. Because the camera-frame direction has z = 1,
the ray parameter ``t`` of a hit IS its z-depth; no conversion from ray length is needed.

Primitives (frozen dataclasses): ``intersect(o, d) -> t`` (inf = miss),
``surface(p) -> (unit normals n (M,3), texture coordinates q (M,3), dq/dp)`` at hit points
p (M,3), dq/dp the Jacobian of q in world metres, (3,3) shared or (M,3,3), and
``distance(p) -> (M,)``, the unsigned Euclidean distance of world points p (M,3) to the
primitive's surface (the whole unbounded surface for planes and cylinders);
``surface_distance(prims, p)`` is the minimum over a list of primitives:

- ``Plane``     ``n . X = offset``; ``n`` points to the side the camera is on.
- ``Cylinder``  vertical (axis along world y), seen from outside (``inside=False``) or
  from inside (``inside=True``); textured in cylindrical coordinates (r, y, arc length).
- ``Box``       oriented box (centre, rotation ``R_w_b``, half sizes), textured in its own
  frame, so a moving box carries its texture along.
- ``Sphere``    textured in coordinates relative to its centre.

Textures are sums of smooth sinusoids of the 3-D texture coordinate (``Material``);
shading is a half-Lambert term of the surface normal, so a surface point has one colour
whatever camera looks at it.

Pixels are point-sampled (one ray through the centre: textures finer than a pixel alias)
unless ``shade`` gets ``pixel_steps``: then every wave is box-filtered over the pixel, its
amplitude times ``sinc(a_u / 2 pi) sinc(a_v / 2 pi)`` (``np.sinc``), a_u, a_v its phase change
per pixel step, from the hit's ray differential on the tangent plane
``dp/du = t (d_u - d (n . d_u) / (n . d))``, ``d_u = R_w_c K^-1 e_u``. Depth stays the centre's.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

LIGHT_W = np.array([0.3, -1.0, -0.4]) / np.linalg.norm([0.3, -1.0, -0.4])  # world, y down: light from above
_EPS = 1e-6


@dataclass(frozen=True, eq=False)
class Material:
    """Solid texture ``rgb(q) = base + sum_k colours[k] * sin(freqs[k] . q + phases[k])``.

    base (3,), freqs (K,3) rad per texture-coordinate unit (metres), phases (K,), colours (K,3).
    """

    base: np.ndarray
    freqs: np.ndarray
    phases: np.ndarray
    colours: np.ndarray


def make_material(rng: np.random.Generator, base, wavelengths=(0.3, 4.0), num_waves: int = 8,
                  amplitude: float = 0.33, aniso=(1.0, 1.0, 1.0), arc_radius: float | None = None,
                  tilt: float = 0.5) -> Material:
    """Random smooth texture: wavelengths (metres) spread geometrically, amplitude ~ wavelength**tilt.

    ``aniso`` scales the frequency per texture axis (small = smoother along that axis).
    With ``arc_radius`` the third axis is arc length on a ring of that radius and its
    frequencies are rounded so the texture closes seamlessly around the ring.
    """
    lam = np.geomspace(wavelengths[0], wavelengths[1], num_waves)
    dirs = rng.normal(size=(num_waves, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    freqs = dirs * (2 * np.pi / lam)[:, None] * np.asarray(aniso, float)
    if arc_radius is not None:
        freqs[:, 2] = np.round(freqs[:, 2] * arc_radius) / arc_radius
    amps = (lam / lam[-1]) ** tilt
    amps *= amplitude / amps.sum()
    hues = rng.uniform(-1.0, 1.0, size=(num_waves, 3)) + 1.5 * rng.choice([-1.0, 1.0], size=(num_waves, 1))
    hues /= np.abs(hues).max(axis=1, keepdims=True)
    return Material(np.asarray(base, float), freqs, rng.uniform(0, 2 * np.pi, num_waves), hues * amps[:, None])


def texture(mat: Material, q: np.ndarray, footprint: tuple[np.ndarray, ...] = ()) -> np.ndarray:
    """Evaluate ``mat`` at texture coordinates q (M,3) -> rgb (M,3) float32, about [0, 1].

    ``footprint``: the change of q (M,3) per pixel step along each image axis; each wave
    is then averaged over the pixel (amplitude times ``sinc``, module docstring).
    """
    freqs = mat.freqs.T.astype(np.float32)  # (3,K)
    wave = np.sin(q.astype(np.float32) @ freqs + mat.phases.astype(np.float32))  # (M,K)
    for dq in footprint:
        wave *= np.sinc(dq.astype(np.float32) @ (freqs / np.float32(2 * np.pi)))
    return wave @ mat.colours.astype(np.float32) + mat.base.astype(np.float32)


@dataclass(frozen=True, eq=False)
class Plane:
    normal_w: np.ndarray  # (3,) unit, towards the camera's side
    offset: float
    mat: Material
    lit: bool = True  # False: emissive (sky)
    corners = None  # unbounded: no screen-space culling

    def intersect(self, o, d):
        t = float(self.offset - self.normal_w @ o) / (d @ self.normal_w.astype(d.dtype))
        return np.where(t > _EPS, t, np.inf)

    def surface(self, p):
        return np.broadcast_to(self.normal_w.astype(p.dtype), p.shape), p, np.eye(3, dtype=p.dtype)

    def distance(self, p):
        return np.abs(p @ self.normal_w - self.offset)


@dataclass(frozen=True, eq=False)
class Cylinder:
    centre_xz: tuple[float, float]
    radius: float
    inside: bool  # True: the camera is inside (outer wall of a ring road)
    mat: Material
    corners = None
    lit = True

    def intersect(self, o, d):
        ox, oz = float(o[0] - self.centre_xz[0]), float(o[2] - self.centre_xz[1])
        dx, dz = d[..., 0], d[..., 2]
        a = dx * dx + dz * dz
        b = dx * ox + dz * oz
        disc = b * b - a * (ox * ox + oz * oz - self.radius ** 2)
        root = np.sqrt(np.maximum(disc, 0.0))
        t = (-b + root) / a if self.inside else (-b - root) / a
        return np.where((disc >= 0) & (t > _EPS), t, np.inf)

    def surface(self, p):
        x, z = p[:, 0] - self.centre_xz[0], p[:, 2] - self.centre_xz[1]
        r, zero = np.hypot(x, z), np.zeros_like(x)
        radial = np.stack([x / r, zero, z / r], axis=-1)  # (M,3) unit, outwards
        arc = self.radius / r  # q = (r, y, radius * atan2(z, x))
        dq_dp = np.stack([radial, np.stack([zero, zero + 1, zero], -1),
                          np.stack([-arc * z / r, zero, arc * x / r], -1)], axis=1)  # (M,3,3)
        q = np.stack([r, p[:, 1], self.radius * np.arctan2(z, x)], axis=-1)
        return (-radial if self.inside else radial), q, dq_dp

    def distance(self, p):
        return np.abs(np.hypot(p[:, 0] - self.centre_xz[0], p[:, 2] - self.centre_xz[1]) - self.radius)


@dataclass(frozen=True, eq=False)
class Box:
    centre: np.ndarray  # (3,) world
    R_w_b: np.ndarray  # (3,3) box axes in world
    half: np.ndarray  # (3,) half sizes, metres
    mat: Material
    lit = True

    @cached_property
    def corners(self):
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
        return self.centre + (signs * self.half) @ self.R_w_b.T  # (8,3)

    def intersect(self, o, d):
        o_b = (self.R_w_b.T @ (o - self.centre)).tolist()  # camera centre in the box frame
        R, half = self.R_w_b.astype(d.dtype), self.half.tolist()
        t_near, t_far = -np.inf, np.inf
        with np.errstate(divide="ignore", invalid="ignore"):
            for i in range(3):  # slabs; per-axis arrays are faster than reducing a (...,3) axis
                inv = 1.0 / (d @ R[:, i])
                ta, tb = (-half[i] - o_b[i]) * inv, (half[i] - o_b[i]) * inv
                t_near = np.maximum(t_near, np.minimum(ta, tb))
                t_far = np.minimum(t_far, np.maximum(ta, tb))
        return np.where((t_near <= t_far) & (t_near > _EPS), t_near, np.inf)

    def surface(self, p):
        R = self.R_w_b.astype(p.dtype)
        local = (p - self.centre.astype(p.dtype)) @ R  # (M,3) box frame
        rel = local / self.half.astype(p.dtype)  # the hit face has |rel| = 1 on its axis
        mag = np.abs(rel)
        n_b = np.where(mag >= mag.max(axis=1, keepdims=True), np.sign(rel), 0)  # (M,3) face normal
        return n_b @ R.T, local, R.T

    def distance(self, p):
        q = np.abs((p - self.centre) @ self.R_w_b) - self.half  # (M,3) box frame, > 0 outside a slab
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.abs(np.minimum(q.max(axis=1), 0.0))  # inside: distance to the nearest face


@dataclass(frozen=True, eq=False)
class Sphere:
    centre: np.ndarray  # (3,) world
    radius: float
    mat: Material
    lit = True

    @cached_property
    def corners(self):
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
        return self.centre + signs * self.radius

    def intersect(self, o, d):
        oc = o - self.centre
        a = np.einsum("...i,...i->...", d, d)
        b = d @ oc.astype(d.dtype)
        disc = b * b - a * float(oc @ oc - self.radius ** 2)
        t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
        return np.where((disc >= 0) & (t > _EPS), t, np.inf)

    def surface(self, p):
        rel = p - self.centre.astype(p.dtype)
        return rel / np.float32(self.radius), rel, np.eye(3, dtype=p.dtype)

    def distance(self, p):
        return np.abs(np.linalg.norm(p - self.centre, axis=1) - self.radius)


def surface_distance(prims, p: np.ndarray) -> np.ndarray:
    """Unsigned distance (M,) of world points p (M,3) to the nearest surface of ``prims``.

    The surfaces are taken whole, parts hidden inside another primitive included, so the
    value is a lower bound of the distance to the visible scene (tight wherever the
    primitives do not interpenetrate).
    """
    p = np.asarray(p, float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"p: expected points of shape (M,3), got {p.shape}")
    if not prims:
        raise ValueError("prims: expected at least one primitive, got an empty list")
    out = np.full(len(p), np.inf)
    for prim in prims:
        np.minimum(out, prim.distance(p), out=out)
    return out


def screen_windows(prims, T_c_w: np.ndarray, K: np.ndarray, height: int, width: int, near: float = 0.05):
    """Pixel rectangle (row slice, column slice) that can contain each primitive, or None.

    Bounded primitives are culled by projecting their 8 bounding corners (camera in
    front of all of them) -- a cheap conservative bound; otherwise the full image.
    """
    full = (slice(0, height), slice(0, width))
    out = [full] * len(prims)
    bounded = [k for k, p in enumerate(prims) if p.corners is not None]
    if not bounded:
        return out
    corners_w = np.stack([prims[k].corners for k in bounded])  # (P,8,3)
    pts_c = corners_w @ T_c_w[:3, :3].T + T_c_w[:3, 3]  # (P,8,3)
    z = pts_c[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * pts_c[..., 0] / z + K[0, 2]
        v = K[1, 1] * pts_c[..., 1] / z + K[1, 2]
    for j, k in enumerate(bounded):
        if (z[j] <= 0).all():
            out[k] = None
        elif (z[j] > near).all():
            u0, u1 = max(int(np.floor(u[j].min())) - 1, 0), min(int(np.ceil(u[j].max())) + 2, width)
            v0, v1 = max(int(np.floor(v[j].min())) - 1, 0), min(int(np.ceil(v[j].max())) + 2, height)
            out[k] = (slice(v0, v1), slice(u0, u1)) if (u1 > u0 and v1 > v0) else None
    return out


def cast(prims, origin: np.ndarray, dirs: np.ndarray, windows) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit per ray: dirs (H,W,3) world (float32) -> (t (H,W) same dtype, prim index (H,W) int16, -1 = miss)."""
    t_best = np.full(dirs.shape[:2], np.inf, dtype=dirs.dtype)
    idx = np.full(dirs.shape[:2], -1, dtype=np.int16)
    for k, (prim, win) in enumerate(zip(prims, windows)):
        if win is None:
            continue
        t = prim.intersect(origin, dirs[win])
        tb, ib = t_best[win], idx[win]  # views: writes go through
        closer = t < tb
        tb[closer] = t[closer]
        ib[closer] = k
    return t_best, idx


def shade(prims, origin: np.ndarray, dirs: np.ndarray, t: np.ndarray, idx: np.ndarray,
          pixel_steps: np.ndarray | None = None) -> np.ndarray:
    """Colour of every hit: texture * (0.75 + 0.25 n.L) (1 when unlit). Returns (H,W,3) float32 in about [0, 1].

    ``pixel_steps`` (2,3): the world ray-direction change per pixel along u and along v
    (``R_w_c K^-1`` columns 0 and 1); given, every pixel is box-filtered (module docstring).
    """
    rgb = np.zeros((idx.size, 3), np.float32)
    flat = idx.ravel()
    order = np.argsort(flat, kind="stable")  # pixels grouped by primitive
    ends = np.cumsum(np.bincount(flat + 1, minlength=len(prims) + 1))
    d_all = dirs.reshape(-1, 3)
    p_all = origin.astype(dirs.dtype) + t.reshape(-1, 1) * d_all  # (HW,3) world hit points
    for k in np.flatnonzero(np.diff(ends)):
        sel = order[ends[k]:ends[k + 1]]
        normal, q, dq_dp = prims[k].surface(p_all[sel])
        lam = 0.75 + 0.25 * (normal @ LIGHT_W.astype(normal.dtype)) if prims[k].lit else np.ones(len(sel), np.float32)
        footprint = () if pixel_steps is None else _footprint(normal, d_all[sel], t.ravel()[sel], dq_dp, pixel_steps)
        rgb[sel] = texture(prims[k].mat, q, footprint) * lam[:, None]
    return rgb.reshape(idx.shape + (3,))


def _footprint(normal, d, t, dq_dp, pixel_steps):
    """Change of texture coordinates per pixel step (one (M,3) per image axis) on the tangent plane."""
    # n faces the camera, so n . d < 0 on every visible hit; a grazing ray (n . d -> 0) gets a
    # huge but finite footprint (its texture averages out), never a division by zero
    n_dot_d = np.minimum(np.einsum("mi,mi->m", normal, d), -1e-6)
    out = []
    for step in np.asarray(pixel_steps, d.dtype):
        dp = t[:, None] * (step - d * ((normal @ step) / n_dot_d)[:, None])  # (M,3) world metres
        out.append(dp @ dq_dp.T if dq_dp.ndim == 2 else np.einsum("mij,mj->mi", dq_dp, dp))
    return tuple(out)
