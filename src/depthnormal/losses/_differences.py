r"""Channel-mean absolute forward differences of a map, with a hand-written backward.

For ``x`` ``(B, C, H, W)`` the two maps

.. math::

    g_x(u, v) = \tfrac{1}{C} \sum_c |x_c(u + 1, v) - x_c(u, v)|, \qquad
    g_y(u, v) = \tfrac{1}{C} \sum_c |x_c(u, v + 1) - x_c(u, v)|,

``(B, 1, H, W - 1)`` and ``(B, 1, H - 1, W)``, are the penalties of the first-order
smoothness term and of gradient matching. Autograd would keep both difference maps
and, for the backward, fill a zero map of ``x``'s size for each of the four slices and
add them up. The vector-Jacobian product is short: with :math:`t_x = \mathrm{sign}(
x(u + 1) - x(u))\, \bar g_x / C` (:math:`\bar g_x` the incoming gradient), ``x``
receives :math:`+t_x` at :math:`u + 1` and :math:`-t_x` at :math:`u`, and alike along
y. The backward keeps only ``x``, recomputes the signs and accumulates the four
contributions in one map. It is written in differentiable operations, so
higher-order gradients work too (they vanish almost everywhere, as those of
:math:`|\cdot|` do).
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor

__all__: list[str] = []


def _steps(x: Tensor) -> tuple[Tensor, Tensor]:
    """Forward differences along x and y, ``(B, C, H, W - 1)`` and ``(B, C, H - 1, W)``."""
    return x[..., 1:] - x[..., :-1], x[..., 1:, :] - x[..., :-1, :]


class _AbsoluteDifferences(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, x: Tensor) -> tuple[Tensor, Tensor]:
        ctx.save_for_backward(x)
        step_x, step_y = _steps(x)
        # The differences are fresh tensors: their absolute values may overwrite them.
        return step_x.abs_().mean(dim=1, keepdim=True), step_y.abs_().mean(dim=1, keepdim=True)

    @staticmethod
    def backward(ctx: Any, grad_x: Tensor, grad_y: Tensor) -> Tensor:
        (x,) = ctx.saved_tensors
        channels = x.shape[1]
        step_x, step_y = _steps(x)
        if torch.is_grad_enabled():  # a graph of the backward: no in-place updates
            along_x = torch.sign(step_x) * (grad_x / channels)
            along_y = torch.sign(step_y) * (grad_y / channels)
        else:  # the differences are fresh: their signs and products may overwrite them
            along_x = step_x.sign_().mul_(grad_x / channels)
            along_y = step_y.sign_().mul_(grad_y / channels)
        # +t at the far pixel of each difference, -t at its near pixel.
        grad = F.pad(along_x, (1, 0))
        grad[..., :-1] -= along_x
        grad[..., 1:, :] += along_y
        grad[..., :-1, :] -= along_y
        return grad


def absolute_differences(x: Tensor) -> tuple[Tensor, Tensor]:
    """``(g_x, g_y)``: the channel-mean absolute forward differences of ``x`` ``(B, C, H, W)``.

    ``g_x`` is ``(B, 1, H, W - 1)``, ``g_y`` ``(B, 1, H - 1, W)``, each indexed by the
    pixel where its difference starts; ``H, W >= 2``.
    """
    g_x, g_y = _AbsoluteDifferences.apply(x)
    return g_x, g_y
