"""The hand-written backward of the normal-to-depth average against autograd through its forward."""

import pytest
import torch

from depthnormal.geometry._candidates import _average, candidate_average, candidate_ratios
from depthnormal.geometry._stencil import shift
from depthnormal.geometry.normal_to_depth import NEIGHBOR_OFFSETS


def inputs(seed, shape=(2, 1, 7, 9)):
    g = torch.Generator().manual_seed(seed)
    d = torch.rand(shape, generator=g, dtype=torch.float64) + 0.5
    slope_x = 0.05 * torch.randn(shape, generator=g, dtype=torch.float64)
    slope_y = 0.05 * torch.randn(shape, generator=g, dtype=torch.float64)
    facing = -1.0 - 0.2 * torch.rand(shape, generator=g, dtype=torch.float64)
    return [x.requires_grad_(True) for x in (d, slope_x, slope_y, facing)], g


@pytest.mark.parametrize("neighbors", [4, 8])
@pytest.mark.parametrize("dilation", [1, 2])
def test_vector_jacobian_product_is_autograds(neighbors, dilation):
    offsets = NEIGHBOR_OFFSETS[neighbors]
    leaves, g = inputs(neighbors + dilation)
    weights = [torch.rand(2, 1, 7, 9, generator=g, dtype=torch.float64) for _ in offsets]
    for w in weights:
        w[torch.rand(w.shape, generator=g) < 0.3] = 0.0  # unused candidates
    weights[0][0] = 0.0
    for w in weights:
        w[0, :, :2, :2] = 0.0  # pixels without any candidate keep their depth
    upstream = torch.randn(2, 1, 7, 9, generator=g, dtype=torch.float64)

    ratios = candidate_ratios(*leaves[1:], offsets, dilation, 1e-3)
    plain = _average(leaves[0], ratios.ratios, tuple(weights), offsets, dilation)  # autograd's own backward
    reference = torch.autograd.grad((plain * upstream).sum(), leaves)
    refined = candidate_average(*leaves, weights, offsets, dilation, ratios, 1e-3)
    assert torch.equal(refined, plain)
    got = torch.autograd.grad((refined * upstream).sum(), leaves)
    for a, b in zip(got, reference, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-12)
    assert torch.equal(refined[0, :, :2, :2], leaves[0][0, :, :2, :2])  # no candidate: the input depth


def test_a_near_parallel_ray_with_zero_weight_gets_no_gradient_and_no_nan():
    offsets = NEIGHBOR_OFFSETS[4]
    leaves, g = inputs(7, (1, 1, 5, 5))
    with torch.no_grad():
        leaves[3][0, 0, 2, 2] = 1e-4  # D_o ~ 0 for some offsets at this source pixel
    weights = [torch.rand(1, 1, 5, 5, generator=g, dtype=torch.float64) for _ in offsets]
    for (du, dv), w in zip(offsets, weights, strict=True):
        w[0, 0, 2 - dv, 2 - du] = 0.0  # its candidates are not used
    ratios = candidate_ratios(*leaves[1:], offsets, 1, 1e-3)
    refined = candidate_average(*leaves, weights, offsets, 1, ratios, 1e-3)
    grads = torch.autograd.grad(refined.sum(), leaves)
    assert all(bool(torch.isfinite(x).all()) for x in grads)
    assert grads[3][0, 0, 2, 2] == 0.0


def test_a_zero_denominator_with_eps_zero_gets_no_gradient_and_no_nan():
    # eps = 0 admits every nonzero denominator; one that is exactly 0 must still be
    # dropped without a division by zero in the backward.
    offsets = NEIGHBOR_OFFSETS[4]
    leaves, g = inputs(3, (1, 1, 5, 5))
    with torch.no_grad():
        leaves[1][0, 0, 2, 2] = 0.25  # slope_x
        leaves[3][0, 0, 2, 2] = 0.25  # facing: D_o = F - s_x = 0 for o = (1, 0)
    ratios = candidate_ratios(*leaves[1:], offsets, 1, 0.0)
    usable = ratios.usable
    assert not usable[offsets.index((1, 0))][0, 0, 2, 2]
    # A candidate's weight at its target j = i - o, zero where it is not usable at i.
    weights = [
        torch.rand(1, 1, 5, 5, generator=g, dtype=torch.float64) * shift(m.double(), o, 1)
        for o, m in zip(offsets, usable, strict=True)
    ]
    refined = candidate_average(*leaves, weights, offsets, 1, ratios, 0.0)
    grads = torch.autograd.grad(refined.sum(), leaves)
    assert all(bool(torch.isfinite(x).all()) for x in grads)


def test_second_order_gradients():
    offsets = NEIGHBOR_OFFSETS[8]
    leaves, g = inputs(5, (1, 1, 5, 6))
    weights = [torch.rand(1, 1, 5, 6, generator=g, dtype=torch.float64) for _ in offsets]

    def squared(*x):
        ratios = candidate_ratios(*x[1:], offsets, 1, 1e-3)
        return (candidate_average(*x, weights, offsets, 1, ratios, 1e-3) ** 2).sum()

    assert torch.autograd.gradgradcheck(squared, tuple(leaves))


def test_gradients_reach_the_intrinsics_through_the_layer():
    from depthnormal import depth_to_normal, normal_to_depth

    g = torch.Generator().manual_seed(8)
    depth = torch.rand(1, 1, 6, 7, generator=g, dtype=torch.float64) + 1
    image = torch.rand(1, 3, 6, 7, generator=g, dtype=torch.float64)
    K = torch.tensor([[9.0, 0.0, 3.2], [0.0, 8.0, 2.6], [0.0, 0.0, 1.0]], dtype=torch.float64)
    normals = depth_to_normal(depth, K, image)
    focal_and_center = torch.tensor([9.0, 8.0, 3.2, 2.6], dtype=torch.float64, requires_grad=True)

    def refined(p):
        k = torch.zeros(3, 3, dtype=p.dtype)
        k = k.index_put((torch.tensor([0, 1, 0, 1]), torch.tensor([0, 1, 2, 2])), p)
        k = k + torch.diag(torch.tensor([0.0, 0.0, 1.0], dtype=p.dtype))
        return normal_to_depth(depth, normals, k, image)

    assert torch.autograd.gradcheck(refined, (focal_and_center,))
