"""Tests for scdepth_mini/metrics/depth.py: exact answers, protocols, crops, bad inputs.

Hand cases use 10×10 NYU images with GT only in the first row: the NYU "train" crop of a
10×10 image is rows int(0.9375)=0 : int(9.8125)=9 and cols int(0.640625)=0 : int(9.390625)=9,
so both protocols see the same valid pixels. The "train" protocol at equal size applies no
resize, so its answers are exact; "paper" always goes through 1/(p+1e-6) and back,
1/(1/(p+ε)+ε) ≈ p·(1 − p·ε): a relative change of about p·1e-6 (3e-5 at 30 m), hence
its tolerances (PAPER_TOL).
"""
import math

import numpy as np
import pytest
import torch

from scdepth_mini.metrics import (DepthErrorSum, ScaleConsistency, crop_box, depth_errors, resize_pred,
                                  scale_consistency, valid_mask)

PAPER_TOL = 1e-4  # relative, for depths up to ~50 m through the paper protocol's round trip
FIELDS = ("abs_diff", "abs_rel", "sq_rel", "log10", "rmse", "rmse_log", "a1", "a2", "a3")


def row_image(values, size=10):
    """(1,1,size,size) depth with ``values`` in row 0 and 0 (= no measurement) elsewhere."""
    img = np.zeros((1, 1, size, size))
    img[0, 0, 0, :len(values)] = values
    return img


def as_dict(err):
    return {k: getattr(err, k) for k in FIELDS}


class TestCrop:
    def test_kitti_garg_crop_375x1242(self):
        # 0.40810811*375 = 153.04, 0.99189189*375 = 371.96, 0.03594771*1242 = 44.65,
        # 0.96405229*1242 = 1197.35; int() truncates
        assert crop_box(375, 1242, "kitti", "paper") == (153, 371, 44, 1197)
        assert crop_box(375, 1242, "kitti", "train") == (153, 371, 44, 1197)

    def test_nyu_crops(self):
        # 0.09375*480 = 45, 0.98125*480 = 471, 0.0640625*640 = 41, 0.9390625*640 = 601
        assert crop_box(480, 640, "nyu", "train") == (45, 471, 41, 601)
        assert crop_box(480, 640, "nyu", "paper") is None

    def test_valid_mask_counts_the_crop(self):
        gt = torch.ones(1, 1, 375, 1242)
        assert int(valid_mask(gt, "kitti", "paper").sum()) == (371 - 153) * (1197 - 44)
        assert int(valid_mask(gt, "nyu", "paper").sum()) == 375 * 1242


class TestExactAnswers:
    def gt(self):
        rng = np.random.default_rng(0)
        return rng.uniform(1.0, 4.5, size=(2, 1, 30, 40))  # 2·gt stays below NYU's 10 m

    @pytest.mark.parametrize("dataset", ["kitti", "nyu"])
    def test_identical_prediction(self, dataset):
        gt = self.gt()
        err = depth_errors(gt, gt.copy(), dataset, "train")
        assert err.abs_rel == 0 and err.rmse == 0 and err.a1 == 1 and err.a3 == 1
        np.testing.assert_array_equal(err.scale, [1.0, 1.0])
        paper = depth_errors(gt, gt.copy(), dataset, "paper")
        assert paper.abs_rel < PAPER_TOL and paper.a1 == 1

    def test_double_prediction_with_median_scaling(self):
        gt = self.gt()
        err = depth_errors(gt, 2 * gt, "nyu", "train")
        assert all(v == 0 for k, v in as_dict(err).items() if not k.startswith("a"))
        assert (err.a1, err.a2, err.a3) == (1, 1, 1)
        np.testing.assert_array_equal(err.scale, [0.5, 0.5])
        paper = depth_errors(gt, 2 * gt, "nyu", "paper")
        np.testing.assert_allclose(paper.scale, [0.5, 0.5], rtol=PAPER_TOL)
        assert paper.abs_rel < PAPER_TOL

    def test_double_prediction_without_scaling(self):
        gt = self.gt()
        err = depth_errors(gt, 2 * gt, "nyu", "train", median_scaling=False)
        assert err.abs_rel == 1.0  # |g - 2g| / g
        np.testing.assert_array_equal(err.scale, [1.0, 1.0])

    def test_two_pixel_case_by_hand(self):
        # g = (2, 4), p = (1, 5): |g-p| = (1, 1), g/p = (2, 0.8)
        gt, pred = row_image([2.0, 4.0]), row_image([1.0, 5.0])
        want = dict(
            abs_diff=1.0,
            abs_rel=(1 / 2 + 1 / 4) / 2,
            sq_rel=(1 / 2 + 1 / 4) / 2,
            log10=(math.log10(2) + abs(math.log10(0.8))) / 2,
            rmse=1.0,
            rmse_log=math.sqrt((math.log(2) ** 2 + math.log(0.8) ** 2) / 2),
            a1=0.0,  # max ratios (2, 1.25): 1.25 < 1.25 is false (strict)
            a2=0.5,  # 1.25 < 1.5625 <= 2
            a3=0.5,  # 2 >= 1.953125
        )
        got = as_dict(depth_errors(gt, pred, "nyu", "train", median_scaling=False))
        for k in FIELDS:
            assert got[k] == pytest.approx(want[k], rel=1e-12, abs=1e-12), k
        # paper: the round trip moves 5 to just below 5, off the 1.25 tie, so skip a1..a3
        got = as_dict(depth_errors(gt, pred, "nyu", "paper", median_scaling=False))
        for k in FIELDS[:6]:
            assert got[k] == pytest.approx(want[k], rel=PAPER_TOL, abs=PAPER_TOL), k


class TestProtocolsDiffer:
    def test_clamp_before_or_after_scaling(self):
        # NYU max 10 m. g = (1,1,1), p = (2,2,40).
        # train: clamp -> (2,2,10), scale 1/2 -> (1,1,5): abs_rel = 4/3
        # paper: scale 1/2 -> (1,1,20), clamp -> (1,1,10): abs_rel = 9/3 = 3
        gt, pred = row_image([1.0, 1.0, 1.0]), row_image([2.0, 2.0, 40.0])
        train = depth_errors(gt, pred, "nyu", "train")
        paper = depth_errors(gt, pred, "nyu", "paper")
        assert train.abs_rel == pytest.approx(4 / 3, rel=1e-12)
        assert paper.abs_rel == pytest.approx(3.0, rel=PAPER_TOL)
        assert train.scale[0] == 0.5 and paper.scale[0] == pytest.approx(0.5, rel=PAPER_TOL)

    def test_minimum_gt_depth(self):
        # g = (0.05, 1), p = (1, 1), no scaling: paper keeps 0.05 (> 1e-3):
        # abs_rel = (0.95/0.05 + 0)/2 = 9.5; train drops it (<= 0.1): abs_rel = 0
        gt, pred = row_image([0.05, 1.0]), row_image([1.0, 1.0])
        assert depth_errors(gt, pred, "nyu", "paper", median_scaling=False).abs_rel == pytest.approx(9.5, rel=PAPER_TOL)
        assert depth_errors(gt, pred, "nyu", "train", median_scaling=False).abs_rel == 0

    def test_median_of_an_even_count(self):
        # g = (1, 3), p = (1, 1): np.median(g) = 2 (paper), torch.median(g) = 1 (train)
        gt, pred = row_image([1.0, 3.0]), row_image([1.0, 1.0])
        assert depth_errors(gt, pred, "nyu", "paper").scale[0] == pytest.approx(2.0, rel=PAPER_TOL)
        assert depth_errors(gt, pred, "nyu", "train").scale[0] == 1.0

    def test_max_depth_override(self):
        gt, pred = row_image([1.0, 1.0, 1.0]), row_image([2.0, 2.0, 40.0])
        # max 100: nothing is clamped, so train = paper = scale (1,1,20): abs_rel = 19/3
        err = depth_errors(gt, pred, "nyu", "train", max_depth=100.0)
        assert err.abs_rel == pytest.approx(19 / 3, rel=1e-12)


class TestResize:
    def test_inverse_depth_bilinear_by_hand(self):
        # p = (1, 4) -> width 4, align_corners=False: source x = (i+0.5)/2 - 0.5 =
        # (-0.25, 0.25, 0.75, 1.25), clamped to (0, 0.25, 0.75, 1); interpolated in 1/p.
        pred = torch.tensor([[[[1.0, 4.0]]]], dtype=torch.float64)
        inv = 1 / (pred[0, 0, 0] + 1e-6)
        w = torch.tensor([0.0, 0.25, 0.75, 1.0], dtype=torch.float64)
        want = 1 / ((1 - w) * inv[0] + w * inv[1] + 1e-6)
        got = resize_pred(pred, (1, 4), "paper")[0, 0, 0]
        torch.testing.assert_close(got, want, rtol=1e-12, atol=0)
        # roughly (1, 1.23, 2.29, 4): not the depth-space bilinear (1, 1.75, 3.25, 4)
        assert abs(float(got[1]) - 1 / 0.8125) < 1e-5

    def test_half_resolution_constant_stays_constant(self):
        pred = torch.full((2, 1, 4, 6), 3.0, dtype=torch.float64)
        out = resize_pred(pred, (8, 12), "paper")
        assert out.shape == (2, 1, 8, 12)
        assert float(out.max() - out.min()) < 1e-12 and abs(float(out.mean()) - 3.0) < 1e-5

    def test_train_is_nearest(self):
        pred = torch.tensor([[[[1.0, 4.0]]]], dtype=torch.float64)
        assert resize_pred(pred, (2, 4), "train")[0, 0].tolist() == [[1, 1, 4, 4], [1, 1, 4, 4]]

    def test_half_resolution_prediction_is_evaluated_at_gt_size(self):
        gt = np.full((1, 1, 20, 40), 5.0)
        err = depth_errors(gt, np.full((1, 1, 10, 20), 2.0), "kitti", "paper")
        assert err.scale[0] == pytest.approx(2.5, rel=PAPER_TOL) and err.abs_rel < PAPER_TOL


class TestInputs:
    def test_tensors_arrays_and_ranks_agree(self):
        rng = np.random.default_rng(1)
        gt = rng.uniform(1, 70, size=(2, 1, 32, 64))
        pred = rng.uniform(1, 70, size=(2, 1, 16, 32))
        ref = depth_errors(gt, pred)
        for g, p in ((torch.from_numpy(gt), torch.from_numpy(pred)), (gt[:, 0], pred[:, 0]),
                     (torch.from_numpy(gt).float(), torch.from_numpy(pred).float())):
            got = depth_errors(g, p)
            for k in FIELDS:
                assert getattr(got, k) == pytest.approx(getattr(ref, k), rel=1e-5)
        assert ref.num_images == 2 and ref.skipped == 0 and ref.scale.shape == (2,)

    def test_image_without_valid_pixels_is_skipped(self):
        gt = np.concatenate([row_image([2.0, 4.0]), np.zeros((1, 1, 10, 10))])
        pred = np.concatenate([row_image([1.0, 5.0]), np.ones((1, 1, 10, 10))])
        err = depth_errors(gt, pred, "nyu", "train", median_scaling=False)
        alone = depth_errors(gt[:1], pred[:1], "nyu", "train", median_scaling=False)
        assert (err.num_images, err.skipped) == (1, 1)
        assert np.isnan(err.scale[1]) and err.abs_rel == alone.abs_rel
        with pytest.raises(ValueError, match="gt: no valid pixels"):
            depth_errors(gt[1:], pred[1:], "nyu", "train")

    @pytest.mark.parametrize("gt, pred, kwargs, error, name", [
        (np.ones((4, 4)), np.ones((1, 4, 4)), {}, ValueError, "gt"),
        (np.ones((1, 2, 4, 4)), np.ones((1, 4, 4)), {}, ValueError, "gt"),
        (np.ones((1, 4, 4)), np.ones((1, 1, 1, 4, 4)), {}, ValueError, "pred"),
        (np.ones((2, 4, 4)), np.ones((1, 4, 4)), {}, ValueError, "pred"),
        (np.ones((1, 4, 4)), np.full((1, 4, 4), np.nan), {}, ValueError, "pred"),
        (np.ones((1, 4, 4)), -np.ones((1, 4, 4)), {}, ValueError, "pred"),
        (np.full((1, 4, 4), np.inf), np.ones((1, 4, 4)), {}, ValueError, "gt"),
        ([[[1.0]]], np.ones((1, 4, 4)), {}, TypeError, "gt"),
        (np.ones((1, 4, 4)), np.ones((1, 4, 4), dtype=bool), {}, TypeError, "pred"),
        (np.ones((1, 4, 4)), np.ones((1, 4, 4)), {"dataset": "cityscapes"}, ValueError, "dataset"),
        (np.ones((1, 4, 4)), np.ones((1, 4, 4)), {"protocol": "eigen"}, ValueError, "protocol"),
        (np.ones((1, 4, 4)), np.ones((1, 4, 4)), {"max_depth": -1.0}, ValueError, "max_depth"),
    ])
    def test_bad_inputs_name_the_argument(self, gt, pred, kwargs, error, name):
        with pytest.raises(error, match=f"^{name}: "):
            depth_errors(gt, pred, **kwargs)


class TestScaleConsistency:
    def pred(self):
        return np.random.default_rng(2).uniform(2, 30, size=(3, 1, 20, 40))

    def test_consistent_frames(self):
        pred = self.pred()
        sc = scale_consistency(3.0 * pred, pred, "kitti", "train")
        assert sc.median == pytest.approx(3.0, rel=1e-12) and sc.std_normalised < 1e-12
        # paper: each frame's round-trip factor differs by ~1e-7 (different pred values)
        sc = scale_consistency(3.0 * pred, pred, "kitti", "paper")
        assert sc.median == pytest.approx(3.0, rel=PAPER_TOL) and sc.std_normalised < 1e-6

    def test_scaled_frames_by_hand(self):
        # gt_k = s_k · pred_k, s = (1, 1.1, 0.9): ratios = s, median 1,
        # std(ratios / 1) = sqrt((0² + 0.1² + 0.1²) / 3) = sqrt(0.02 / 3)
        pred = self.pred()
        s = np.array([1.0, 1.1, 0.9]).reshape(3, 1, 1, 1)
        sc = scale_consistency(s * pred, pred, "kitti", "paper")
        np.testing.assert_allclose(sc.ratios, [1.0, 1.1, 0.9], rtol=PAPER_TOL)
        assert sc.median == pytest.approx(1.0, rel=PAPER_TOL)
        # every frame shares pred, so the round trip's factor cancels in ratios / median
        assert sc.std_normalised == pytest.approx(math.sqrt(0.02 / 3), rel=1e-6)


class TestDepthErrorSum:
    """Errors added a batch at a time equal one depth_errors call on all the images: the means
    are over images, so nothing may depend on how they are split."""

    def frames(self):
        rng = np.random.default_rng(5)
        gt = rng.uniform(1, 60, size=(6, 1, 24, 40))
        gt[2] = 0.0  # no measurement at all: skipped, alone in its batch below
        gt[4, :, :12] = 0.0
        return gt, rng.uniform(1, 60, size=(6, 1, 12, 20))  # at half size: resized to the GT's

    @pytest.mark.parametrize("protocol", ["paper", "train"])
    def test_batches_equal_one_call(self, protocol):
        gt, pred = self.frames()
        whole = depth_errors(gt, pred, "kitti", protocol)
        parts = DepthErrorSum("kitti", protocol)
        for lo, hi in ((0, 2), (2, 3), (3, 6)):  # the second batch holds only the empty frame
            parts.add(gt[lo:hi], pred[lo:hi])
        got = parts.result()
        assert as_dict(got) == as_dict(whole)
        np.testing.assert_array_equal(got.scale, whole.scale)
        assert (got.num_images, got.skipped) == (whole.num_images, whole.skipped) == (5, 1)
        sc, of = scale_consistency(gt, pred, "kitti", protocol), ScaleConsistency.of(got.scale)
        np.testing.assert_array_equal(of.ratios, sc.ratios)
        assert len(of.ratios) == 5 and (of.median, of.std_normalised) == (sc.median, sc.std_normalised)

    def test_nothing_valid_is_an_error_naming_gt(self):
        parts = DepthErrorSum("nyu")
        parts.add(np.zeros((2, 8, 8)), np.ones((2, 8, 8)))
        with pytest.raises(ValueError, match=r"gt: no valid pixels .* any of the 2 images"):
            parts.result()
        with pytest.raises(ValueError, match="protocol"):
            DepthErrorSum("kitti", "eigen")
