r"""Channel-mean absolute forward differences of a map, with a hand-written backward.

For ``x`` ``(B, C, H, W)`` the two maps

.. math::

    g_x(u, v) = \tfrac{1}{C} \sum_c |x_c(u + 1, v) - x_c(u, v)|, \qquad
    g_y(u, v) = \tfrac{1}{C} \sum_c |x_c(u, v + 1) - x_c(u, v)|,

``(B, 1, H, W - 1)`` and ``(B, 1, H - 1, W)``, are the penalties of the first-order
smoothness term and of gradient matching. Autograd would keep both difference maps
and their absolute values and, for the backward, fill a zero map of ``x``'s size for
each of the four slices and add them up. The vector-Jacobian product is short: with
:math:`t_x = \mathrm{sign}(x(u + 1) - x(u))\, \bar g_x / C` (:math:`\bar g_x` the
incoming gradient), ``x`` receives :math:`+t_x` at :math:`u + 1` and :math:`-t_x` at
:math:`u`, and alike along y. The backward reads the signs off the forward's
differences and accumulates the four contributions in one map. It is written in differentiable operations, so
higher-order gradients work too (they vanish almost everywhere, as those of
:math:`|\cdot|` do).

Where a loss only needs a weighted sum of the two maps (a mean, a masked mean per
source view), :func:`weighted_absolute_differences` returns that sum,
:math:`\sum_u c_x(u)\, g_x(u) + \sum_u c_y(u)\, g_y(u)`, with coefficient maps
:math:`c_x, c_y` (e.g. edge weights over a count, or explainability weights over a
view's valid pixels), in one autograd node: neither the maps :math:`g_x, g_y` nor
their products with the coefficients are kept, the backward to ``x`` is the one above
with :math:`\bar g_x = \bar L\, c_x`, and a coefficient map that needs a gradient
gets :math:`\bar L\, g_x`, recomputed.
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


def _functional_backward() -> bool:
    """Whether the backward must be functional: a graph of it is recorded, or it is compiled.

    Then it recomputes the steps from ``x`` and updates nothing in place: a graph needs
    differentiable operations, and compiled, the recomputation fuses into its consumers
    (instead of keeping two maps) while every in-place update of a slice would be
    functionalized into a copy of the whole map.
    """
    return torch.is_grad_enabled() or torch.compiler.is_compiling()


def _signed(ctx: Any, coefficients: tuple[Tensor, Tensor]) -> tuple[Tensor, Tensor]:
    """``sign(step) * c`` per direction, from the forward's steps or, for a graph, from ``x``."""
    x, step_x, step_y = ctx.saved_tensors[:3]
    if _functional_backward():
        step_x, step_y = _steps(x)
        return torch.sign(step_x) * coefficients[0], torch.sign(step_y) * coefficients[1]
    # The signs are fresh tensors: their products may overwrite them.
    return torch.sign(step_x).mul_(coefficients[0]), torch.sign(step_y).mul_(coefficients[1])


def _accumulate_adjoint(along_x: Tensor, along_y: Tensor) -> Tensor:
    """The map receiving ``+t`` at the far pixel and ``-t`` at the near pixel of each difference."""
    if _functional_backward():  # four zero-filling pads, which the compiler fuses into one pass
        return (
            F.pad(along_x, (1, 0))
            - F.pad(along_x, (0, 1))
            + F.pad(along_y, (0, 0, 1, 0))
            - F.pad(along_y, (0, 0, 0, 1))
        )
    # Columns written once: t(u - 1) - t(u) inside, -t(0) and t(W - 2) at the ends
    b, c, h, w_minus_1 = along_x.shape
    grad = along_x.new_empty((b, c, h, w_minus_1 + 1))
    torch.sub(along_x[..., :-1], along_x[..., 1:], out=grad[..., 1:-1])
    torch.neg(along_x[..., 0], out=grad[..., 0])
    grad[..., -1] = along_x[..., -1]
    grad[..., 1:, :] += along_y
    grad[..., :-1, :] -= along_y
    return grad


class _AbsoluteDifferences(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, x: Tensor) -> tuple[Tensor, Tensor]:
        step_x, step_y = _steps(x)
        # The steps are kept for their signs (reading them back is cheaper than
        # recomputing them); x for a graph of the backward.
        ctx.save_for_backward(x, step_x, step_y)
        return step_x.abs().mean(dim=1, keepdim=True), step_y.abs().mean(dim=1, keepdim=True)

    @staticmethod
    def backward(ctx: Any, grad_x: Tensor, grad_y: Tensor) -> Tensor:
        channels = ctx.saved_tensors[0].shape[1]
        return _accumulate_adjoint(*_signed(ctx, (grad_x / channels, grad_y / channels)))


class _WeightedAbsoluteDifferences(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, x: Tensor, weight_x: Tensor, weight_y: Tensor) -> Tensor:
        step_x, step_y = _steps(x)
        ctx.save_for_backward(x, step_x, step_y, weight_x, weight_y)
        # Channel sums: the 1 / C of the channel mean is applied to the two totals.
        along_x = step_x.abs().sum(dim=1, keepdim=True).mul_(weight_x).sum()
        along_y = step_y.abs().sum(dim=1, keepdim=True).mul_(weight_y).sum()
        return (along_x + along_y) / x.shape[1]

    @staticmethod
    def backward(ctx: Any, grad: Tensor) -> tuple[Tensor | None, ...]:
        x, step_x, step_y, weight_x, weight_y = ctx.saved_tensors
        scale = grad / x.shape[1]
        weight_grads: list[Tensor | None] = [None, None]
        if any(ctx.needs_input_grad[1:]):
            steps = _steps(x) if _functional_backward() else (step_x, step_y)
            for i, (step, weight) in enumerate(zip(steps, (weight_x, weight_y), strict=True)):
                if ctx.needs_input_grad[1 + i]:  # d total / d weight: the channel-mean map
                    weight_grads[i] = (step.abs().sum(dim=1, keepdim=True) * scale).sum_to_size(weight.shape)
        grad_x = None
        if ctx.needs_input_grad[0]:
            grad_x = _accumulate_adjoint(*_signed(ctx, (weight_x * scale, weight_y * scale)))
        return grad_x, weight_grads[0], weight_grads[1]


def weighted_absolute_differences(x: Tensor, weight_x: Tensor, weight_y: Tensor) -> Tensor:
    """``sum(weight_x * g_x) + sum(weight_y * g_y)`` of :func:`absolute_differences`' maps, a scalar.

    The weights have the maps' shapes, ``(B, 1, H, W - 1)`` and ``(B, 1, H - 1, W)``,
    or broadcast to them (e.g. a scalar tensor); gradients flow to them too.
    """
    return _WeightedAbsoluteDifferences.apply(x, weight_x, weight_y)


def absolute_differences(x: Tensor) -> tuple[Tensor, Tensor]:
    """``(g_x, g_y)``: the channel-mean absolute forward differences of ``x`` ``(B, C, H, W)``.

    ``g_x`` is ``(B, 1, H, W - 1)``, ``g_y`` ``(B, 1, H - 1, W)``, each indexed by the
    pixel where its difference starts; ``H, W >= 2``.
    """
    g_x, g_y = _AbsoluteDifferences.apply(x)
    return g_x, g_y
