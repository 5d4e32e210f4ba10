"""Scene layouts, camera paths and moving objects of the synthetic scenes.

World frame (both scenes): OpenCV-like, y DOWN, metres; the first camera sits near the
origin looking down +z with x to its right.

- ``corridor``: a ring road (a closed curve, so every sight line ends on a wall within
  ~70 m). Its centre line is a circle of radius 80 m around (80, ., 0), so the car turns
  gently right (about 0.4 deg per frame at 0.6 m/frame). Road plane y = 1.5 (1.5 m below
  the camera), vertical cylinder walls at radii 74 m (inner, right) and 86 m (outer, left),
  a "sky" plane y = -12, buildings (boxes) along both walls, parked cars (boxes) on the
  right. Moving objects: cars driving towards the camera in the left lane.
- ``room``: a closed room x in [-3, 3], y in [-1.6, 1.4] (floor at y = 1.4), z in [-2.5, 3.5]
  with furniture boxes and spheres. The hand-held camera wobbles around the origin with
  strong yaw/pitch oscillation and ~3 cm/frame translation. Moving objects: balls and
  boxes sliding along ellipses on the floor.

Lateral offsets ``ell`` on the ring are measured along the camera's x axis (right =
towards the ring's centre).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .raycast import Box, Cylinder, Material, Plane, Sphere, make_material

RING_RADIUS = 80.0  # corridor centre line, metres
RING_CENTRE_XZ = (RING_RADIUS, 0.0)
ROAD_Y = 1.5  # corridor road plane (world y, down)
SKY_Y = -12.0
WALL_ELL = 6.0  # walls at ell = +-6 m
ROOM_MIN = np.array([-3.0, -1.6, -2.5])
ROOM_MAX = np.array([3.0, 1.4, 3.5])
FLOOR_Y = float(ROOM_MAX[1])
MAX_DEPTH = {"corridor": 80.0, "room": 10.0}
DEFAULT_SPEED = {"corridor": 0.6, "room": 0.03}  # nominal camera speed, metres per frame
DEFAULT_SIZES = {"corridor": (128, 416), "room": (128, 160)}  # (height, width): KITTI / NYU-like
DEFAULT_NUM_MOVING = {"corridor": 1, "room": 1}


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def intrinsics(scene: str, height: int, width: int) -> np.ndarray:
    """Pinhole K (3,3) in pixels with KITTI (corridor) or NYU (room) focal ratios; centre at (W-1)/2, (H-1)/2."""
    fx, fy = (0.58 * width, 1.92 * height) if scene == "corridor" else (0.81 * width, 1.08 * height)
    return np.array([[fx, 0, (width - 1) / 2], [0, fy, (height - 1) / 2], [0, 0, 1.0]])


def ring_point(s, ell, y):
    """World position (3,) and heading yaw (rad) at arc length s (m) and lateral offset ell (m)."""
    theta = s / RING_RADIUS
    r = RING_RADIUS - ell
    pos = np.array([RING_CENTRE_XZ[0] - r * np.cos(theta), y, RING_CENTRE_XZ[1] + r * np.sin(theta)])
    return pos, theta


@dataclass(frozen=True, eq=False)
class Mover:
    """An independently moving box or sphere; ``place(frame)`` gives its primitive."""

    scene: str
    kind: str  # "box" | "sphere"
    size: np.ndarray  # box half sizes (3,) or sphere radius (1,)
    start: float  # corridor: arc length (m); room: ellipse angle (rad)
    rate: float  # corridor: m/frame towards the camera; room: rad/frame
    ellipse: tuple = (0.0, 0.0, 0.0, 0.0)  # room: centre x, z, radius x, radius z
    mat: Material | None = None

    def place(self, frame: int):
        if self.scene == "corridor":
            pos, yaw = ring_point(self.start - self.rate * frame, -3.0, ROAD_Y - self.size[1])
            return Box(pos, rot_y(yaw), self.size, self.mat)
        a = self.start + self.rate * frame
        cx, cz, rx, rz = self.ellipse
        pos = np.array([cx + rx * np.cos(a), FLOOR_Y - self.size[-1 if self.kind == "box" else 0], cz + rz * np.sin(a)])
        if self.kind == "sphere":
            return Sphere(pos, float(self.size[0]), self.mat)
        return Box(pos, rot_y(a), self.size, self.mat)


def _corridor_static(rng):
    prims = [
        Plane(np.array([0.0, -1.0, 0.0]), -ROAD_Y,
              make_material(rng, (0.42, 0.42, 0.45), (0.25, 4.0), 10, aniso=(1, 1, 0.3), arc_radius=RING_RADIUS)),
        Plane(np.array([0.0, 1.0, 0.0]), SKY_Y, make_material(rng, (0.55, 0.68, 0.85), (6.0, 40.0), 6, 0.2), lit=False),
        Cylinder(RING_CENTRE_XZ, RING_RADIUS - WALL_ELL, False,
                 make_material(rng, (0.62, 0.5, 0.4), (0.3, 5.0), 10, aniso=(1, 1, 0.5), arc_radius=RING_RADIUS)),
        Cylinder(RING_CENTRE_XZ, RING_RADIUS + WALL_ELL, True,
                 make_material(rng, (0.45, 0.52, 0.6), (0.3, 5.0), 10, aniso=(1, 1, 0.5), arc_radius=RING_RADIUS)),
    ]
    circumference = 2 * np.pi * RING_RADIUS
    for side in (1.0, -1.0):
        s = rng.uniform(0, 10)
        while s < circumference - 12:
            length, height, protrude = rng.uniform(5, 12), rng.uniform(3, 11), rng.uniform(0.3, 1.0)
            half = np.array([(protrude + 1.0) / 2, height / 2, length / 2])
            pos, yaw = ring_point(s + length / 2, side * (WALL_ELL - protrude + half[0]), ROAD_Y - height / 2)
            base = rng.uniform(0.35, 0.65, 3)
            prims.append(Box(pos, rot_y(yaw), half, make_material(rng, base, (0.3, 4.0), 8, aniso=(1, 1, 0.5))))
            s += length + rng.uniform(2, 10)
    for s in np.arange(rng.uniform(8, 15), circumference - 8, 9.0):
        if rng.uniform() < 0.45:
            half = np.array([rng.uniform(0.85, 0.95), rng.uniform(0.65, 0.8), rng.uniform(1.9, 2.3)])
            pos, yaw = ring_point(s, rng.uniform(4.2, 4.8), ROAD_Y - half[1])
            mat = make_material(rng, rng.uniform(0.35, 0.65, 3), (0.15, 2.0), 8)
            prims.append(Box(pos, rot_y(yaw + rng.uniform(-0.05, 0.05)), half, mat))
    return prims


def _room_static(rng):
    bases = [(0.55, 0.42, 0.3), (0.6, 0.6, 0.62), (0.6, 0.55, 0.45), (0.45, 0.55, 0.5), (0.5, 0.5, 0.6), (0.6, 0.5, 0.55)]
    mats = [make_material(rng, base, (0.12, 2.0), 10, 0.38, tilt=0.25) for base in bases]  # floor, ceiling, walls
    prims = [Plane(np.array([0.0, -1.0, 0.0]), -FLOOR_Y, mats[0]),
             Plane(np.array([0.0, 1.0, 0.0]), ROOM_MIN[1], mats[1])]
    for axis, k in ((0, 2), (2, 4)):  # side walls x = +-3, then front/back walls z
        n = np.eye(3)[axis]
        prims += [Plane(n, ROOM_MIN[axis], mats[k]), Plane(-n, -ROOM_MAX[axis], mats[k + 1])]
    def box(cx, cz, w, h, d, yaw=0.0):  # standing on the floor; w along x, d along z
        half = np.array([w / 2, h / 2, d / 2])
        prims.append(Box(np.array([cx, FLOOR_Y - h / 2, cz]), rot_y(yaw), half,
                         make_material(rng, rng.uniform(0.3, 0.7, 3), (0.1, 1.5), 8)))
    w = rng.uniform(1.2, 2.2)
    box(rng.uniform(-2.9 + w / 2, 2.9 - w / 2), ROOM_MAX[2] - 0.2, w, rng.uniform(1.0, 2.2), 0.4)  # shelf
    for sx in (-1.0, 1.0):  # cabinets along the side walls
        d = rng.uniform(0.8, 1.6)
        box(sx * 2.75, rng.uniform(-1.6, 2.6), 0.5, rng.uniform(0.6, 1.2), d)
    table_x, table_z = rng.choice([-1.0, 1.0]) * 2.15, rng.uniform(2.3, 2.7)
    box(table_x, table_z, 1.1, 0.75, 0.8, rng.uniform(-0.2, 0.2))
    box(rng.uniform(-1.8, 1.8), ROOM_MIN[2] + 0.4, rng.uniform(1.0, 1.6), rng.uniform(0.5, 1.0), 0.6)  # chest behind
    for centre, radius in [((table_x, FLOOR_Y - 0.75, table_z), rng.uniform(0.12, 0.22)),
                           ((rng.uniform(-2.4, 2.4), FLOOR_Y, 3.0), rng.uniform(0.2, 0.3)),
                           ((rng.choice([-2.4, 2.4]), FLOOR_Y, rng.uniform(-2.0, -1.2)), rng.uniform(0.25, 0.35))]:
        c = np.array(centre, float) - np.array([0.0, radius, 0.0])  # resting on the surface below
        prims.append(Sphere(c, radius, make_material(rng, rng.uniform(0.3, 0.7, 3), (0.06, 0.8), 8)))
    return prims


def _movers(scene, rng, num_moving, object_speed=1.0):
    """The movers of a layout; ``object_speed`` multiplies each one's rate (1 = as drawn)."""
    movers = []
    # room movers share one ellipse on the floor, evenly spaced, so they do not run into each other
    ellipse = (rng.uniform(-0.2, 0.2), rng.uniform(2.0, 2.4), rng.uniform(0.7, 1.0), rng.uniform(0.3, 0.5))
    rate, start = rng.choice([-1.0, 1.0]) * rng.uniform(0.03, 0.05), rng.uniform(0, 2 * np.pi)
    for k in range(num_moving):
        mat = make_material(rng, rng.uniform(0.25, 0.75, 3), (0.1, 1.5), 8, amplitude=0.3)
        if scene == "corridor":
            start = 20.0 + k * 2 * np.pi * RING_RADIUS / num_moving  # spread around the ring; the first is in view
            movers.append(Mover(scene, "box", np.array([0.9, 0.75, 2.1]), start, object_speed * rng.uniform(0.3, 0.7),
                                mat=mat))
            continue
        kind = "sphere" if k % 2 == 0 else "box"
        size = np.array([rng.uniform(0.22, 0.3)]) if kind == "sphere" else np.full(3, rng.uniform(0.2, 0.3))
        movers.append(Mover(scene, kind, size, start + 2 * np.pi * k / num_moving, object_speed * rate, ellipse, mat))
    return movers


def build_layout(scene: str, seed: int, num_moving: int, object_speed: float = 1.0):
    """Static primitives (list) and movers (list of Mover) of ``scene`` for ``seed``; the
    movers' rates are scaled by ``object_speed`` (0 = parked)."""
    static = (_corridor_static if scene == "corridor" else _room_static)(np.random.default_rng([seed, 0]))
    return static, _movers(scene, np.random.default_rng([seed, 1]), num_moving, object_speed)


def static_primitives(scene: str, seed: int) -> list:
    """The primitives of ``scene`` that never move (those ``render_sequence(scene, ..., seed=seed)``
    draws besides its movers, whatever ``num_moving``): ``surface_distance(prims, p)`` of
    raycast.py measures a reconstruction against them."""
    if scene not in MAX_DEPTH:
        raise ValueError(f"scene: expected one of {sorted(MAX_DEPTH)}, got {scene!r}")
    return build_layout(scene, seed, 0)[0]


def path_params(seed: int) -> np.ndarray:
    """Random phases (8,) and frequency multipliers (8,) of the camera path, stacked (2,8)."""
    rng = np.random.default_rng([seed, 2])
    return np.stack([rng.uniform(0, 2 * np.pi, 8), rng.uniform(0.8, 1.2, 8)])


def camera_pose(scene: str, tau: float, params: np.ndarray) -> np.ndarray:
    """Camera-to-world T_w_c (4,4) at path time tau (corridor: metres of arc; room: nominal frames)."""
    ph, fm = params
    w = lambda k, base: np.sin(base * fm[k] * tau + ph[k])  # noqa: E731 - smooth unit oscillation
    T = np.eye(4)
    if scene == "corridor":
        drift = ((0, 0.45, 2 * np.pi / 70), (1, 0.2, 2 * np.pi / 29))  # (index, amplitude m, rad per m)
        ell = sum(a * w(k, f) for k, a, f in drift)
        d_ell = sum(a * f * fm[k] * np.cos(f * fm[k] * tau + ph[k]) for k, a, f in drift)  # d ell / d tau
        pos, yaw = ring_point(tau, ell, 0.015 * w(2, 2 * np.pi / 11))
        yaw += np.arctan(d_ell) + 0.012 * w(3, 2 * np.pi / 37)
        pitch, roll = 0.006 * w(4, 2 * np.pi / 23), 0.004 * w(5, 2 * np.pi / 17)
    else:
        pos = np.array([0.5 * w(0, 0.06), 0.06 * w(1, 0.05), 0.4 * w(2, 0.07)])
        yaw, pitch, roll = 0.6 * w(3, 0.08), -0.2 + 0.14 * w(4, 0.1), 0.05 * w(5, 0.09)
    T[:3, :3] = rot_y(yaw) @ rot_x(pitch) @ rot_z(roll)
    T[:3, 3] = pos
    return T
