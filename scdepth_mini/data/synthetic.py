"""Tiny synthetic video scenes with exact ground truth: images, z-depth, poses, K, motion masks.

World frame: OpenCV-like, y DOWN, metres; the first camera sits near the origin looking
down +z (x right). Camera frames are OpenCV (x right, y down, z forward) and poses are
camera-to-world, ``X_w = T_w_c @ X_c``. Depth is z-depth (along the optical axis), finite
and > 0 at every pixel. K has pixel centres at integer coordinates (u = column, v = row).

Scenes (details in ``scenes.py``):

- ``"corridor"``: driving-like. A ring road (radius 80 m, gentle right turn) with the
  road 1.5 m below the camera, walls and buildings on both sides, parked cars on the
  right, a sky plane 12 m up; depth <= 80 m. Forward motion ~0.6 m/frame with slight
  smooth lateral drift and yaw wobble. Moving objects: oncoming cars. Default 128x416.
- ``"room"``: hand-held indoor. A closed 6 x 3 x 6 m room with furniture boxes and
  spheres; depth <= 10 m. Rotation-heavy path (yaw +-34 deg, pitch +-8 deg, a few deg per
  frame) with ~3 cm/frame translation. Moving objects: balls/boxes on the floor. Default 128x160.

Textures are smooth solid textures in world (or object) coordinates with half-Lambert
shading, so a surface point has the same colour in every view (times a global per-frame
brightness gain when ``brightness_change > 0``). ``render_sequence`` is deterministic.
"""
from __future__ import annotations

import json
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from scdepth_mini import validate

from .raycast import cast, screen_windows, shade
from .scenes import (DEFAULT_NUM_MOVING, DEFAULT_SIZES, DEFAULT_SPEED, MAX_DEPTH, build_layout,
                     camera_pose, intrinsics, path_params)

SCENES: tuple[str, ...] = ("corridor", "room")
# the real data set each scene imitates, i.e. the depth-metric settings (crop, cap) to score it with
METRIC_DATASET = {"corridor": "kitti", "room": "nyu"}
__all__ = ["SCENES", "METRIC_DATASET", "DEFAULT_SIZES", "Sequence", "render_sequence", "save_sequence", "load_sequence"]


@dataclass(frozen=True, eq=False)
class Sequence:
    """A rendered video with ground truth (N frames of H x W).

    images (N,H,W,3) uint8 RGB; depths (N,H,W) float32 z-depth in metres, > 0 everywhere;
    T_w_c (N,4,4) float64 camera-to-world; K (3,3) float64 pixels; motion_masks (N,H,W)
    bool, True where an independently moving object is seen. ``gains`` (N,) float64 is
    the global brightness gain of each frame; ``static_frames`` are the indices whose pose
    equals the previous frame's; ``params`` holds the render arguments.
    """

    images: np.ndarray
    depths: np.ndarray
    T_w_c: np.ndarray
    K: np.ndarray
    motion_masks: np.ndarray
    scene: str
    seed: int
    max_depth: float = 80.0
    gains: np.ndarray | None = None
    static_frames: tuple[int, ...] = ()
    params: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.images)


def _check_args(scene, num_frames, height, width, seed, num_moving, static_spans, brightness_change, speed):
    if scene not in SCENES:
        raise ValueError(f"scene must be one of {SCENES}, got {scene!r}")
    for name, value, low in (("num_frames", num_frames, 1), ("height", height, 8), ("width", width, 8),
                             ("num_moving", num_moving, 0), ("seed", seed, 0)):
        if not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    spans = []
    for span in static_spans:
        span = tuple(span) if isinstance(span, SequenceABC) else (span,)
        if len(span) != 2 or not 0 <= span[0] < span[1] <= num_frames:
            raise ValueError(f"static_spans entries must be (start, end) with 0 <= start < end <= "
                             f"num_frames={num_frames}, got {span!r}")
        spans.append((int(span[0]), int(span[1])))
    if not 0.0 <= brightness_change < 1.0:
        raise ValueError(f"brightness_change must be in [0, 1), got {brightness_change!r}")
    if speed is not None and not speed > 0:
        raise ValueError(f"speed must be > 0 (metres per frame) or None, got {speed!r}")
    return spans


def _path_times(num_frames, spans, step):
    """Path time per frame (N,): advances by ``step`` except on frames inside a static span."""
    static = np.zeros(num_frames, bool)
    for a, b in spans:
        static[a:b] = True
    steps = np.where(static, 0.0, step)
    steps[0] = 0.0
    return np.cumsum(steps), tuple(int(i) for i in np.flatnonzero(static) if i > 0)


def pixel_rays(K: np.ndarray, height: int, width: int) -> np.ndarray:
    """Camera-frame ray K^-1 [u, v, 1] of every pixel centre -> (H,W,3) float32 with z = 1."""
    u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    return np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1).astype(np.float32)


def _gains(seed, num_frames, amplitude):
    """Global brightness gain per frame (N,): 1 + amplitude * sin(2 pi i / P + phase), P in [20, 40] frames."""
    rng = np.random.default_rng([seed, 3])
    return 1.0 + amplitude * np.sin(2 * np.pi * np.arange(num_frames) / rng.uniform(20, 40) + rng.uniform(0, 2 * np.pi))


def _render_frame(static, movers, frame, T_w_c, K, rays_c, antialias=False):
    """Ray cast one frame -> (rgb (H,W,3) float32, depth (H,W) float32, moving mask (H,W) bool).

    ``antialias``: box-filter the textures over each pixel (``raycast.shade``); else point-sample.
    """
    prims = static + [m.place(frame) for m in movers]
    dirs_w = rays_c @ T_w_c[:3, :3].T.astype(np.float32)  # (H,W,3); ray parameter t = z-depth
    origin = T_w_c[:3, 3].copy()
    windows = screen_windows(prims, np.linalg.inv(T_w_c), K, *rays_c.shape[:2])
    t, idx = cast(prims, origin, dirs_w, windows)
    if not np.isfinite(t).all():
        raise RuntimeError(f"{(~np.isfinite(t)).sum()} rays hit nothing at frame {frame} (scene bug)")
    steps = (T_w_c[:3, :3] @ np.linalg.inv(K)[:, :2]).T if antialias else None  # (2,3) per pixel along u, v
    return shade(prims, origin, dirs_w, t, idx, steps), t, idx >= len(static)


def render_sequence(scene: str, num_frames: int, height: int, width: int, seed: int = 0, *,
                    num_moving: int | None = None, static_spans: SequenceABC[tuple[int, int]] = (),
                    brightness_change: float = 0.0, speed: float | None = None,
                    object_speed: float = 1.0, antialias: bool = False, progress: bool = False) -> Sequence:
    """Render ``num_frames`` frames of ``scene`` at ``height`` x ``width`` pixels.

    Args:
        scene: one of ``SCENES``; ``DEFAULT_SIZES[scene]`` gives its usual (H, W).
        seed: layout (object placement, textures) and camera-path randomness.
        num_moving: independently moving objects (default 1 in both scenes).
        static_spans: (start, end) frame ranges, end exclusive, in which the camera does
            not move (pose identical to the previous frame); moving objects keep moving.
        brightness_change: amplitude a of the global gain ``1 + a sin(2 pi i / P + phase)``.
        speed: camera speed in metres per frame (default 0.6 corridor, 0.03 room; in the
            room the whole path, rotation included, is sped up by speed / 0.03).
        object_speed: factor on every moving object's own speed (1 = the layout's; 0 = the
            objects stand still; negative reverses them).
        antialias: area-sample each pixel: textures box-filtered over its footprint, as a
            camera's pixel integrates light (``raycast``'s docstring). Default False: one
            ray through the pixel centre, which aliases textures finer than a pixel (far
            surfaces; book ch09), and what every figure of the project is measured with.
            Depth is the centre's either way.
        progress: show a tqdm progress bar.

    Returns:
        ``Sequence`` with images (N,H,W,3) uint8, depths (N,H,W) float32 metres,
        T_w_c (N,4,4), K (3,3), motion_masks (N,H,W) bool.
    """
    num_moving = DEFAULT_NUM_MOVING[scene] if (num_moving is None and scene in SCENES) else num_moving
    spans = _check_args(scene, num_frames, height, width, seed, num_moving, static_spans, brightness_change, speed)
    if isinstance(object_speed, bool) or not isinstance(object_speed, (int, float)) or not np.isfinite(object_speed):
        raise ValueError(f"object_speed must be a finite number (1 = the layout's speed), got {object_speed!r}")
    validate.flag("antialias", antialias)
    speed = DEFAULT_SPEED[scene] if speed is None else float(speed)
    step = speed if scene == "corridor" else speed / DEFAULT_SPEED["room"]
    taus, static_frames = _path_times(num_frames, spans, step)
    params = path_params(seed)
    T_w_c = np.stack([camera_pose(scene, tau, params) for tau in taus])
    K = intrinsics(scene, height, width)
    static, movers = build_layout(scene, seed, num_moving, float(object_speed))
    gains = _gains(seed, num_frames, brightness_change)
    images = np.empty((num_frames, height, width, 3), np.uint8)
    depths = np.empty((num_frames, height, width), np.float32)
    masks = np.empty((num_frames, height, width), bool)
    frames, rays_c = range(num_frames), pixel_rays(K, height, width)
    if progress:
        from tqdm.auto import tqdm
        frames = tqdm(frames, desc=f"render {scene}")
    for i in frames:
        rgb, depths[i], masks[i] = _render_frame(static, movers, i, T_w_c[i], K, rays_c, antialias)
        images[i] = np.clip(rgb * float(255.0 * gains[i]) + 0.5, 0, 255).astype(np.uint8)
    args = dict(num_moving=num_moving, static_spans=spans, brightness_change=float(brightness_change), speed=speed,
                object_speed=float(object_speed), antialias=antialias)
    return Sequence(images, depths, T_w_c, K, masks, scene, int(seed), MAX_DEPTH[scene], gains, static_frames, args)


def save_sequence(seq: Sequence, folder) -> Path:
    """Write ``seq`` to ``folder``: images/000000.png ..., arrays.npz, meta.json. Returns the folder."""
    folder = Path(folder)
    (folder / "images").mkdir(parents=True, exist_ok=True)
    for i, img in enumerate(seq.images):
        cv2.imwrite(str(folder / "images" / f"{i:06d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    gains = np.ones(len(seq.images)) if seq.gains is None else seq.gains
    np.savez(folder / "arrays.npz", depths=seq.depths, T_w_c=seq.T_w_c, K=seq.K,
             motion_masks=seq.motion_masks, gains=gains)
    meta = dict(scene=seq.scene, seed=seq.seed, max_depth=seq.max_depth, num_frames=len(seq.images),
                static_frames=list(seq.static_frames), params=seq.params)
    (folder / "meta.json").write_text(json.dumps(meta, indent=2))
    return folder


def load_sequence(folder) -> Sequence:
    """Read a folder written by ``save_sequence``; arrays and dtypes round-trip exactly."""
    folder = Path(folder)
    if not (folder / "meta.json").is_file():
        raise ValueError(f"folder must contain meta.json written by save_sequence, got {str(folder)!r}")
    meta = json.loads((folder / "meta.json").read_text())
    paths = sorted((folder / "images").glob("*.png"))
    if len(paths) != meta["num_frames"]:
        raise ValueError(f"folder must hold {meta['num_frames']} images, got {len(paths)} in {folder / 'images'}")
    images = np.stack([cv2.cvtColor(cv2.imread(str(p), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB) for p in paths])
    with np.load(folder / "arrays.npz") as z:
        arrays = {k: z[k] for k in z.files}
    params = meta["params"]
    params["static_spans"] = [tuple(s) for s in params.get("static_spans", [])]
    return Sequence(images, arrays["depths"], arrays["T_w_c"], arrays["K"], arrays["motion_masks"],
                    meta["scene"], meta["seed"], meta["max_depth"], arrays["gains"],
                    tuple(meta["static_frames"]), params)
