"""slam/two_view.py: reprojection error, triangulation gates and ratio matching on constructed data."""
from __future__ import annotations

import cv2
import numpy as np

from scdepth_mini.slam.two_view import ratio_matches, reprojection_error, triangulate

K = np.array([[200.0, 0, 80], [0, 200.0, 60], [0, 0, 1]])


def _pose(t):
    T = np.eye(4)
    T[:3, 3] = t
    return T


def _pixels(X, T_c_w):
    p = X @ T_c_w[:3, :3].T + T_c_w[:3, 3]
    return (p @ K.T)[:, :2] / p[:, 2:]


def test_reprojection_error_is_zero_on_exact_pixels_and_inf_behind():
    X = np.array([[0.5, -0.2, 4.0], [1.0, 0.0, -2.0], [0.0, 0.0, 3.0]])
    uv = np.array([[80 + 200 * 0.5 / 4, 60 - 200 * 0.2 / 4], [0.0, 0.0], [83.0, 64.0]])  # hand-projected
    err = reprojection_error(K, np.eye(4), X, uv)
    assert err[0] < 1e-12
    assert np.isinf(err[1])  # behind the camera
    assert abs(err[2] - 5.0) < 1e-12  # a 3-4-5 pixel offset


def test_triangulate_recovers_points_and_applies_the_gates():
    rng = np.random.default_rng(0)
    X = np.c_[rng.uniform(-2, 2, (40, 2)), rng.uniform(4, 8, 40)]
    T1, T2 = np.eye(4), _pose([-0.5, 0, 0])  # camera 2 sits 0.5 m to the right
    uv1, uv2 = _pixels(X, T1), _pixels(X, T2)
    est, good = triangulate(K, T1, T2, uv1, uv2, max_px=1.0, min_cos=np.cos(np.radians(1.0)))
    assert good.all() and np.abs(est - X).max() < 1e-6
    uv2_bad = uv2.copy()
    uv2_bad[0] += [0.0, 5.0]  # inconsistent rows: the point cannot reproject within 1 px
    _, good = triangulate(K, T1, T2, uv1, uv2_bad, max_px=1.0, min_cos=np.cos(np.radians(1.0)))
    assert not good[0] and good[1:].all()
    # the same pixels with a 2 mm baseline: rays nearly parallel, all rejected by the angle gate
    T_tiny = _pose([-0.002, 0, 0])
    _, good = triangulate(K, T1, T_tiny, uv1, _pixels(X, T_tiny), max_px=1.0, min_cos=np.cos(np.radians(1.0)))
    assert not good.any()


def test_ratio_matches_keeps_distinctive_one_to_one_pairs():
    rng = np.random.default_rng(1)
    b = rng.integers(0, 256, (30, 32), dtype=np.uint8)
    a = b[[4, 9, 9, 17]].copy()  # rows 1 and 2 are the same descriptor: both want b[9]
    a[3, :4] ^= 0xFF  # 32 bits off: still far closer to b[17] than to any random row (~128 bits)
    ia, ib = ratio_matches(cv2.BFMatcher(cv2.NORM_HAMMING), a, b, ratio=0.8)
    pairs = sorted(zip(ib.tolist(), ia.tolist()))
    assert [p[0] for p in pairs] == [4, 9, 17]  # one a per b keypoint
    assert dict(pairs)[4] == 0 and dict(pairs)[17] == 3 and dict(pairs)[9] in (1, 2)
    ia, ib = ratio_matches(cv2.BFMatcher(cv2.NORM_HAMMING), a[:1], b, ratio=0.8)
    assert len(ia) == len(ib) == 0  # fewer than two descriptors: no ratio test possible
