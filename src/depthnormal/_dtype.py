"""The precision rule of every op: float32/float64 native, half types widened."""

from __future__ import annotations

import torch

__all__: list[str] = []

_HALF = (torch.float16, torch.bfloat16)


def working_dtype(*dtypes: torch.dtype) -> torch.dtype:
    """The dtype an op computes in for inputs of ``dtypes``.

    float16 and bfloat16 are widened to float32: bfloat16 cannot represent pixel
    coordinates beyond 256 exactly, and float16 products of depths and pixel
    offsets overflow or underflow. Mixed inputs promote as in torch.
    """
    out = dtypes[0]
    for d in dtypes[1:]:
        out = torch.promote_types(out, d)
    return torch.float32 if out in _HALF else out
