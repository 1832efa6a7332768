"""Real depth: Middlebury 2014 motorcycle ground truth shipped with scikit-image."""

import pytest
import torch
import torch.nn.functional as F
from helpers import angle_deg, motorcycle

from depthnormal import depth_to_normal, normal_to_depth, plane_fit_normal


@pytest.fixture(scope="module")
def scene():
    image, depth, valid, K = motorcycle(step=2)
    # Pixels whose whole 5x5 window holds measured (not filled) depth.
    measured = F.avg_pool2d(valid.double(), 5, 1, 2) > 0.999
    return image, depth, measured, K


@pytest.mark.parametrize(("alpha", "bound"), [(0.0, 0.1), (10.0, 0.5)])
def test_median_angle_to_plane_fit_on_real_depth(scene, alpha, bound):
    # Measured here: median 0.014 deg (alpha = 0) and 0.088 deg (alpha = 10), 3x3 windows.
    image, depth, measured, K = scene
    ours = depth_to_normal(depth, K, image, alpha=alpha)
    reference = plane_fit_normal(depth, K, image, alpha=alpha)
    between = angle_deg(ours, reference)[:, None][measured]
    assert float(between.median()) < bound
    assert bool(torch.isfinite(ours).all())


def test_round_trip_on_real_depth_changes_little(scene):
    image, depth, measured, K = scene
    refined = normal_to_depth(depth, depth_to_normal(depth, K, image), K, image)
    rel = ((refined - depth).abs() / depth)[measured]
    assert float(rel.median()) < 1e-3
    assert bool(torch.isfinite(refined).all())
