import math

import numpy as np
import pytest
import torch

from depthnormal.metrics import (
    DEPTH_METRICS,
    NORMAL_METRICS,
    angular_errors,
    crop_mask,
    depth_metrics,
    normal_metrics,
    normal_metrics_from_errors,
)


def numpy_metrics(pred, gt):
    """The SfMLearner / monodepth compute_errors, written out in NumPy for one image."""
    thresh = np.maximum(gt / pred, pred / gt)
    return {
        "abs_rel": np.mean(np.abs(gt - pred) / gt),
        "sq_rel": np.mean((gt - pred) ** 2 / gt),
        "rmse": np.sqrt(np.mean((gt - pred) ** 2)),
        "rmse_log": np.sqrt(np.mean((np.log(gt) - np.log(pred)) ** 2)),
        "a1": np.mean(thresh < 1.25),
        "a2": np.mean(thresh < 1.25**2),
        "a3": np.mean(thresh < 1.25**3),
    }


def test_depth_metrics_match_numpy_per_image_and_average():
    g = torch.Generator().manual_seed(0)
    gt = torch.rand(3, 1, 6, 7, generator=g, dtype=torch.float64) * 50 + 1
    gt[0, 0, 0, :3] = 0.0  # no ground truth there
    gt[1, 0, 2, 2] = 95.0  # beyond the cap: ignored
    pred = gt * (1 + 0.4 * (torch.rand(gt.shape, generator=g, dtype=torch.float64) - 0.5)) + 0.1
    got = depth_metrics(pred, gt, median_scaling=False, per_image=True)
    for i in range(3):
        m = ((gt[i] > 1e-3) & (gt[i] < 80)).numpy()
        ref = numpy_metrics(np.clip(pred[i].numpy()[m], 1e-3, 80), gt[i].numpy()[m])
        for name in DEPTH_METRICS:
            assert got[name][i].item() == pytest.approx(ref[name], rel=1e-12)
    mean = depth_metrics(pred, gt, median_scaling=False)
    for name in DEPTH_METRICS:
        assert mean[name].item() == pytest.approx(got[name].mean().item(), rel=1e-12)


def test_median_scaling_makes_metrics_scale_invariant():
    g = torch.Generator().manual_seed(1)
    gt = torch.rand(2, 1, 8, 8, generator=g, dtype=torch.float64) * 20 + 2
    pred = gt * (1 + 0.3 * torch.rand(gt.shape, generator=g, dtype=torch.float64))
    base = depth_metrics(pred, gt)
    for s in (0.01, 7.0):
        scaled = depth_metrics(pred * s, gt)
        for name in DEPTH_METRICS:
            assert scaled[name].item() == pytest.approx(base[name].item(), rel=1e-9)
    assert depth_metrics(pred * 7.0, gt, median_scaling=False)["abs_rel"] != pytest.approx(
        base["abs_rel"].item()
    )
    # The reported scale is the ratio of medians (64 pixels: means of the middle two, as NumPy).
    ratio = np.median(gt[0].numpy()) / np.median((pred[0] * 7).numpy())
    assert depth_metrics(pred * 7, gt)["scale"][0].item() == pytest.approx(ratio)


def test_perfect_prediction_gives_zeros_and_ones():
    gt = torch.rand(2, 1, 5, 5, dtype=torch.float64) * 10 + 1
    m = depth_metrics(gt.clone(), gt)
    for name in ("abs_rel", "sq_rel", "rmse", "rmse_log"):
        assert m[name].item() == pytest.approx(0.0, abs=1e-12)
    for name in ("a1", "a2", "a3"):
        assert m[name].item() == 1.0


def test_cap_and_crop():
    gt = torch.full((1, 1, 100, 200), 10.0, dtype=torch.float64)
    pred = gt.clone()
    pred[..., :40, :] = 200.0  # wrong only above the Garg crop
    assert depth_metrics(pred, gt, crop="garg", median_scaling=False)["abs_rel"].item() == 0.0
    assert depth_metrics(pred, gt, median_scaling=False)["abs_rel"].item() > 0.0
    # Predictions are capped at max_depth before the errors: 200 counts as 80.
    capped = depth_metrics(pred, gt, median_scaling=False, per_image=True)["abs_rel"].item()
    assert capped == pytest.approx(0.4 * 7.0)
    eigen = crop_mask(100, 200, "eigen")
    assert eigen[0, 0, 33:91, 7:192].all()
    assert eigen.sum().item() == (91 - 33) * (192 - 7)


def test_depth_metrics_bad_inputs():
    with pytest.raises(ValueError, match="ground_truth"):
        depth_metrics(torch.ones(1, 1, 4, 4), torch.ones(1, 1, 4, 5))
    with pytest.raises(ValueError, match="no valid pixel"):
        depth_metrics(torch.ones(1, 1, 4, 4), torch.zeros(1, 1, 4, 4))
    with pytest.raises(ValueError, match="crop"):
        depth_metrics(torch.ones(1, 1, 4, 4), torch.ones(1, 1, 4, 4), crop="kitti")
    with pytest.raises(ValueError, match="min_depth"):
        depth_metrics(torch.ones(1, 1, 4, 4), torch.ones(1, 1, 4, 4), min_depth=5, max_depth=1)


def rotation_about_x(angle_deg):
    a = math.radians(angle_deg)
    return torch.tensor(
        [[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]], dtype=torch.float64
    )


@pytest.mark.parametrize("angle", [0.5, 10.0, 20.0, 29.0, 89.0, 179.0])
def test_known_rotation_gives_the_known_angle(angle):
    g = torch.Generator().manual_seed(2)
    # Normals perpendicular to the rotation axis x rotate by exactly the angle.
    yz = torch.nn.functional.normalize(torch.randn(2, 2, 4, 4, generator=g, dtype=torch.float64), dim=1)
    n = torch.cat([torch.zeros(2, 1, 4, 4, dtype=torch.float64), yz], dim=1)
    rotated = torch.einsum("ij,bjhw->bihw", rotation_about_x(angle), n)
    m = normal_metrics(rotated, n)
    assert m["mean"].item() == pytest.approx(angle, abs=1e-9)
    assert m["median"].item() == pytest.approx(angle, abs=1e-9)
    assert m["within_11.25"].item() == float(angle < 11.25)
    assert m["within_22.5"].item() == float(angle < 22.5)
    assert m["within_30"].item() == float(angle < 30)


def test_normal_metrics_pool_valid_pixels_and_match_numpy():
    g = torch.Generator().manual_seed(3)
    a = torch.randn(2, 3, 5, 5, generator=g, dtype=torch.float64)
    b = torch.randn(2, 3, 5, 5, generator=g, dtype=torch.float64)
    valid = torch.rand(2, 1, 5, 5, generator=g) > 0.3
    errs = angular_errors(a, b, valid)
    an = a.numpy().transpose(0, 2, 3, 1)[valid[:, 0].numpy()]
    bn = b.numpy().transpose(0, 2, 3, 1)[valid[:, 0].numpy()]
    cos = (an * bn).sum(-1) / np.linalg.norm(an, axis=-1) / np.linalg.norm(bn, axis=-1)
    ref = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    np.testing.assert_allclose(np.sort(errs.numpy()), np.sort(ref), atol=1e-9)
    m = normal_metrics(a, b, valid)
    assert m["median"].item() == pytest.approx(np.median(ref), abs=1e-9)
    assert m["within_22.5"].item() == pytest.approx(np.mean(ref < 22.5))
    assert set(m) == set(NORMAL_METRICS)


def test_normal_metrics_from_errors_rejects_empty():
    with pytest.raises(ValueError, match="errors"):
        normal_metrics_from_errors(torch.zeros(0))
