"""The vectorised layers against literal per-pixel NumPy implementations."""

import numpy as np
import pytest
import reference
import torch
from helpers import intrinsics

from depthnormal import depth_to_normal, normal_to_depth, plane_fit_normal


def random_inputs(seed, h=7, w=9, c=3):
    g = torch.Generator().manual_seed(seed)
    depth = torch.rand(1, 1, h, w, generator=g, dtype=torch.float64) * 3 + 1
    image = torch.rand(1, c, h, w, generator=g, dtype=torch.float64)
    normals = torch.randn(1, 3, h, w, generator=g, dtype=torch.float64)
    normals[:, 2] = -normals[:, 2].abs() - 1.0  # mostly camera-facing, some grazing
    normals = normals / normals.norm(dim=1, keepdim=True)
    K = intrinsics(9.0, 7.0, 3.7, 2.6)
    return depth, image, normals, K


@pytest.mark.parametrize("neighbors", [4, 8])
@pytest.mark.parametrize("dilation", [1, 2])
@pytest.mark.parametrize(("alpha", "use_image"), [(0.0, False), (3.0, True), (40.0, True)])
def test_depth_to_normal_matches_reference(neighbors, dilation, alpha, use_image):
    depth, image, _, K = random_inputs(10 + neighbors + dilation)
    img = image if use_image else None
    ours = depth_to_normal(depth, K, img, alpha=alpha, neighbors=neighbors, dilation=dilation)
    ref = reference.depth_to_normal(
        depth[0, 0].numpy(),
        K.numpy(),
        None if img is None else img[0].numpy(),
        alpha,
        neighbors,
        dilation,
    )
    np.testing.assert_allclose(ours[0].numpy(), ref, atol=1e-12)


@pytest.mark.parametrize("neighbors", [4, 8])
@pytest.mark.parametrize("dilation", [1, 2])
@pytest.mark.parametrize(("alpha", "use_image"), [(0.0, False), (5.0, True)])
@pytest.mark.parametrize("max_ratio", [1.05, 2.0])
def test_normal_to_depth_matches_reference(neighbors, dilation, alpha, use_image, max_ratio):
    depth, image, normals, K = random_inputs(20 + neighbors + dilation)
    img = image if use_image else None
    ours, weights = normal_to_depth(
        depth,
        normals,
        K,
        img,
        alpha=alpha,
        neighbors=neighbors,
        dilation=dilation,
        max_ratio=max_ratio,
        return_weights=True,
    )
    ref, ref_w = reference.normal_to_depth(
        depth[0, 0].numpy(),
        normals[0].numpy(),
        K.numpy(),
        None if img is None else img[0].numpy(),
        alpha,
        neighbors,
        dilation,
        max_ratio,
    )
    np.testing.assert_allclose(ours[0, 0].numpy(), ref, rtol=1e-12)
    np.testing.assert_allclose(weights[0].numpy(), ref_w, atol=1e-12)
    # The random normals exercise every rule: some pixels fall back, some keep all candidates.
    if max_ratio == 1.05:
        assert bool((weights.sum(1) == 0).any())
    assert bool((weights.sum(1) > 0).any())


@pytest.mark.parametrize("kernel_size", [3, 5])
@pytest.mark.parametrize(("alpha", "use_image"), [(0.0, False), (4.0, True)])
def test_plane_fit_matches_svd_reference(kernel_size, alpha, use_image):
    depth, image, _, K = random_inputs(30 + kernel_size)
    img = image if use_image else None
    ours = plane_fit_normal(depth, K, img, kernel_size=kernel_size, alpha=alpha)
    ref = reference.plane_fit_normal(
        depth[0, 0].numpy(), K.numpy(), None if img is None else img[0].numpy(), alpha, kernel_size
    )
    np.testing.assert_allclose(ours[0].numpy(), ref, atol=1e-9)
