"""The KITTI depth protocol against a literal NumPy re-statement of the published evaluations.

``published_kitti_eval`` follows SfMLearner's ``kitti_eval/eval_depth.py`` and
monodepth2's ``evaluate_depth.py`` step by step: mask ``min < gt < max``, the crop
as integer row/column bounds of the fractions, ``np.median`` scaling over the mask,
clamping of the scaled prediction, ``compute_errors`` per image, then the mean
over images.
"""

import numpy as np
import pytest
import torch

from depthnormal.metrics import DEPTH_METRICS, depth_metrics

CROPS = {
    "garg": (0.40810811, 0.99189189, 0.03594771, 0.96405229),
    "eigen": (0.3324324, 0.91351351, 0.0359477, 0.96405229),
}


def compute_errors(gt, pred):
    thresh = np.maximum(gt / pred, pred / gt)
    a1 = (thresh < 1.25).mean()
    a2 = (thresh < 1.25**2).mean()
    a3 = (thresh < 1.25**3).mean()
    rmse = np.sqrt(((gt - pred) ** 2).mean())
    rmse_log = np.sqrt(((np.log(gt) - np.log(pred)) ** 2).mean())
    abs_rel = np.mean(np.abs(gt - pred) / gt)
    sq_rel = np.mean(((gt - pred) ** 2) / gt)
    return abs_rel, sq_rel, rmse, rmse_log, a1, a2, a3


def published_kitti_eval(preds, gts, crop, min_depth=1e-3, max_depth=80.0, scale=True):
    errors = []
    for pred_depth, gt_depth in zip(preds, gts, strict=True):
        pred_depth = pred_depth.copy()
        height, width = gt_depth.shape
        mask = np.logical_and(gt_depth > min_depth, gt_depth < max_depth)
        if crop is not None:
            top, bottom, left, right = CROPS[crop]
            bounds = np.array([top * height, bottom * height, left * width, right * width]).astype(np.int32)
            crop_mask = np.zeros(mask.shape)
            crop_mask[bounds[0] : bounds[1], bounds[2] : bounds[3]] = 1
            mask = np.logical_and(mask, crop_mask)
        if scale:
            pred_depth[mask] *= np.median(gt_depth[mask]) / np.median(pred_depth[mask])
        pred_depth[pred_depth < min_depth] = min_depth
        pred_depth[pred_depth > max_depth] = max_depth
        errors.append(compute_errors(gt_depth[mask], pred_depth[mask]))
    return dict(zip(DEPTH_METRICS, np.array(errors).mean(0), strict=True))


def random_pair(seed, height, width, batch=3, dtype=np.float32):
    rng = np.random.default_rng(seed)
    gt = rng.uniform(0.5, 90.0, size=(batch, height, width)).astype(dtype)
    gt[rng.random(gt.shape) < 0.3] = 0.0  # no Velodyne return
    pred = (gt + rng.uniform(0.2, 30.0, size=gt.shape)).astype(dtype) * 0.05
    return pred, gt


@pytest.mark.parametrize("crop", [None, "garg", "eigen"])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("seed", range(4))
def test_depth_metrics_match_the_published_evaluation(seed, crop, dtype):
    pred, gt = random_pair(seed, 37 + seed, 61 + 2 * seed, dtype=dtype)
    ref = published_kitti_eval(pred, gt, crop)
    got = depth_metrics(torch.from_numpy(pred)[:, None], torch.from_numpy(gt)[:, None], crop=crop)
    for name in DEPTH_METRICS:
        assert float(got[name]) == pytest.approx(ref[name], rel=1e-6, abs=1e-9), name


@pytest.mark.parametrize("count", [5, 6])
def test_median_scaling_uses_the_numpy_median_for_odd_and_even_counts(count):
    rng = np.random.default_rng(count)
    gt = np.zeros((1, 1, 8), np.float64)
    pred = np.ones((1, 1, 8), np.float64)
    gt[0, 0, :count] = rng.uniform(1, 50, count)
    pred[0, 0, :count] = rng.uniform(1, 50, count)
    got = depth_metrics(torch.from_numpy(pred)[:, None], torch.from_numpy(gt)[:, None], per_image=True)
    expected = np.median(gt[0, 0, :count]) / np.median(pred[0, 0, :count])
    assert float(got["scale"][0]) == pytest.approx(expected, rel=1e-12)
    ref = published_kitti_eval(pred, gt, None)
    for name in DEPTH_METRICS:
        assert float(got[name][0]) == pytest.approx(ref[name], rel=1e-9), name


def test_the_even_count_example_of_the_protocol():
    # gt [10, 20, 30, 40], pred [10, 10, 20, 40]: np.median gives the scale 25 / 15.
    gt = torch.tensor([10.0, 20.0, 30.0, 40.0], dtype=torch.float64).view(1, 1, 1, 4)
    pred = torch.tensor([10.0, 10.0, 20.0, 40.0], dtype=torch.float64).view(1, 1, 1, 4)
    got = depth_metrics(pred, gt)
    assert float(got["scale"][0]) == pytest.approx(25 / 15)
    assert float(got["abs_rel"]) == pytest.approx(0.40277777, rel=1e-6)
