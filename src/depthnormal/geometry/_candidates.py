r"""The weighted candidate average of the normal-to-depth layer, with a hand-written backward.

:func:`~depthnormal.geometry.normal_to_depth` computes, at each source pixel :math:`x`
and for each offset :math:`o = (\delta u, \delta v)` at dilation :math:`s`, the ratio
:math:`\rho_o = F / D_o` of :math:`F = N \cdot r` to :math:`D_o = F - a\,s_x - b\,s_y`
(:math:`a = s\,\delta u`, :math:`b = s\,\delta v`, :math:`s_x = N_x / f_x`,
:math:`s_y = N_y / f_y`), and the candidate :math:`c_o(j) = (D \rho_o)(j + s\,o)` that
it sends to the target :math:`j`. The output is

.. math::

    D_n(j) = \frac{\sum_o w_o(j)\, c_o(j)}{\sum_o w_o(j)}

where some weight is positive, and :math:`D(j)` elsewhere; the weights are constants
(edge weights times validity). Autograd keeps every ratio and every candidate for
the backward. Their vector-Jacobian product is short: with the incoming gradient
:math:`g` and :math:`h_o(x) = (w_o\, g / \sum w)(x - s\,o)` the gradient that candidate
:math:`o` sends back to its source,

.. math::

    \frac{\partial L}{\partial D} \mathrel{+}= \sum_o h_o \rho_o, \qquad
    \frac{\partial L}{\partial F} = -\sum_o t_o (a\,s_x + b\,s_y), \qquad
    \frac{\partial L}{\partial s_x} = \sum_o t_o F a, \qquad
    \frac{\partial L}{\partial s_y} = \sum_o t_o F b,

with :math:`t_o = h_o D / D_o^2`. :math:`h_o` vanishes wherever the candidate is not
used (its weight at the target is 0), in particular wherever :math:`|D_o| \le
\epsilon`, so the backward never divides by a small :math:`D_o`. It keeps the inputs
and the weights, recomputes the ratios, and is written in differentiable operations,
so higher-order gradients work too.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from depthnormal.geometry._stencil import Offset, shift

__all__: list[str] = []


def candidate_ratios(
    slope_x: Tensor, slope_y: Tensor, facing: Tensor, offsets: tuple[Offset, ...], s: int, eps: float
) -> tuple[list[Tensor], list[Tensor]]:
    """Per offset, ``F / D_o`` (``F`` where ``|D_o| <= eps``) and whether ``|D_o| > eps``."""
    ratios, usable = [], []
    for du, dv in offsets:
        denominator = facing - (du * s) * slope_x - (dv * s) * slope_y
        usable.append(denominator.abs() > eps)
        ratios.append(facing / torch.where(usable[-1], denominator, torch.ones_like(denominator)))
    return ratios, usable


def weight_total(weights: list[Tensor] | tuple[Tensor, ...]) -> tuple[Tensor, Tensor]:
    """Whether a pixel has a candidate, and its total weight (1 where it has none)."""
    total = weights[0]
    for w in weights[1:]:
        total = total + w
    has_candidate = total > 0
    return has_candidate, torch.where(has_candidate, total, 1.0)


def _average(
    d: Tensor, ratios: list[Tensor], weights: tuple[Tensor, ...], offsets: tuple[Offset, ...], s: int
) -> Tensor:
    terms = [w * shift(d * ratio, o, s) for o, w, ratio in zip(offsets, weights, ratios, strict=True)]
    numerator = terms[0]
    for term in terms[1:]:
        numerator = numerator + term
    has_candidate, total = weight_total(weights)
    return torch.where(has_candidate, numerator / total, d)


class _CandidateAverage(torch.autograd.Function):
    @staticmethod
    def forward(
        ctx: Any,
        offsets: tuple[Offset, ...],
        dilation: int,
        ratios: list[Tensor],
        d: Tensor,
        slope_x: Tensor,
        slope_y: Tensor,
        facing: Tensor,
        *weights: Tensor,
    ) -> Tensor:
        ctx.offsets, ctx.dilation = offsets, dilation
        ctx.save_for_backward(d, slope_x, slope_y, facing, *weights)
        return _average(d, ratios, weights, offsets, dilation)

    @staticmethod
    def backward(ctx: Any, grad: Tensor) -> tuple[Tensor | None, ...]:
        d, slope_x, slope_y, facing, *weights = ctx.saved_tensors
        s = ctx.dilation
        has_candidate, total = weight_total(weights)
        per_weight = torch.where(has_candidate, grad / total, 0.0)
        grad_d = torch.where(has_candidate, 0.0, grad)
        grad_facing = grad_slope_x = grad_slope_y = None
        for (du, dv), w in zip(ctx.offsets, weights, strict=True):
            a, b = du * s, dv * s
            back = shift(w * per_weight, (-du, -dv), s)  # h_o at the source pixel
            tilt = a * slope_x + b * slope_y
            # Where back is 0 the ratio is not needed; elsewhere |D_o| > eps held in the forward.
            inverse = 1.0 / torch.where(back != 0, facing - tilt, 1.0)
            ratio = facing * inverse
            grad_d = grad_d + back * ratio
            t = back * d * inverse * inverse
            gf, gx, gy = -t * tilt, t * facing * a, t * facing * b
            grad_facing = gf if grad_facing is None else grad_facing + gf
            grad_slope_x = gx if grad_slope_x is None else grad_slope_x + gx
            grad_slope_y = gy if grad_slope_y is None else grad_slope_y + gy
        return (None, None, None, grad_d, grad_slope_x, grad_slope_y, grad_facing, *([None] * len(weights)))


def candidate_average(
    d: Tensor,
    slope_x: Tensor,
    slope_y: Tensor,
    facing: Tensor,
    weights: list[Tensor],
    offsets: tuple[Offset, ...],
    dilation: int,
    ratios: list[Tensor],
) -> Tensor:
    """The refined depth ``(B, 1, H, W)``; gradients flow to ``d``, the slopes and ``facing``.

    ``weights`` (one per offset, at the target pixel, zero for unusable candidates)
    are constants; ``ratios`` are :func:`candidate_ratios` of the slopes and ``facing``, as
    the caller computed them to find the usable candidates (the backward recomputes
    what it needs).
    """
    detached = (w.detach() for w in weights)
    ratios = [r.detach() for r in ratios]
    refined: Tensor = _CandidateAverage.apply(
        offsets, dilation, ratios, d, slope_x, slope_y, facing, *detached
    )
    return refined
