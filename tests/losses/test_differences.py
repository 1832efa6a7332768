"""The hand-written backward of the channel-mean absolute differences against autograd."""

import pytest
import torch

from depthnormal.losses._differences import absolute_differences, weighted_absolute_differences


def sliced(x):
    """The same maps by slices, with autograd's own backward."""
    along_x = (x[..., 1:] - x[..., :-1]).abs().mean(dim=1, keepdim=True)
    along_y = (x[..., 1:, :] - x[..., :-1, :]).abs().mean(dim=1, keepdim=True)
    return along_x, along_y


@pytest.mark.parametrize("shape", [(2, 1, 5, 7), (1, 3, 2, 2), (3, 4, 6, 3)])
def test_values_and_vector_jacobian_product_are_autograds(shape):
    g = torch.Generator().manual_seed(sum(shape))
    x = torch.randn(shape, generator=g, dtype=torch.float64, requires_grad=True)
    got, expected = absolute_differences(x), sliced(x)
    upstream = [torch.randn(e.shape, generator=g, dtype=torch.float64) for e in expected]
    for a, b in zip(got, expected, strict=True):
        assert a.shape == b.shape
        torch.testing.assert_close(a, b, rtol=1e-15, atol=0.0)
    for used in ([0, 1], [0], [1]):  # an unused output gets no gradient
        grads = [
            torch.autograd.grad(sum((out[i] * upstream[i]).sum() for i in used), x)[0]
            for out in (absolute_differences(x), sliced(x))
        ]
        torch.testing.assert_close(grads[0], grads[1], rtol=1e-12, atol=1e-12)


def test_a_ramp_has_its_slope_and_ties_get_no_gradient():
    u = torch.arange(6.0, dtype=torch.float64)
    ramp = (0.5 * u).view(1, 1, 1, 6).expand(1, 2, 4, 6).clone().requires_grad_()
    along_x, along_y = absolute_differences(ramp)
    assert torch.equal(along_x, torch.full((1, 1, 4, 5), 0.5, dtype=torch.float64))
    assert torch.equal(along_y, torch.zeros(1, 1, 3, 6, dtype=torch.float64))
    (grad,) = torch.autograd.grad(along_y.sum(), ramp, retain_graph=True)
    assert torch.equal(grad, torch.zeros_like(grad))  # sign(0) = 0, as autograd's |.|
    (grad,) = torch.autograd.grad(along_x.sum(), ramp)
    # Each interior pixel ends one difference and starts the next: +1/C - 1/C.
    assert torch.equal(grad[..., 1:-1], torch.zeros(1, 2, 4, 4, dtype=torch.float64))
    assert torch.equal(grad[..., 0], torch.full((1, 2, 4), -0.5, dtype=torch.float64))
    assert torch.equal(grad[..., -1], torch.full((1, 2, 4), 0.5, dtype=torch.float64))


def test_second_order_gradients():
    g = torch.Generator().manual_seed(3)
    x = torch.randn(1, 2, 4, 5, generator=g, dtype=torch.float64, requires_grad=True)
    weights = [
        torch.rand(1, 1, 4, 4, generator=g, dtype=torch.float64),
        torch.rand(1, 1, 3, 5, generator=g, dtype=torch.float64),
    ]

    def loss(v):
        along_x, along_y = absolute_differences(v)
        return ((along_x * weights[0]).sum() + (along_y * weights[1]).sum()) ** 2

    assert torch.autograd.gradcheck(loss, (x,))
    assert torch.autograd.gradgradcheck(loss, (x,))


def _weighted_reference(x, weight_x, weight_y):
    along_x, along_y = sliced(x)
    return (along_x * weight_x).sum() + (along_y * weight_y).sum()


@pytest.mark.parametrize("shape", [(2, 1, 5, 7), (1, 3, 2, 2), (3, 4, 6, 3)])
def test_weighted_sum_and_its_gradients_are_autograds(shape):
    g = torch.Generator().manual_seed(10 + sum(shape))
    b, _, h, w = shape
    x = torch.randn(shape, generator=g, dtype=torch.float64, requires_grad=True)
    weight_x = torch.rand(b, 1, h, w - 1, generator=g, dtype=torch.float64, requires_grad=True)
    weight_y = torch.rand(b, 1, h - 1, w, generator=g, dtype=torch.float64, requires_grad=True)
    leaves = (x, weight_x, weight_y)
    got, expected = weighted_absolute_differences(*leaves), _weighted_reference(*leaves)
    torch.testing.assert_close(got, expected, rtol=1e-13, atol=0.0)
    for a, b_ in zip(torch.autograd.grad(got, leaves), torch.autograd.grad(expected, leaves), strict=True):
        torch.testing.assert_close(a, b_, rtol=1e-12, atol=1e-12)


def test_weighted_sum_with_constant_and_scalar_weights():
    g = torch.Generator().manual_seed(4)
    x = torch.randn(2, 3, 4, 5, generator=g, dtype=torch.float64, requires_grad=True)
    weight_x = torch.rand(2, 1, 4, 4, generator=g, dtype=torch.float64)  # no gradient wanted
    weight_y = torch.tensor(0.25, dtype=torch.float64)  # broadcast over the map
    got = weighted_absolute_differences(x, weight_x, weight_y)
    expected = _weighted_reference(x, weight_x, weight_y)
    torch.testing.assert_close(got, expected, rtol=1e-13, atol=0.0)
    (a,), (b,) = torch.autograd.grad(got, x), torch.autograd.grad(expected, x)
    torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-12)
    assert torch.autograd.gradcheck(
        lambda v: weighted_absolute_differences(v, weight_x, weight_y), (x.detach().requires_grad_(),)
    )


def test_weighted_sum_second_order_gradients():
    g = torch.Generator().manual_seed(6)
    x = torch.randn(1, 2, 4, 5, generator=g, dtype=torch.float64, requires_grad=True)
    weight_x = torch.rand(1, 1, 4, 4, generator=g, dtype=torch.float64, requires_grad=True)
    weight_y = torch.rand(1, 1, 3, 5, generator=g, dtype=torch.float64, requires_grad=True)

    def loss(*leaves):
        return weighted_absolute_differences(*leaves) ** 2

    assert torch.autograd.gradcheck(loss, (x, weight_x, weight_y))
    assert torch.autograd.gradgradcheck(loss, (x, weight_x, weight_y))
