"""Depth relief (the slope of the median-normalised inverse depths) against numpy, and its invariances."""

import numpy as np
import pytest
import torch

from depthnormal.metrics import depth_relief
from depthnormal.sfm.reversal import reverse_depth


def gain_by_numpy(p: np.ndarray, g: np.ndarray) -> float:
    """The slope of a degree-1 least-squares fit of the normalised inverse depths."""
    u, v = (1 / p) / np.median(1 / p), (1 / g) / np.median(1 / g)
    return float(np.polyfit(v, u, 1)[0])


def scaled_relief(depth: torch.Tensor, gain: float) -> torch.Tensor:
    inverse = 1 / depth
    m = inverse.flatten(1).quantile(0.5, dim=1).view(-1, 1, 1, 1)
    return 1 / (m + gain * (inverse - m))


def test_depth_relief_is_the_least_squares_slope_per_image():
    g = torch.Generator().manual_seed(3)
    gt = torch.rand(3, 1, 9, 12, generator=g, dtype=torch.float64) * 30 + 1
    gt[0, 0, 0, :5] = 0.0  # no ground truth: ignored
    gt[1, 0, 4, 4] = 95.0  # beyond the cap: ignored
    pred = gt * (1 + torch.rand(gt.shape, generator=g, dtype=torch.float64))
    got = depth_relief(pred, gt, per_image=True)
    for i in range(3):
        m = ((gt[i] > 1e-3) & (gt[i] < 80)).numpy()
        assert got[i].item() == pytest.approx(gain_by_numpy(pred[i].numpy()[m], gt[i].numpy()[m]), rel=1e-10)
    assert depth_relief(pred, gt).item() == pytest.approx(got.mean().item(), abs=1e-15)
    assert got.min() > 0.5  # multiplicative noise: neither end
    assert got.max() < 0.999


@pytest.mark.parametrize("gain", [2.0, 0.5, 0.25, -0.5])
def test_scaling_the_relief_scales_the_gain_and_a_scale_changes_nothing(gain):
    g = torch.Generator().manual_seed(4)
    gt = torch.rand(2, 1, 8, 10, generator=g, dtype=torch.float64) * 3 + 3  # reversed: no clamp
    pred = gt * (1 + 0.3 * torch.rand(gt.shape, generator=g, dtype=torch.float64))
    base = depth_relief(pred, gt, per_image=True)
    scaled = depth_relief(scaled_relief(pred, gain), gt, per_image=True)
    assert torch.allclose(scaled, gain * base, rtol=1e-10)
    assert torch.allclose(depth_relief(7.5 * pred, gt, per_image=True), base, rtol=1e-12)
    assert depth_relief(gt, gt).item() == pytest.approx(1.0, abs=1e-12)
    assert depth_relief(reverse_depth(gt), gt).item() == pytest.approx(-1.0, abs=1e-12)


def test_a_constant_has_no_relief_and_bad_input_is_named():
    gt = torch.arange(1.0, 17.0, dtype=torch.float64).reshape(1, 1, 4, 4)
    assert depth_relief(torch.full_like(gt, 3.0), gt).item() == 0.0
    assert depth_relief(gt, torch.full_like(gt, 2.0)).item() == 0.0  # the truth has no relief to match
    valid = torch.zeros_like(gt, dtype=torch.bool)
    valid[..., :2] = True
    masked = gt.clone()
    masked[..., 2:] = 1.0  # pixels outside valid do not count
    assert depth_relief(masked, gt, valid=valid).item() == pytest.approx(1.0, abs=1e-12)
    bad = gt.clone()
    bad[0, 0, 1, 1] = -1.0
    with pytest.raises(ValueError, match="prediction of image 0 must be positive"):
        depth_relief(bad, gt)
    with pytest.raises(ValueError, match="no valid pixel"):
        depth_relief(gt, torch.zeros_like(gt))
