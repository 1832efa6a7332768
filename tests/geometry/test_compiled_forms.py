"""The layers' compiled-only code paths give the eager results.

Under ``torch.compile`` the layers take a few different, cheaper-to-fuse forms (image
differences from slices of the image, the uniform weights written once). These tests
trace them with the ``aot_eager`` backend, which runs exactly the Python the compiler
sees, and compare with eager, for the options the benchmarks do not cover: no image,
4 neighbors, dilations above 1.
"""

import pytest
import torch
from helpers import intrinsics

from depthnormal import depth_to_normal, normal_to_depth
from depthnormal.geometry import _stencil
from depthnormal.geometry._stencil import OFFSETS_4, OFFSETS_8

K = intrinsics(30.0, 28.0, 8.3, 6.1)


def _reference_differences(image: torch.Tensor, offset: tuple[int, int], s: int) -> torch.Tensor:
    """sum_c |I(x + s o) - I(x)| by explicit indexing, NaN where x + s o is outside."""
    _, _, h, w = image.shape
    du, dv = offset[0] * s, offset[1] * s
    out = torch.full((image.shape[0], 1, h, w), float("nan"), dtype=image.dtype)
    for v in range(h):
        for u in range(w):
            if 0 <= v + dv < h and 0 <= u + du < w:
                out[:, 0, v, u] = (image[:, :, v + dv, u + du] - image[:, :, v, u]).abs().sum(dim=1)
    return out


@pytest.mark.parametrize("dilation", [1, 2, 3])
@pytest.mark.parametrize("offsets", [OFFSETS_8, OFFSETS_4, ((1, 0), (1, 1), (0, -1))], ids=["8", "4", "3"])
def test_compiled_image_differences_are_the_differences_inside_and_zero_outside(
    offsets, dilation, monkeypatch
):
    image = torch.rand(2, 3, 9, 11, generator=torch.Generator().manual_seed(dilation), dtype=torch.float64)
    eager = _stencil.image_differences(image, offsets, dilation)
    monkeypatch.setattr(torch.compiler, "is_compiling", lambda: True)  # the compiled form, run eagerly
    compiled_form = _stencil.image_differences(image, offsets, dilation)
    assert set(compiled_form) == set(eager) == set(offsets)
    for o in offsets:
        reference = _reference_differences(image, o, dilation)
        inside = ~reference.isnan()
        assert int(inside.sum()) > 0
        torch.testing.assert_close(compiled_form[o][inside], reference[inside], rtol=0.0, atol=1e-15)
        torch.testing.assert_close(eager[o][inside], reference[inside], rtol=0.0, atol=1e-15)
        assert bool((compiled_form[o][~inside] == 0).all())


CASES = {
    "d2n, no image, 8 nb": lambda d, im: depth_to_normal(d, K, neighbors=8),
    "d2n, no image, 4 nb, dilation 2": lambda d, im: depth_to_normal(d, K, neighbors=4, dilation=2),
    "d2n, image, dilation 2": lambda d, im: depth_to_normal(d, K, im, dilation=2),
    "n2d, image, dilation 2": lambda d, im: normal_to_depth(d, depth_to_normal(d, K, im), K, im, dilation=2),
    "n2d, no image": lambda d, im: normal_to_depth(d, depth_to_normal(d, K), K),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_traced_layers_equal_eager_in_value_and_gradient(case):
    torch._dynamo.reset()
    g = torch.Generator().manual_seed(4)
    depth = 2.0 + torch.rand(2, 1, 12, 16, generator=g, dtype=torch.float64)
    image = torch.rand(2, 3, 12, 16, generator=g, dtype=torch.float64)
    fn = CASES[case]
    traced_fn = torch.compile(fn, fullgraph=True, backend="aot_eager")
    d1, d2 = depth.clone().requires_grad_(True), depth.clone().requires_grad_(True)
    eager, traced = fn(d1, image), traced_fn(d2, image)
    torch.testing.assert_close(traced, eager, rtol=0.0, atol=1e-12)
    weights = torch.linspace(-1, 1, eager.numel(), dtype=torch.float64).view(eager.shape)
    (eager * weights).sum().backward()
    (traced * weights).sum().backward()
    torch.testing.assert_close(d2.grad, d1.grad, rtol=0.0, atol=1e-12)
