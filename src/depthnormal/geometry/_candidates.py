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

with :math:`t_o = h_o D / D_o^2`. Since :math:`a` and :math:`b` are constants of each
offset, the sums factor: with :math:`q_o = h_o / D_o`, :math:`\partial L / \partial D
\mathrel{+}= F \sum_o q_o`, and with :math:`T_a = D \sum_o a\,q_o / D_o` (:math:`T_b`
alike), :math:`\partial L / \partial s_x = F T_a`, :math:`\partial L / \partial s_y =
F T_b` and :math:`\partial L / \partial F = -(T_a s_x + T_b s_y)`: a handful of passes
per offset instead of a dozen. :math:`h_o` vanishes wherever the candidate is not
used (its weight at the target is 0), in particular wherever :math:`|D_o| \le
\epsilon`, so the backward never divides by a small :math:`D_o`. It keeps the inputs,
the weights and the forward's :math:`1 / D_o` (one map per offset: recomputing them
costs about five passes over the maps per offset, more than reading them back), and
is written in differentiable operations, so higher-order gradients work too (a graph
of the backward recomputes the inverses from its inputs).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import torch
from torch import Tensor

from depthnormal.geometry._stencil import Offset, accumulate, accumulate_product, indicator, shift

__all__: list[str] = []


def _denominator(slope_x: Tensor, slope_y: Tensor, facing: Tensor, a: int, b: int) -> Tensor:
    """``F - a s_x - b s_y``; a zero coefficient costs no pass over the maps."""
    return accumulate(accumulate(facing, slope_x, -a), slope_y, -b)


class CandidateRatios(NamedTuple):
    """Per offset: ``F / D_o``, whether ``|D_o| > eps`` (0/1), and the ``1 / D_o`` behind the ratio."""

    ratios: list[Tensor]
    usable: list[Tensor]
    inverses: list[Tensor]


def candidate_ratios(
    slope_x: Tensor, slope_y: Tensor, facing: Tensor, offsets: tuple[Offset, ...], s: int, eps: float
) -> CandidateRatios:
    """Per offset, ``F / D_o``, whether ``|D_o| > eps`` (0/1 in the dtype of the maps), and ``1 / D_o``.

    Where ``|D_o| <= eps`` the ratio is ``F / (D_o + 2 eps + 1)`` (and the inverse that
    of the same shifted denominator): finite, never used. Under ``torch.compile`` no
    inverses are returned: the backward recomputes them.
    """
    ratios, usable, inverses = [], [], []
    # Compiled, the backward recomputes the inverses within its fused passes instead
    # (see _CandidateAverage.backward): none are kept.
    keep = not torch.compiler.is_compiling()
    for du, dv in offsets:
        denominator = _denominator(slope_x, slope_y, facing, du * s, dv * s)
        usable.append(indicator(torch.gt, denominator.abs(), eps))
        # |D_o + 2 eps + 1| >= eps + 1 where |D_o| <= eps; D_o itself where it is usable.
        shifted = torch.add(denominator, 1.0 - usable[-1], alpha=2.0 * eps + 1.0)
        if keep:
            inverses.append(shifted.reciprocal_())
            ratios.append(facing * inverses[-1])
        else:
            ratios.append(facing / shifted)
    return CandidateRatios(ratios, usable, inverses)


def weight_total(weights: list[Tensor] | tuple[Tensor, ...]) -> tuple[Tensor, Tensor]:
    """Whether a pixel has no candidate (0/1), and its total weight (1 where it has none)."""
    total = weights[0]
    for w in weights[1:]:
        total = total + w
    # The weights are >= 0: no candidate is a total of 0.
    no_candidate = indicator(torch.le, total, 0.0)
    return no_candidate, total + no_candidate


def _average(
    d: Tensor, ratios: list[Tensor], weights: tuple[Tensor, ...], offsets: tuple[Offset, ...], s: int
) -> Tensor:
    numerator: Tensor | None = None
    for o, w, ratio in zip(offsets, weights, ratios, strict=True):
        numerator = accumulate_product(numerator, w, shift(d * ratio, o, s))
    if numerator is None:  # pragma: no cover - offset tables
        raise RuntimeError("internal error: an empty offset table")
    no_candidate, total = weight_total(weights)
    # Without candidates the numerator is 0 and the total 1: the input depth is all that is left.
    return torch.addcmul(numerator / total, no_candidate, d)


class _CandidateAverage(torch.autograd.Function):
    @staticmethod
    def forward(
        ctx: Any,
        offsets: tuple[Offset, ...],
        dilation: int,
        eps: float,
        ratios: list[Tensor],
        inverses: list[Tensor],
        d: Tensor,
        slope_x: Tensor,
        slope_y: Tensor,
        facing: Tensor,
        *weights: Tensor,
    ) -> Tensor:
        ctx.offsets, ctx.dilation, ctx.eps, ctx.count = offsets, dilation, eps, len(weights)
        ctx.save_for_backward(d, slope_x, slope_y, facing, *weights, *inverses)
        return _average(d, ratios, weights, offsets, dilation)

    @staticmethod
    def backward(ctx: Any, grad: Tensor) -> tuple[Tensor | None, ...]:
        d, slope_x, slope_y, facing, *saved = ctx.saved_tensors
        weights, inverses = saved[: ctx.count], saved[ctx.count :]
        # The forward's inverses are constants: a graph of this backward (higher-order
        # gradients) recomputes them from the slopes and F instead, and so does a
        # compiled one (which kept none), where the recomputation fuses into its consumers.
        kept: Sequence[Tensor | None] = (
            inverses if inverses and not torch.is_grad_enabled() else [None] * ctx.count
        )
        s = ctx.dilation
        floor = max(ctx.eps, torch.finfo(d.dtype).tiny)
        no_candidate, total = weight_total(weights)
        # Where a pixel has no candidate its weights are 0, so this is never used there.
        per_weight = grad / total
        # With q_o = h_o / D_o and r_o = q_o / D_o, the sums over o factor:
        # dL/dD += F sum q_o, t_o = D r_o, so sum t_o a = D T_a and sum t_o b = D T_b.
        q_sum = t_a = t_b = None
        for (du, dv), w, inverse in zip(ctx.offsets, weights, kept, strict=True):
            a, b = du * s, dv * s
            back = shift(w * per_weight, (-du, -dv), s)  # h_o at the source pixel
            # Where back is not 0, |D_o| > eps held in the forward, so the inverse is
            # 1 / D_o; elsewhere it only has to be finite (and back * inverse = 0).
            if inverse is None:
                # The clamp keeps D_o as it was where it is used. Cheaper than selecting
                # on back != 0: a comparison and a select cost about three passes each.
                denominator = _denominator(slope_x, slope_y, facing, a, b)
                inverse = torch.reciprocal(torch.copysign(denominator.abs().clamp(min=floor), denominator))
            q = back * inverse
            q_sum = accumulate(q_sum, q)
            r = q * inverse
            t_a = accumulate(t_a, r, a)
            t_b = accumulate(t_b, r, b)
        if q_sum is None or t_a is None or t_b is None:  # pragma: no cover - offset tables
            raise RuntimeError("internal error: an offset table without x or y steps")
        grad_d = torch.addcmul(facing * q_sum, no_candidate, grad)
        t_a, t_b = t_a * d, t_b * d
        grad_facing = -(t_a * slope_x + t_b * slope_y)
        grad_slope_x, grad_slope_y = t_a * facing, t_b * facing
        options: tuple[None, ...] = (None,) * 5  # offsets, dilation, eps, ratios, inverses
        return (*options, grad_d, grad_slope_x, grad_slope_y, grad_facing, *([None] * len(weights)))


def candidate_average(
    d: Tensor,
    slope_x: Tensor,
    slope_y: Tensor,
    facing: Tensor,
    weights: list[Tensor],
    offsets: tuple[Offset, ...],
    dilation: int,
    ratios: CandidateRatios,
    eps: float,
) -> Tensor:
    """The refined depth ``(B, 1, H, W)``; gradients flow to ``d``, the slopes and ``facing``.

    ``weights`` (one per offset, at the target pixel, zero for unusable candidates)
    are constants; ``ratios`` are :func:`candidate_ratios` of the slopes and ``facing``, as
    the caller computed them to find the usable candidates with ``eps``. The backward
    keeps their inverses (one map per offset) rather than recomputing them.
    """
    detached = (w.detach() for w in weights)
    refined: Tensor = _CandidateAverage.apply(
        offsets,
        dilation,
        eps,
        [r.detach() for r in ratios.ratios],
        [v.detach() for v in ratios.inverses],
        d,
        slope_x,
        slope_y,
        facing,
        *detached,
    )
    return refined
