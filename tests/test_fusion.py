"""Tests for scdepth_mini.fusion: TSDF integration, marching-cubes meshes, PLY files, input checks.

Expected values come from the geometry of the test scenes (a plane at a known depth, an
analytic sphere), never from the code's own output.
"""
import numpy as np
import pytest

from scdepth_mini.fusion import DEFAULT_MAX_BYTES, Mesh, TSDFVolume, frustum_bounds, fuse, read_ply, write_ply
from scdepth_mini.fusion import tsdf as tsdf_module

H, W = 48, 64
K = np.array([[50.0, 0.0, (W - 1) / 2], [0.0, 50.0, (H - 1) / 2], [0.0, 0.0, 1.0]])
VOXEL = 0.05


def look_at(centre, target):
    """T_w_c (4,4) of an OpenCV camera at ``centre`` looking at ``target`` (world y down)."""
    z = np.asarray(target, float) - centre
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = centre
    return T


def sphere_depth(T_w_c, c, r, K=K, hw=(H, W)):
    """Analytic z-depth (H,W) of the sphere (centre c, radius r) seen by T_w_c; 0 where missed."""
    u, v = np.meshgrid(np.arange(hw[1], dtype=float), np.arange(hw[0], dtype=float))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1) @ T_w_c[:3, :3].T
    oc = T_w_c[:3, 3] - c
    a, b = (rays * rays).sum(-1), rays @ oc
    disc = b * b - a * (oc @ oc - r * r)
    t = (-b - np.sqrt(np.maximum(disc, 0))) / a  # ray parameter = z-depth (camera rays have z = 1)
    return np.where(disc > 0, t, 0.0).astype(np.float32)


def plane_volume():
    return TSDFVolume.from_bounds([-1.0, -1.0, 1.0], [1.0, 1.0, 3.0], VOXEL)


def test_fronto_parallel_plane_at_its_depth():
    vol = plane_volume()
    vol.integrate(np.full((H, W), 2.013, np.float32), np.zeros((H, W, 3), np.uint8), K, np.eye(4))
    mesh = vol.extract_mesh()
    assert len(mesh.faces) > 1000
    np.testing.assert_allclose(mesh.vertices[:, 2], 2.013, atol=0.01 * VOXEL)  # no surface elsewhere
    half_x = 2.013 * (W / 2) / K[0, 0]  # the frustum's half width at the plane exceeds the volume
    assert mesh.vertices[:, 0].max() > 1.0 - VOXEL and half_x > 1.0


def test_sphere_from_several_poses_and_the_pose_direction():
    c, r, voxel = np.array([0.3, -0.2, 0.5]), 0.5, 0.03
    K2, hw = np.array([[100.0, 0.0, 63.5], [0.0, 100.0, 47.5], [0.0, 0.0, 1.0]]), (96, 128)  # 1.5 cm pixels at 1.5 m
    poses = np.stack([look_at(c + 2.0 * np.array([np.cos(a), 0.3 * np.sin(3 * a), np.sin(a)]), c)
                      for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)])
    depths = np.stack([sphere_depth(T, c, r, K2, hw) for T in poses])
    mesh = fuse(depths, None, K2, poses, voxel, bounds=(c - r - 0.2, c + r + 0.2)).extract_mesh()
    err = np.abs(np.linalg.norm(mesh.vertices - c, axis=1) - r) / voxel
    assert len(mesh.vertices) > 2000
    # nearest-pixel sampling of a convex depth map reads slightly short depths: a small outward bias
    assert np.median(err) < 0.12 and np.percentile(err, 90) < 0.35 and err.max() < 1.0
    tri = mesh.vertices[mesh.faces]  # (F,3,3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert ((normal * (tri.mean(1) - c)).sum(1) > 0).mean() > 0.99  # normals point to free space


def test_weights_average_two_depths_and_colours():
    vol = plane_volume()
    img1, img2 = np.full((H, W, 3), 40, np.uint8), np.full((H, W, 3), (200, 100, 60), np.uint8)
    vol.integrate(np.full((H, W), 2.0, np.float32), img1, K, np.eye(4))
    vol.integrate(np.full((H, W), 2.1, np.float32), img2, K, np.eye(4))
    k = np.arange(vol.shape[2])
    z = 1.0 + (k + 0.5) * VOXEL  # voxel centres on the optical axis column
    i, j = vol.shape[0] // 2, vol.shape[1] // 2
    tr = vol.trunc
    seen1, seen2 = 2.0 - z > -tr, 2.1 - z > -tr
    want = np.where(seen1 & seen2, (np.minimum(1, (2.0 - z) / tr) + np.minimum(1, (2.1 - z) / tr)) / 2,
                    np.where(seen2, np.minimum(1, (2.1 - z) / tr), 1.0))
    np.testing.assert_allclose(vol.tsdf[i, j], want, atol=1e-6)
    np.testing.assert_array_equal(vol.weight[i, j], seen1.astype(float) + seen2)
    mesh = vol.extract_mesh()
    np.testing.assert_allclose(mesh.vertices[:, 2], 2.05, atol=1e-4)
    np.testing.assert_array_equal(np.unique(mesh.colors, axis=0), [[120, 70, 50]])  # the means


def test_frustum_culling_and_chunks_change_nothing(monkeypatch):
    T = look_at(np.array([0.4, -0.3, -0.2]), np.array([0.0, 0.1, 2.0]))
    depth = np.full((H, W), 2.2, np.float32)
    depth[10:20, 30:50] = 1.6
    img = np.random.default_rng(0).integers(0, 256, (H, W, 3), dtype=np.uint8)
    fast = plane_volume()
    fast.integrate(depth, img, K, T)
    monkeypatch.setattr(TSDFVolume, "_frustum_block", lambda self, *a: [(0, n) for n in self.shape])
    monkeypatch.setattr(tsdf_module, "CHUNK_VOXELS", 1000)
    full = plane_volume()
    full.integrate(depth, img, K, T)
    assert fast.num_observed > 10000
    np.testing.assert_array_equal(fast.weight, full.weight)
    np.testing.assert_array_equal(fast.tsdf, full.tsdf)
    np.testing.assert_array_equal(fast.color, full.color)


def test_depth_zero_and_max_depth_are_skipped():
    vol = plane_volume()
    depth = np.full((H, W), 2.5, np.float32)
    depth[:, : W // 2] = 0.0
    vol.integrate(depth, np.zeros((H, W, 3), np.uint8), K, np.eye(4), max_depth=2.4)
    assert vol.num_observed == 0
    with pytest.raises(ValueError, match="nothing integrated"):
        vol.extract_mesh()
    vol.integrate(depth, np.zeros((H, W, 3), np.uint8), K, np.eye(4))
    assert vol.extract_mesh().vertices[:, 0].min() >= -1e-9  # only the measured half: u ≥ 32 is x ≥ 0


def test_ply_round_trip(tmp_path):
    vol = plane_volume()
    vol.integrate(np.full((H, W), 2.013, np.float32), np.full((H, W, 3), (9, 99, 199), np.uint8), K, np.eye(4))
    mesh = vol.extract_mesh()
    for binary in (True, False):
        back = read_ply(write_ply(tmp_path / f"m{binary}.ply", mesh, binary=binary))
        np.testing.assert_allclose(back.vertices, mesh.vertices, rtol=1e-6, atol=1e-6)
        np.testing.assert_array_equal(back.faces, mesh.faces)
        np.testing.assert_array_equal(back.colors, mesh.colors)
    assert (tmp_path / "mTrue.ply").read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")


def test_memory_refusal_before_allocating():
    with pytest.raises(ValueError, match=r"1000x1000x1000 volume needs 19073\.5 MiB, over max_bytes = 2048\.0 MiB"):
        TSDFVolume(np.zeros(3), (1000, 1000, 1000), 0.01)
    assert DEFAULT_MAX_BYTES == 2 ** 31
    with pytest.raises(ValueError, match="max_bytes = 1.0 MiB"):
        TSDFVolume.from_bounds([0, 0, 0], [1, 1, 1], 0.02, max_bytes=2 ** 20)  # 50³ voxels x 20 B


def test_empty_surface_gives_an_empty_mesh():
    vol = plane_volume()
    vol.integrate(np.full((H, W), 9.0, np.float32), np.zeros((H, W, 3), np.uint8), K, np.eye(4))
    mesh = vol.extract_mesh()  # everything observed is free space, closer than the wall at 9 m
    assert vol.num_observed > 0 and mesh.vertices.shape == (0, 3) and mesh.faces.shape == (0, 3)


def test_frustum_bounds_hold_the_points():
    T = look_at(np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 1.0]))
    lo, hi = frustum_bounds(np.full((1, H, W), 2.0, np.float32), K, T[None], stride=1, margin=0.1)
    corner_x = 2.0 * (np.array([0, W - 1]) - K[0, 2]) / K[0, 0]  # camera x of the outer pixel columns
    pts_w = np.array([[x, y, 2.0] for x in corner_x for y in 2.0 * (np.array([0, H - 1]) - K[1, 2]) / K[1, 1]])
    pts_w = pts_w @ T[:3, :3].T
    np.testing.assert_allclose(lo, np.minimum(pts_w.min(0), 0) - 0.1, atol=1e-9)
    np.testing.assert_allclose(hi, np.maximum(pts_w.max(0), 0) + 0.1, atol=1e-9)


def _bad_integrate(vol, **kw):
    args = dict(depth=np.full((H, W), 2.0, np.float32), img=np.zeros((H, W, 3), np.uint8), K=K, T_w_c=np.eye(4))
    args.update(kw)
    vol.integrate(**args)


NON_RIGID = np.diag([1.0, 2.0, 1.0, 1.0])
NAN_POSE = np.eye(4)
NAN_POSE[0, 3] = np.nan


@pytest.mark.parametrize("kw, match", [
    (dict(depth=np.full((1, H, W), 2.0)), r"depth: expected a real array of shape \(H,W\)"),
    (dict(depth=np.full((H, W), np.nan)), "depth: expected finite depths"),
    (dict(depth=np.full((H, W), -1.0)), "depth: expected depths ≥ 0"),
    (dict(img=np.zeros((H, W, 3), np.float32)), r"img: expected a uint8 numpy array of shape \(48, 64, 3\)"),
    (dict(img=None), "img: expected a .* this volume keeps colour"),
    (dict(K=np.eye(4)), r"K: expected shape \(3,3\), got \(4, 4\)"),
    (dict(K=-K), "K: expected finite pinhole intrinsics"),
    (dict(T_w_c=NON_RIGID), "T_w_c: expected a rotation"),
    (dict(T_w_c=NAN_POSE), "T_w_c: expected finite values"),
    (dict(T_w_c=np.eye(3)), r"T_w_c: expected shape \(N,4,4\) or \(N,3,4\)"),
    (dict(max_depth=-1.0), "max_depth: expected a finite number > 0"),
])
def test_integrate_bad_inputs(kw, match):
    with pytest.raises(ValueError, match=match):
        _bad_integrate(plane_volume(), **kw)


@pytest.mark.parametrize("call, match", [
    (lambda: TSDFVolume(np.zeros(3), (10, 10, 10), -0.1), "voxel_size: expected a finite number > 0, got -0.1"),
    (lambda: TSDFVolume(np.zeros(2), (10, 10, 10), 0.1), "origin: expected 3 finite numbers"),
    (lambda: TSDFVolume(np.zeros(3), (10, 10), 0.1), "shape: expected 3 integers"),
    (lambda: TSDFVolume(np.zeros(3), (10, 10, 10), 0.1, trunc=np.inf), "trunc: expected a finite number > 0"),
    (lambda: TSDFVolume.from_bounds([0, 0, 0], [1, -1, 1], 0.1), "hi: expected every coordinate > lo"),
    (lambda: TSDFVolume(np.zeros(3), (4, 4, 4), 0.1, color=False).integrate(
        np.ones((4, 4)), np.zeros((4, 4, 3), np.uint8), K, np.eye(4)), "img: expected None"),
    (lambda: fuse(np.ones((2, H, W)), None, K, np.stack([np.eye(4)] * 3), 0.1), r"depths: expected .* \(3,H,W\)"),
    (lambda: fuse(np.ones((1, H, W)), np.zeros((1, H, W), np.uint8), K, np.eye(4)[None], 0.1),
     r"images: expected a uint8 array of shape \(1, 48, 64, 3\)"),
    (lambda: fuse(np.ones((1, H, W)), None, K, np.eye(4)[None], 0.1, bounds=[0, 1, 2]), "bounds: expected"),
    (lambda: Mesh(np.zeros((2, 3)), np.array([[0, 1, 2]]), np.zeros((2, 3), np.uint8)), "faces: expected indices"),
])
def test_constructor_and_fuse_bad_inputs(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_fuse_without_colour_and_with_progress(capsys):
    vol = fuse(np.full((2, H, W), 2.0, np.float32), None, K, np.stack([np.eye(4)] * 2), VOXEL,
               progress=True, max_depth=5.0)
    assert vol.color is None and vol.weight.max() == 2
    mesh = vol.extract_mesh()
    np.testing.assert_allclose(mesh.vertices[:, 2], 2.0, atol=1e-4)
    np.testing.assert_array_equal(np.unique(mesh.colors), [128])
    assert "fuse" in capsys.readouterr().err


def test_read_ply_of_another_writer(tmp_path):
    text = ("ply\nformat ascii 1.0\ncomment written by hand\nelement vertex 3\nproperty double x\n"
            "property double y\nproperty double z\nelement face 1\nproperty list uchar uint vertex_index\n"
            "end_header\n0 0 0\n1 0 0\n0 1 0.5\n3 0 1 2\n")
    (tmp_path / "t.ply").write_text(text)
    mesh = read_ply(tmp_path / "t.ply")
    np.testing.assert_array_equal(mesh.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0.5]])
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2]])
    np.testing.assert_array_equal(mesh.colors, np.full((3, 3), 128))
    (tmp_path / "q.ply").write_text(text.replace("3 0 1 2", "4 0 1 2 0"))
    with pytest.raises(ValueError, match="triangles only"):
        read_ply(tmp_path / "q.ply")
    (tmp_path / "x.ply").write_text("solid stl\n")
    with pytest.raises(ValueError, match="is not a PLY file"):
        read_ply(tmp_path / "x.ply")
