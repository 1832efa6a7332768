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
    ref, _ = reference.depth_to_normal(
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
    ref, _ = reference.plane_fit_normal(
        depth[0, 0].numpy(), K.numpy(), None if img is None else img[0].numpy(), alpha, kernel_size
    )
    np.testing.assert_allclose(ours[0].numpy(), ref, atol=1e-9)


# --- depth with holes: the same references with holes treated like the outside of the image -------


def holey_inputs(seed, h=8, w=10, fraction=0.25):
    depth, image, normals, K = random_inputs(seed, h, w)
    g = torch.Generator().manual_seed(seed + 1000)
    holes = torch.rand(1, 1, h, w, generator=g) < fraction
    fill = torch.tensor([0.0, -1.0, float("nan"), float("inf")], dtype=torch.float64)
    codes = torch.randint(0, 4, (1, 1, h, w), generator=g)
    holey = torch.where(holes, fill[codes], depth)
    holey_normals = torch.where(holes, torch.tensor(float("nan"), dtype=torch.float64), normals)
    return holey, ~holes, image, holey_normals, K


@pytest.mark.parametrize("neighbors", [4, 8])
@pytest.mark.parametrize("dilation", [1, 2])
@pytest.mark.parametrize(("alpha", "use_image"), [(0.0, False), (3.0, True)])
def test_depth_to_normal_with_holes_matches_reference(neighbors, dilation, alpha, use_image):
    depth, valid, image, _, K = holey_inputs(40 + neighbors + dilation)
    img = image if use_image else None
    ours, ours_valid = depth_to_normal(
        depth, K, img, valid=valid, alpha=alpha, neighbors=neighbors, dilation=dilation
    )
    ref, ref_valid = reference.depth_to_normal(
        depth[0, 0].numpy(),
        K.numpy(),
        None if img is None else img[0].numpy(),
        alpha,
        neighbors,
        dilation,
        valid[0, 0].numpy(),
    )
    np.testing.assert_array_equal(ours_valid[0, 0].numpy(), ref_valid)
    np.testing.assert_allclose(ours[0].numpy(), ref, atol=1e-12)
    assert 0 < ref_valid.sum() < valid.sum()  # holes cost some pixels their last pair


@pytest.mark.parametrize("neighbors", [4, 8])
@pytest.mark.parametrize(("alpha", "use_image"), [(0.0, False), (5.0, True)])
def test_normal_to_depth_with_holes_matches_reference(neighbors, alpha, use_image):
    depth, valid, image, normals, K = holey_inputs(50 + neighbors)
    img = image if use_image else None
    (ours, ours_valid), weights = normal_to_depth(
        depth, normals, K, img, valid=valid, alpha=alpha, neighbors=neighbors, return_weights=True
    )
    ref, ref_w = reference.normal_to_depth(
        depth[0, 0].numpy(),
        normals[0].numpy(),
        K.numpy(),
        None if img is None else img[0].numpy(),
        alpha,
        neighbors,
        valid=valid[0, 0].numpy(),
    )
    assert torch.equal(ours_valid, valid)
    np.testing.assert_allclose(ours[0, 0].numpy(), ref, rtol=1e-12)
    np.testing.assert_allclose(weights[0].numpy(), ref_w, atol=1e-12)


@pytest.mark.parametrize(("alpha", "use_image"), [(0.0, False), (4.0, True)])
def test_plane_fit_with_holes_matches_svd_reference(alpha, use_image):
    depth, valid, image, _, K = holey_inputs(60, fraction=0.4)
    img = image if use_image else None
    ours, ours_valid = plane_fit_normal(depth, K, img, valid=valid, alpha=alpha)
    ref, ref_valid = reference.plane_fit_normal(
        depth[0, 0].numpy(), K.numpy(), None if img is None else img[0].numpy(), alpha, 3, valid[0, 0].numpy()
    )
    np.testing.assert_array_equal(ours_valid[0, 0].numpy(), ref_valid)
    np.testing.assert_allclose(ours[0].numpy(), ref, atol=1e-9)
    assert 0 < ref_valid.sum() < valid.sum()
