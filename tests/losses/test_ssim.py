"""The fused SSIM map against Kornia's ``ssim(window_size=3)``, its independent reference."""

from __future__ import annotations

import kornia
import pytest
import torch
from torch.autograd import gradcheck, gradgradcheck

from depthnormal.losses import photometric_error
from depthnormal.losses._ssim import ssim_map


@pytest.mark.parametrize(
    "shape", [(2, 3, 24, 32), (1, 1, 5, 7), (3, 2, 1, 9), (1, 3, 6, 1), (1, 1, 1, 1), (1, 3, 2, 2)]
)
def test_ssim_map_equals_kornia(shape: tuple[int, ...]) -> None:
    torch.manual_seed(0)
    x = torch.rand(shape, dtype=torch.float64)
    y = (x + 0.3 * torch.randn(shape, dtype=torch.float64)).clamp(0, 1)
    expected = kornia.metrics.ssim(x, y, window_size=3)
    torch.testing.assert_close(ssim_map(x, y), expected, rtol=0, atol=1e-12)


def test_ssim_map_gradients_equal_kornia() -> None:
    torch.manual_seed(1)
    x = torch.rand(2, 3, 12, 17, dtype=torch.float64, requires_grad=True)
    y = torch.rand(2, 3, 12, 17, dtype=torch.float64, requires_grad=True)
    probe = torch.randn(2, 3, 12, 17, dtype=torch.float64)
    ours = torch.autograd.grad((ssim_map(x, y) * probe).sum(), (x, y))
    theirs = torch.autograd.grad((kornia.metrics.ssim(x, y, window_size=3) * probe).sum(), (x, y))
    for a, b in zip(ours, theirs, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-12)
    assert gradcheck(ssim_map, (x[:1, :, :6, :7].detach().requires_grad_(), y[:1, :, :6, :7].detach()))


@pytest.mark.parametrize("shape", [(1, 2, 1, 6), (1, 1, 5, 1), (2, 1, 2, 3), (1, 1, 1, 1)])
def test_ssim_map_gradients_at_one_and_two_pixel_axes_equal_kornia(shape: tuple[int, ...]) -> None:
    # The borders of the adjoint filter: a singleton axis repeats its pixel, a 2-pixel
    # axis reflects each pixel onto the other.
    torch.manual_seed(4)
    x = torch.rand(shape, dtype=torch.float64, requires_grad=True)
    y = torch.rand(shape, dtype=torch.float64, requires_grad=True)
    probe = torch.randn(shape, dtype=torch.float64)
    ours = torch.autograd.grad((ssim_map(x, y) * probe).sum(), (x, y))
    theirs = torch.autograd.grad((kornia.metrics.ssim(x, y, window_size=3) * probe).sum(), (x, y))
    for a, b in zip(ours, theirs, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-12)


def test_ssim_map_second_order_gradients() -> None:
    # The backward rebuilds the moments in the graph when one is asked for.
    torch.manual_seed(5)
    x = torch.rand(1, 2, 4, 5, dtype=torch.float64, requires_grad=True)
    y = torch.rand(1, 2, 4, 5, dtype=torch.float64, requires_grad=True)
    assert gradgradcheck(ssim_map, (x, y))
    assert gradcheck(ssim_map, (x, y))


def test_ssim_map_gradient_only_for_inputs_that_need_it() -> None:
    x = torch.rand(1, 1, 4, 4, requires_grad=True)
    y = torch.rand(1, 1, 4, 4)
    ssim_map(x, y).sum().backward()
    assert x.grad is not None
    assert y.grad is None


def test_ssim_map_is_one_for_identical_images_and_symmetric() -> None:
    torch.manual_seed(2)
    x, y = torch.rand(2, 2, 3, 9, 11, dtype=torch.float64)
    torch.testing.assert_close(ssim_map(x, x), torch.ones_like(x), rtol=0, atol=1e-8)
    torch.testing.assert_close(ssim_map(x, y), ssim_map(y, x), rtol=0, atol=1e-15)


def test_photometric_error_mixes_the_kornia_map() -> None:
    torch.manual_seed(3)
    x, y = torch.rand(2, 2, 3, 10, 14)
    ssim = kornia.metrics.ssim(x, y, window_size=3).mean(dim=1, keepdim=True)
    l1 = (x - y).abs().mean(dim=1, keepdim=True)
    expected = 0.15 * l1 + 0.85 * (1 - ssim).clamp(0, 2) / 2
    torch.testing.assert_close(photometric_error(x, y, ssim_weight=0.85), expected, rtol=0, atol=1e-6)
