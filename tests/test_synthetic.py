"""Tests for scdepth_mini.data.synthetic: shapes, exact geometry, multi-view consistency, options, I/O."""
import numpy as np
import pytest

from scdepth_mini.data import SCENES, Sequence, load_sequence, render_sequence, save_sequence
from scdepth_mini.data.scenes import FLOOR_Y, ROAD_Y, ROOM_MAX, ROOM_MIN

SMALL = {"corridor": (32, 96), "room": (32, 40)}


def pixel_rays(K, height, width):
    """K^-1 [u, v, 1] per pixel -> (H,W,3), z = 1."""
    u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    return np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)


def backproject_world(seq, i):
    """World points (H,W,3) seen by frame i."""
    pts_c = pixel_rays(seq.K, *seq.depths.shape[1:]) * seq.depths[i][..., None].astype(float)
    return pts_c @ seq.T_w_c[i][:3, :3].T + seq.T_w_c[i][:3, 3]


def bilinear(img, u, v):
    """Sample img (H,W) or (H,W,C) at float pixel coords u (cols), v (rows) in range."""
    H, W = img.shape[:2]
    u0 = np.clip(np.floor(u).astype(int), 0, W - 2)
    v0 = np.clip(np.floor(v).astype(int), 0, H - 2)
    a, b = u - u0, v - v0
    if img.ndim == 3:
        a, b = a[..., None], b[..., None]
    return (img[v0, u0] * (1 - a) * (1 - b) + img[v0, u0 + 1] * a * (1 - b)
            + img[v0 + 1, u0] * (1 - a) * b + img[v0 + 1, u0 + 1] * a * b)


@pytest.fixture(scope="module", params=SCENES)
def small_seq(request):
    H, W = SMALL[request.param]
    return render_sequence(request.param, 4, H, W, seed=3)


def test_shapes_dtypes_ranges(small_seq):
    seq = small_seq
    N, (H, W) = 4, SMALL[seq.scene]
    assert isinstance(seq, Sequence) and len(seq) == N
    assert seq.images.shape == (N, H, W, 3) and seq.images.dtype == np.uint8
    assert seq.depths.shape == (N, H, W) and seq.depths.dtype == np.float32
    assert seq.motion_masks.shape == (N, H, W) and seq.motion_masks.dtype == bool
    assert seq.T_w_c.shape == (N, 4, 4) and seq.T_w_c.dtype == np.float64
    assert seq.K.shape == (3, 3) and seq.K.dtype == np.float64
    assert np.isfinite(seq.depths).all() and (seq.depths > 0.3).all()
    assert seq.depths.max() <= seq.max_depth
    assert seq.images.std() > 10  # textured, not flat
    np.testing.assert_allclose(seq.K[:2, 2], [(W - 1) / 2, (H - 1) / 2])


def test_poses_rigid(small_seq):
    R = small_seq.T_w_c[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_array_equal(small_seq.T_w_c[:, 3], np.broadcast_to([0, 0, 0, 1.0], (len(R), 4)))
    assert np.linalg.norm(small_seq.T_w_c[0, :3, 3]) < 1.0  # first camera near the world origin


@pytest.mark.parametrize("scene", SCENES)
def test_deterministic_and_seeded(scene):
    H, W = SMALL[scene]
    a, b = (render_sequence(scene, 3, H, W, seed=5, brightness_change=0.2) for _ in range(2))
    for name in ("images", "depths", "T_w_c", "K", "motion_masks"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    c = render_sequence(scene, 3, H, W, seed=6)
    assert not np.array_equal(a.images, c.images)


def test_road_depth_is_analytic_z_depth():
    seq = render_sequence("corridor", 3, 32, 96, seed=1, num_moving=0)
    H, W = seq.depths.shape[1:]
    rays_c = pixel_rays(seq.K, H, W)[H - 4:, W // 2 - 8:W // 2 + 8]  # bottom centre: the road
    for i in range(3):
        R, C = seq.T_w_c[i][:3, :3], seq.T_w_c[i][:3, 3]
        d_w = rays_c @ R.T
        z_expected = (ROAD_Y - C[1]) / d_w[..., 1]  # ray C + z d_w reaches y = ROAD_Y; d_c has z = 1
        np.testing.assert_allclose(seq.depths[i][H - 4:, W // 2 - 8:W // 2 + 8], z_expected, rtol=1e-5)
        pts_w = backproject_world(seq, i)
        np.testing.assert_allclose(pts_w[H - 4:, W // 2 - 8:W // 2 + 8, 1], ROAD_Y, atol=1e-4)
        assert (pts_w[..., 1] <= ROAD_Y + 1e-4).all()  # nothing below the road


def test_room_depth_bounded_by_walls():
    seq = render_sequence("room", 3, 32, 40, seed=2, num_moving=0)
    for i in range(3):
        R, C = seq.T_w_c[i][:3, :3], seq.T_w_c[i][:3, 3]
        d_w = pixel_rays(seq.K, 32, 40) @ R.T
        bound = np.where(d_w > 0, ROOM_MAX, ROOM_MIN)
        z_shell = ((bound - C) / d_w).min(-1)  # exit of the room box along each ray = z-depth of the walls
        assert (seq.depths[i] <= z_shell * (1 + 1e-5)).all()
        on_shell = np.isclose(seq.depths[i], z_shell, rtol=1e-5)
        assert on_shell.mean() > 0.3
        pts_w = backproject_world(seq, i)
        assert (pts_w >= ROOM_MIN - 1e-4).all() and (pts_w <= ROOM_MAX + 1e-4).all()
        assert (pts_w[..., 1] <= FLOOR_Y + 1e-4).all()


@pytest.mark.parametrize("scene, size", [("corridor", (128, 416)), ("room", (128, 160))])
def test_multiview_photometric_consistency(scene, size):
    seq = render_sequence(scene, 3, *size, seed=4, num_moving=0)
    H, W = size
    for i, j in ((0, 2), (2, 1)):
        pts_j = backproject_world(seq, i) @ np.linalg.inv(seq.T_w_c[j])[:3, :3].T + np.linalg.inv(seq.T_w_c[j])[:3, 3]
        z = pts_j[..., 2]
        u, v = seq.K[0, 0] * pts_j[..., 0] / z + seq.K[0, 2], seq.K[1, 1] * pts_j[..., 1] / z + seq.K[1, 2]
        valid = (z > 0) & (u >= 0) & (u <= W - 1) & (v >= 0) & (v <= H - 1)
        u, v = np.where(valid, u, 0), np.where(valid, v, 0)
        valid &= np.abs(bilinear(seq.depths[j].astype(float), u, v) - z) < 0.01 * z  # not occluded
        err = np.abs(bilinear(seq.images[j].astype(float), u, v) - seq.images[i]).mean(-1)
        assert valid.mean() > 0.5
        assert err[valid].mean() < 2.0, (i, j, err[valid].mean())


@pytest.mark.parametrize("scene", SCENES)
def test_moving_objects_masks_and_depth(scene):
    H, W = SMALL[scene]
    seq = render_sequence(scene, 5, H, W, seed=0, num_moving=1, static_spans=[(1, 5)])
    assert seq.motion_masks[1:].any(axis=(1, 2)).all()
    for i in range(1, 4):
        static = ~(seq.motion_masks[i] | seq.motion_masks[i + 1])
        np.testing.assert_array_equal(seq.depths[i][static], seq.depths[i + 1][static])
        moving = seq.motion_masks[i]
        assert (seq.depths[i][moving] != seq.depths[i + 1][moving]).mean() > 0.5
    still = render_sequence(scene, 3, H, W, seed=0, num_moving=0)
    assert not still.motion_masks.any()


@pytest.mark.parametrize("scene", SCENES)
def test_static_spans(scene):
    H, W = SMALL[scene]
    seq = render_sequence(scene, 7, H, W, seed=1, num_moving=0, static_spans=[(2, 5)])
    for i in (2, 3, 4):
        np.testing.assert_array_equal(seq.T_w_c[i], seq.T_w_c[1])
        np.testing.assert_array_equal(seq.images[i], seq.images[1])
    assert not np.array_equal(seq.T_w_c[5], seq.T_w_c[4])
    assert not np.array_equal(seq.T_w_c[1], seq.T_w_c[0])
    assert seq.static_frames == (2, 3, 4)


def test_brightness_change():
    kw = dict(num_moving=0, static_spans=[(1, 12)])
    flat = render_sequence("room", 12, 32, 40, seed=0, **kw).images.mean(axis=(1, 2, 3))
    lit = render_sequence("room", 12, 32, 40, seed=0, brightness_change=0.3, **kw).images.mean(axis=(1, 2, 3))
    assert np.ptp(flat[1:]) == 0
    assert np.ptp(lit) > 10


def test_save_load_round_trip(tmp_path):
    seq = render_sequence("corridor", 3, 32, 96, seed=2, static_spans=[(1, 2)], brightness_change=0.1)
    folder = save_sequence(seq, tmp_path / "seq")
    assert (folder / "images" / "000000.png").is_file()
    back = load_sequence(folder)
    for name in ("images", "depths", "T_w_c", "K", "motion_masks", "gains"):
        a, b = getattr(seq, name), getattr(back, name)
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b), name
    assert (back.scene, back.seed, back.max_depth, back.static_frames) == (seq.scene, seq.seed, seq.max_depth,
                                                                           seq.static_frames)
    assert back.params == seq.params


def test_progress_bar_runs(capsys):
    seq = render_sequence("room", 2, 16, 16, progress=True)
    assert len(seq) == 2


@pytest.mark.parametrize("kwargs, name", [
    (dict(scene="street"), "scene"),
    (dict(num_frames=0), "num_frames"),
    (dict(height=4), "height"),
    (dict(width=7), "width"),
    (dict(static_spans=[(2, 9)]), "static_spans"),
    (dict(static_spans=[(3, 3)]), "static_spans"),
    (dict(brightness_change=-0.1), "brightness_change"),
    (dict(num_moving=-1), "num_moving"),
    (dict(speed=0.0), "speed"),
    (dict(seed=-1), "seed"),
    (dict(antialias=1), "antialias"),
])
def test_bad_inputs(kwargs, name):
    args = dict(scene="corridor", num_frames=4, height=16, width=32) | kwargs
    with pytest.raises(ValueError, match=name):
        render_sequence(**args)


def test_unknown_scene_lists_valid_ones():
    with pytest.raises(ValueError, match="corridor.*room"):
        render_sequence("street", 2, 16, 16)


def test_primitive_distances_exact():
    from scdepth_mini.data.raycast import Box, Cylinder, Plane, Sphere, surface_distance
    from scdepth_mini.data.scenes import rot_y
    mat = None  # distance never reads the material
    plane = Plane(np.array([0.0, -1.0, 0.0]), -1.5, mat)  # the road y = 1.5
    np.testing.assert_allclose(plane.distance(np.array([[3.0, 1.0, 7.0], [0.0, 2.0, 0.0]])), [0.5, 0.5])
    cyl = Cylinder((80.0, 0.0), 74.0, False, mat)
    np.testing.assert_allclose(cyl.distance(np.array([[80.0, 5.0, 0.0], [0.0, 0.0, 0.0], [80.0, 0.0, 76.0]])),
                               [74.0, 6.0, 2.0])
    sph = Sphere(np.array([1.0, 2.0, 3.0]), 0.5, mat)
    np.testing.assert_allclose(sph.distance(np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 5.0]])), [0.5, 1.5])
    R = rot_y(np.pi / 6)
    box = Box(np.array([1.0, 0.0, 2.0]), R, np.array([1.0, 2.0, 3.0]), mat)
    local = np.array([[0.0, 0.0, 0.0],      # centre: nearest face is 1 m away (x)
                      [0.0, 0.0, 3.5],      # 0.5 m beyond the +z face
                      [1.3, 2.4, 0.0],      # outside an edge: sqrt(0.3² + 0.4²)
                      [0.5, 1.9, 0.0]])     # inside, 0.1 m under the +y face
    np.testing.assert_allclose(box.distance(local @ R.T + box.centre), [1.0, 0.5, 0.5, 0.1], atol=1e-12)
    np.testing.assert_allclose(surface_distance([plane, sph], np.array([[1.0, 2.0, 3.0]])), [0.5])
    with pytest.raises(ValueError, match=r"p: expected points of shape \(M,3\)"):
        surface_distance([plane], np.zeros((4, 2)))


@pytest.mark.parametrize("scene", SCENES)
def test_static_surfaces_hold_every_static_pixel(scene):
    from scdepth_mini.data.raycast import surface_distance
    from scdepth_mini.data.scenes import static_primitives
    H, W = SMALL[scene]
    seq = render_sequence(scene, 3, H, W, seed=4, num_moving=1)
    prims = static_primitives(scene, 4)
    for i in range(3):
        pts = backproject_world(seq, i)[~seq.motion_masks[i]]  # (M,3) static pixels
        rel = surface_distance(prims, pts) / seq.depths[i][~seq.motion_masks[i]]
        assert rel.max() < 1e-5  # float32 depth: relative precision
        centre = seq.T_w_c[i][:3, 3]
        behind = centre + 1.05 * (pts - centre)  # 5 % further along each ray: off the surfaces
        assert np.median(surface_distance(prims, behind) / seq.depths[i][~seq.motion_masks[i]]) > 1e-3
    with pytest.raises(ValueError, match="scene: expected one of"):
        static_primitives("garden", 0)


class TestObjectSpeed:
    def test_default_is_unchanged_and_zero_parks_the_objects(self):
        a = render_sequence("corridor", 3, 32, 104, seed=2)
        b = render_sequence("corridor", 3, 32, 104, seed=2, object_speed=1.0)
        assert np.array_equal(a.images, b.images) and np.array_equal(a.motion_masks, b.motion_masks)
        still = render_sequence("room", 3, 32, 40, seed=1, static_spans=[(1, 3)], object_speed=0.0)
        moving = render_sequence("room", 3, 32, 40, seed=1, static_spans=[(1, 3)])
        assert np.array_equal(still.images[1], still.images[2])
        assert not np.array_equal(moving.motion_masks[1], moving.motion_masks[2])

    def test_doubling_the_speed_doubles_the_displacement(self):
        from scdepth_mini.data.scenes import build_layout
        _, one = build_layout("corridor", 4, 1, 1.0)
        _, two = build_layout("corridor", 4, 1, 2.0)
        assert two[0].rate == 2 * one[0].rate
        step = lambda m: np.linalg.norm(m.place(1).centre - m.place(0).centre)  # noqa: E731
        assert step(two[0]) == pytest.approx(2 * step(one[0]), rel=1e-4)  # chords of a large ring

    @pytest.mark.parametrize("bad", [float("nan"), "fast", True])
    def test_bad_object_speed(self, bad):
        with pytest.raises(ValueError, match="object_speed must be a finite number"):
            render_sequence("room", 2, 16, 16, object_speed=bad)
