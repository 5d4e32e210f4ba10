"""Area-sampled pixels (raycast.shade with pixel_steps): the box filter, ray differentials, renders.

References are independent of the analytic filter: numerical averages of a sinusoid over
the pixel, hit points of neighbouring rays, and point-sampled renders at 8x the size
averaged down to one pixel each (what a camera's pixel integrates).
"""
import numpy as np
import pytest

from scdepth_mini.data import render_sequence
from scdepth_mini.data.raycast import Box, Cylinder, Material, Plane, Sphere, _footprint, texture
from scdepth_mini.data.scenes import intrinsics


def one_wave(freq, phase=0.3):
    return Material(np.zeros(3), np.asarray([freq], float), np.array([phase]), np.ones((1, 3)))


def test_texture_footprint_is_the_mean_over_the_pixel():
    rng = np.random.default_rng(0)
    mat = one_wave([9.0, -4.0, 2.5])
    q = rng.normal(size=(20, 3))
    du, dv = 0.3 * rng.normal(size=(20, 3)), 0.3 * rng.normal(size=(20, 3))
    s = (np.arange(200) + 0.5) / 200 - 0.5  # midpoint rule over [-1/2, 1/2]^2 of the pixel
    sub = q[:, None, None] + s[None, :, None, None] * du[:, None, None] + s[None, None, :, None] * dv[:, None, None]
    mean = np.sin(sub @ mat.freqs[0] + mat.phases[0]).mean((1, 2))
    got = texture(mat, q, (du, dv))[:, 0]
    np.testing.assert_allclose(got, mean, atol=2e-4)
    np.testing.assert_allclose(texture(mat, q)[:, 0], np.sin(q @ mat.freqs[0] + 0.3), atol=1e-5)  # point sample


def rotation(axis_angle):
    """Rodrigues: (3,) axis * angle -> (3,3)."""
    a = np.asarray(axis_angle, float)
    th, k = np.linalg.norm(a), a / np.linalg.norm(a)
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * Kx + (1 - np.cos(th)) * Kx @ Kx


R_CAM, R_BOX = rotation([0.04, -0.06, 0.03]), rotation([0.7, 0.4, -0.5])  # camera looks along about +z
N_PLANE = np.array([0.1, -0.2, -0.95]) / np.linalg.norm([0.1, -0.2, -0.95])  # faces the camera, 8 m ahead
PRIMS = {
    "plane": Plane(N_PLANE, float(N_PLANE @ [0, 0, 8.0]), one_wave([1, 1, 1])),
    "sphere": Sphere(np.array([0.3, 0.1, 6.0]), 2.0, one_wave([1, 1, 1])),
    "box": Box(np.array([0.0, 0.0, 7.0]), R_BOX, np.array([2.0, 2.5, 1.5]), one_wave([1, 1, 1])),
    "cylinder, inside": Cylinder((0.5, 9.0), 12.0, True, one_wave([1, 1, 1])),
    "cylinder, outside": Cylinder((1.0, 14.0), 5.0, False, one_wave([1, 1, 1])),
}


@pytest.mark.parametrize("name", PRIMS)
def test_footprint_matches_neighbouring_rays(name):
    """dq per pixel step from the tangent plane = central difference of q at the next rays' hits."""
    prim, origin = PRIMS[name], np.array([0.1, -0.2, 0.0])
    K = intrinsics("room", 48, 64)
    Kinv = np.linalg.inv(K)
    uv = np.stack(np.meshgrid(np.arange(24, 40, 2.0), np.arange(16, 32, 2.0)), -1).reshape(-1, 2)
    h = 1e-3  # pixels

    def hit(uv_):
        d = np.concatenate([uv_, np.ones((len(uv_), 1))], 1) @ (R_CAM @ Kinv).T  # (M,3) world
        t = prim.intersect(origin, d)
        return origin + t[:, None] * d, d, t

    p, d, t = hit(uv)
    assert np.isfinite(t).all(), "test rays must hit the primitive"
    normal, q, dq_dp = prim.surface(p)
    got = _footprint(normal, d, t, dq_dp, (R_CAM @ Kinv)[:, :2].T)
    for axis in (0, 1):
        e = np.zeros(2)
        e[axis] = h
        plus, minus = prim.surface(hit(uv + e)[0])[1], prim.surface(hit(uv - e)[0])[1]
        np.testing.assert_allclose(got[axis], (plus - minus) / (2 * h), rtol=1e-4, atol=1e-6 * np.abs(got[axis]).max())
    if isinstance(prim, Box):  # the hits must all lie on faces, or the box test says nothing
        assert np.abs(np.linalg.norm(normal, axis=1) - 1).max() < 1e-9


def box_average(images, f):
    """(N, fH, fW, 3) uint8 -> (N, H, W, 3) float: the mean of each f x f block."""
    n, H, W, c = images.shape
    return images.reshape(n, H // f, f, W // f, f, c).astype(float).mean((2, 4))


@pytest.mark.parametrize("scene, size, far", [("corridor", (48, 160), 10.0), ("room", (48, 64), 2.5)])
def test_antialiased_pixels_approach_the_pixel_area_mean(scene, size, far):
    """Against an 8x point-sampled render averaged per pixel, the area-sampled render errs far less
    than the point-sampled one where textures are finer than a pixel (far). Pixels on a depth edge
    are left out: the filter smooths textures, not silhouettes (8x8 block depths within 5 %)."""
    (H, W), f = size, 8
    fine = render_sequence(scene, 2, f * H, f * W, seed=1000, antialias=False)
    ref = box_average(fine.images, f)
    blocks = fine.depths.reshape(2, H, f, W, f)
    no_edge = blocks.max((2, 4)) < 1.05 * blocks.min((2, 4))
    point = render_sequence(scene, 2, H, W, seed=1000, antialias=False)
    area = render_sequence(scene, 2, H, W, seed=1000, antialias=True)
    np.testing.assert_array_equal(area.depths, point.depths)  # depth stays the pixel centre's
    np.testing.assert_array_equal(area.motion_masks, point.motion_masks)
    np.testing.assert_array_equal(area.T_w_c, point.T_w_c)
    assert area.params["antialias"] and not point.params["antialias"]
    mask = no_edge & (point.depths > far)
    assert mask.mean() > 0.2, "the view must hold far pixels"
    err_point = np.abs(point.images - ref)[mask].mean()
    err_area = np.abs(area.images - ref)[mask].mean()
    assert err_area < 0.5 * err_point, (err_area, err_point)
    assert np.abs(area.images - ref).mean() < np.abs(point.images - ref).mean()


def test_antialiasing_makes_far_pixels_consistent_across_views():
    """Where the point-sampled texture aliases (beyond ~20 m at 96x320) a pixel seen from the next frame
    keeps its colour much better with area sampling: the reason to render this way (book ch09)."""
    from test_synthetic import backproject_world, bilinear
    errs = {}
    for aa in (False, True):
        seq = render_sequence("corridor", 3, 96, 320, seed=1000, num_moving=0, antialias=aa)
        T_j_w = np.linalg.inv(seq.T_w_c[2])
        pts = backproject_world(seq, 0) @ T_j_w[:3, :3].T + T_j_w[:3, 3]
        z = pts[..., 2]
        u, v = seq.K[0, 0] * pts[..., 0] / z + seq.K[0, 2], seq.K[1, 1] * pts[..., 1] / z + seq.K[1, 2]
        ok = (z > 0) & (u >= 0) & (u <= 319) & (v >= 0) & (v <= 95) & (seq.depths[0] > 20)
        u, v = np.where(ok, u, 0), np.where(ok, v, 0)
        ok &= np.abs(bilinear(seq.depths[2].astype(float), u, v) - z) < 0.01 * z  # not occluded
        errs[aa] = np.abs(bilinear(seq.images[2].astype(float), u, v) - seq.images[0]).mean(-1)[ok].mean()
        assert ok.sum() > 1000
    assert errs[True] < 0.7 * errs[False], errs


def test_a_grazing_ray_gets_a_finite_footprint_and_a_flat_colour():
    """n . d = 0 (a ray along the surface) must not divide by zero: the footprint is huge but
    finite and the waves average out to the base colour, never NaN."""
    mat = one_wave([3.0, 0.0, 0.0])
    normal, d = np.array([[0.0, 0.0, -1.0]]), np.array([[1.0, 0.0, 0.0]])  # d in the surface's plane
    steps = np.array([[0.0, 0.0, 0.01], [0.0, 0.01, 0.0]])  # the first leaves the plane: dp along d blows up
    dq = _footprint(normal, d, np.array([5.0]), np.eye(3), steps)
    assert all(np.isfinite(x).all() for x in dq)
    rgb = texture(mat, np.zeros((1, 3)), dq)
    assert np.isfinite(rgb).all() and np.abs(rgb).max() < 1e-3
