"""The losses in float16 and bfloat16: float32 inside, the input dtype out, at real sizes."""

import pytest
import torch

from depthnormal import losses

# Relative tolerance: the rounding of the result to the input dtype (float16 has 11
# significant bits, bfloat16 8), with a margin.
TOLERANCE = {torch.float16: 2e-3, torch.bfloat16: 1e-2}

CASES = {
    "photometric": lambda a, b: losses.photometric_loss(a, b),
    "photometric + ssim": lambda a, b: losses.photometric_loss(a, b, ssim_weight=0.85),
    "explainability (logits)": lambda a, b: losses.explainability_loss(8 * a[:, :2] - 4, from_logits=True),
    "gradient matching": lambda a, b: losses.gradient_matching_loss(a, b),
    "smoothness, order 2, values near 4e4": lambda a, b: losses.smoothness_loss(4e4 * a[:, :1], order=2),
    "smoothness, order 1, edge-aware": lambda a, b: losses.smoothness_loss(b, a, order=1),
}


@pytest.mark.parametrize("size", [(128, 416), (256, 832)], ids=["paper size", "twice"])
@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16], ids=["float16", "bfloat16"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_half_inputs_give_the_float32_answer_in_their_own_dtype(case, dtype, size):
    g = torch.Generator().manual_seed(0)
    a = torch.rand(2, 3, *size, generator=g).to(dtype)
    b = torch.rand(2, 3, *size, generator=g).to(dtype)
    half = CASES[case](a, b)
    # The same (already rounded) inputs in float32: only the loss's own arithmetic differs.
    reference = CASES[case](a.float(), b.float())
    assert half.dtype == dtype
    assert bool(torch.isfinite(half))
    assert float(half) == pytest.approx(float(reference), rel=TOLERANCE[dtype])
