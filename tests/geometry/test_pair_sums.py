"""The hand-written backward of the depth-to-normal sums against autograd through their forward."""

import pytest
import torch

from depthnormal.geometry._pair_sums import _forward_sums, pair_sums
from depthnormal.geometry.depth_to_normal import _CORNER_PAIRS, _PAPER_PAIRS, _QUADRANT_PAIRS

PAIR_TABLES = {"paper + corner": _PAPER_PAIRS + _CORNER_PAIRS, "quadrant": _QUADRANT_PAIRS}


@pytest.mark.parametrize("table", list(PAIR_TABLES))
@pytest.mark.parametrize("dilation", [1, 2])
@pytest.mark.parametrize("batch_weights", [True, False])
def test_vector_jacobian_product_is_autograds(table, dilation, batch_weights):
    pairs = PAIR_TABLES[table]
    g = torch.Generator().manual_seed(dilation)
    depth = (torch.rand(2, 1, 7, 9, generator=g, dtype=torch.float64) + 0.5).requires_grad_(True)
    shape = (2, 1, 7, 9) if batch_weights else (1, 1, 7, 9)
    weights = [torch.rand(shape, generator=g, dtype=torch.float64) for _ in pairs]
    weights[0][..., 0, :] = 0.0  # an incomplete pair: its weight is 0 there
    upstream = [torch.randn(2, 1, 7, 9, generator=g, dtype=torch.float64) for _ in range(3)]

    plain = _forward_sums(depth, tuple(weights), pairs, dilation)  # autograd's own backward
    loss = sum((s * u).sum() for s, u in zip(plain, upstream, strict=True))
    reference = torch.autograd.grad(loss, depth)[0]
    sums = pair_sums(depth, weights, pairs, dilation)
    for got, expected in zip(sums, plain, strict=True):
        assert torch.equal(got, expected)
    got = torch.autograd.grad(sum((s * u).sum() for s, u in zip(sums, upstream, strict=True)), depth)[0]
    torch.testing.assert_close(got, reference, rtol=1e-12, atol=1e-12)


def test_second_order_gradients():
    pairs = _PAPER_PAIRS + _CORNER_PAIRS
    g = torch.Generator().manual_seed(3)
    depth = (torch.rand(1, 1, 6, 6, generator=g, dtype=torch.float64) + 0.5).requires_grad_(True)
    weights = [torch.rand(1, 1, 6, 6, generator=g, dtype=torch.float64) for _ in pairs]

    def squared_sums(d):
        return sum((s**2).sum() for s in pair_sums(d, weights, pairs, 1))

    assert torch.autograd.gradgradcheck(squared_sums, (depth,))
