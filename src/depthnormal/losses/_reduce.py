"""Masked reductions shared by the losses: explicit, NaN-free for empty masks."""

from __future__ import annotations

from typing import Literal

import torch
from torch import Tensor

from depthnormal._checks import check_choice

__all__: list[str] = []

Reduction = Literal["mean", "sum", "none"]
REDUCTIONS = ("mean", "sum", "none")


def masked_reduce(
    values: Tensor, weight: Tensor | None, valid: Tensor | None, reduction: Reduction
) -> Tensor:
    """Reduce per-pixel ``values`` ``(B, 1, H, W)`` with an optional weight and validity.

    ``"none"`` returns ``weight * values`` with invalid pixels zeroed; ``"sum"`` its sum;
    ``"mean"`` that sum divided by the number of valid pixels (all pixels when
    ``valid`` is None), and 0 when no pixel is valid -- never NaN, and the gradient
    is then zero.
    """
    check_choice(reduction, "reduction", REDUCTIONS)
    out = values if weight is None else values * weight.to(values.dtype)
    if valid is not None:
        out = torch.where(valid.bool(), out, torch.zeros_like(out))
    if reduction == "none":
        return out
    total = out.sum()
    if reduction == "sum":
        return total
    count = out.new_tensor(float(out.numel())) if valid is None else valid.bool().sum().to(out.dtype)
    return total / count.clamp_min(1.0)
