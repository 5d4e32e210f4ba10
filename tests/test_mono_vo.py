"""Tests of slam/mono_vo.py: the classic monocular VO baseline on rendered sequences.

One corridor clip (90 frames, 128x416, ~0.6 m/frame forward along an 80 m-radius ring road,
so ~53 m of path and ~30 deg of turn) is rendered once and run twice (unit scale, GT scale).
"""
from __future__ import annotations

import numpy as np
import pytest

from scdepth_mini.data.synthetic import render_sequence
from scdepth_mini.metrics.trajectory import ate
from scdepth_mini.slam.mono_vo import MonoVO, run_mono_vo, scale_drift, tracked_ate

N = 90


@pytest.fixture(scope="module")
def corridor():
    return render_sequence("corridor", N, 128, 416, seed=0)


@pytest.fixture(scope="module")
def unit_run(corridor):
    return run_mono_vo(corridor.images, corridor.K)


def gt_distance(seq):
    """The caller's scale oracle: GT distance between two frames (like an odometer)."""
    p = seq.T_w_c[:, :3, 3]
    return lambda i, j: float(np.linalg.norm(p[j] - p[i]))


@pytest.fixture(scope="module")
def gt_scale_run(corridor):
    return run_mono_vo(corridor.images, corridor.K, scale=gt_distance(corridor))


def test_result_fields_have_per_frame_shapes(unit_run):
    r = unit_run
    assert r.T_w_c.shape == (N, 4, 4) and r.T_w_c.dtype == np.float64
    for a in (r.tracked, r.inliers, r.seconds, r.segment):
        assert a.shape == (N,)
    assert len(r.state) == N and set(r.state) <= {"INIT", "OK", "LOST"}
    assert (r.seconds > 0).all()
    # poses exist exactly where the state is OK
    assert np.array_equal(r.valid, np.array([s == "OK" for s in r.state]))


def test_initialisation_waits_for_parallax(unit_run):
    r = unit_run
    # frame 1 moves the image by ~1.7 px median: below the 5 px parallax threshold
    assert r.initialized_at >= 2
    # at 0.6 m/frame the 5 px median parallax comes within a few metres of travel
    assert r.initialized_at <= 20
    # frame 0 is the reference: the world frame, known once the map exists
    assert np.allclose(r.T_w_c[0], np.eye(4)) and r.state[0] == "OK"
    assert all(s == "INIT" for s in r.state[1:r.initialized_at])
    assert np.isnan(r.T_w_c[1:r.initialized_at]).all()
    assert r.tracked[r.initialized_at] >= 50  # min_points triangulated at init


def test_tracks_the_whole_clip_with_enough_points(unit_run):
    r = unit_run
    after = slice(r.initialized_at, N)
    assert all(s == "OK" for s in r.state[after]), "the corridor is textured: no frame should be lost"
    assert (r.inliers[after] >= 15).all() and (r.tracked[after] >= r.inliers[after]).all()


def test_sim3_ate_is_a_small_fraction_of_the_path(corridor, unit_run):
    # Bound 8 % of the path: a mono VO without bundle adjustment drifts a few % over ~50 m;
    # swapped pose directions, frames off by one or a per-frame scale reset give errors of
    # the order of the turn's sagitta (L²/8R ≈ 4.4 m ≈ 8 %) or the path itself.
    err, length = tracked_ate(corridor.T_w_c, unit_run, align="sim3")
    assert length > 40
    assert err < 0.08 * length
    # and the estimate knows the road turns: the yaw from first to last frame matches GT
    v = np.flatnonzero(unit_run.valid)[[0, -1]]

    def turn(T):
        R = T[v[0], :3, :3].T @ T[v[1], :3, :3]
        return np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
    assert turn(corridor.T_w_c) > 20
    assert abs(turn(unit_run.T_w_c) - turn(corridor.T_w_c)) < 5


def test_unit_scale_is_the_init_baseline(unit_run):
    r = unit_run
    baseline = np.linalg.norm(r.T_w_c[r.initialized_at, :3, 3] - r.T_w_c[0, :3, 3])
    assert r.scale == 1.0 and baseline == pytest.approx(1.0, abs=1e-9)


def test_gt_scale_makes_se3_ate_small_over_a_short_span(corridor, gt_scale_run, unit_run):
    r, gt = gt_scale_run, corridor.T_w_c
    i, j = 0, r.initialized_at
    assert r.scale == pytest.approx(np.linalg.norm(gt[j, :3, 3] - gt[i, :3, 3]))
    idx = np.flatnonzero(r.valid)[:20]  # ~15 m of road after the scale was given
    span = np.linalg.norm(gt[idx[-1], :3, 3] - gt[idx[0], :3, 3])
    # 10 % of the span: the scale is right at init and drifts by less than that in 15 m.
    # A scale off by a factor s on a straight span L gives se3 ATE ≈ |1 − s|·L/√12; the
    # unit-scale run has s ≈ 1/3.6 (the init baseline is ~3.6 m), i.e. ≈ 0.2·L.
    assert ate(gt[idx], r.T_w_c[idx], align="se3") < 0.10 * span
    assert ate(gt[idx], unit_run.T_w_c[idx], align="se3") > 0.12 * span


def test_scale_drift_is_measurable(corridor, gt_scale_run):
    d = scale_drift(corridor.T_w_c, gt_scale_run.T_w_c, step=10)
    assert len(d.ratio) >= 7
    assert abs(d.ratio[0] - 1) < 0.3  # the first segment holds the GT-scaled init pair
    assert d.spread > 1.05  # no BA, no loop closure: the scale wanders along 50 m


def test_static_clip_never_initialises():
    seq = render_sequence("corridor", 12, 64, 208, seed=1, static_spans=[(0, 12)], num_moving=0)
    r = run_mono_vo(seq.images, seq.K)
    assert r.state == ("INIT",) * 12 and r.initialized_at == -1 and r.inits == ()
    assert np.isnan(r.T_w_c).all() and not r.valid.any() and np.isnan(r.scale)
    assert (r.tracked == 0).all() and (r.segment == -1).all()
    with pytest.raises(ValueError, match="tracked frames"):
        tracked_ate(seq.T_w_c, r)


def test_track_returns_none_until_initialised():
    seq = render_sequence("corridor", 3, 64, 208, seed=2, static_spans=[(0, 3)], num_moving=0)
    vo = MonoVO(seq.K, n_features=500)
    assert [vo.track(img) for img in seq.images] == [None, None, None]
    assert vo.state == "INIT"


# ---------------------------------------------------------------- scale_drift on known input

def line(n, x):
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3] = x
    return T


def test_scale_drift_constant_scale_is_no_drift():
    gt = line(41, np.arange(41.0))
    d = scale_drift(gt, line(41, 0.5 * np.arange(41.0)), step=10)
    assert np.allclose(d.ratio, 0.5) and d.drift == pytest.approx(1) and d.spread == pytest.approx(1)


def test_scale_drift_growing_scale_and_untracked_frames():
    i = np.arange(41.0)
    est = line(41, i + 0.01 * i ** 2)  # segment (i, i+10): ratio 1.1 + 0.02 i
    assert np.allclose(scale_drift(line(41, i), est, 10).ratio, [1.1, 1.3, 1.5, 1.7])
    est[20] = np.nan  # segments starting at 10 and 20 touch frame 20
    d = scale_drift(line(41, i), est, 10)
    assert np.array_equal(d.start, [0, 30]) and d.drift == pytest.approx(1.7 / 1.1)


# ---------------------------------------------------------------- bad inputs

K_OK = np.array([[100.0, 0, 32], [0, 100, 24], [0, 0, 1]])
IMGS = np.zeros((2, 48, 64, 3), np.uint8)


@pytest.mark.parametrize("kwargs, match", [
    (dict(K=np.eye(4)), "K: expected"),
    (dict(K=np.array([[-1.0, 0, 1], [0, 1, 1], [0, 0, 1]])), "K: expected"),
    (dict(n_features=3), "n_features"),
    (dict(min_parallax_px=-1), "min_parallax_px"),
    (dict(min_points=2.5), "min_points"),
    (dict(ratio=1.5), "ratio"),
    (dict(scale=0.0), "scale"),
    (dict(scale="metres"), "scale"),
])
def test_bad_arguments_name_themselves(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MonoVO(**{"K": K_OK, **kwargs})


@pytest.mark.parametrize("images", [IMGS.astype(np.float32), IMGS[0], IMGS[..., :1], IMGS[:0]])
def test_bad_images(images):
    with pytest.raises(ValueError, match="images: expected"):
        run_mono_vo(images, K_OK)


def test_bad_track_image_and_size_change():
    vo = MonoVO(K_OK)
    with pytest.raises(ValueError, match="img: expected"):
        vo.track(np.zeros((48, 64), np.uint8))
    vo.track(IMGS[0])
    with pytest.raises(ValueError, match=r"img: expected the first frame's shape \(48, 64, 3\)"):
        vo.track(np.zeros((32, 64, 3), np.uint8))


def test_scale_oracle_must_return_a_positive_length(corridor):
    with pytest.raises(ValueError, match="scale"):
        run_mono_vo(corridor.images[:25], corridor.K, scale=lambda i, j: -1.0)


def test_scale_drift_bad_inputs():
    gt = line(41, np.arange(41.0))
    with pytest.raises(ValueError, match="est_T_w_c"):
        scale_drift(gt, gt[:10])
    with pytest.raises(ValueError, match="step"):
        scale_drift(gt, gt, step=0)
    with pytest.raises(ValueError, match="est_T_w_c: expected >= 2 segments"):
        scale_drift(gt, np.full_like(gt, np.nan))
