r"""The three scalar sums of the depth-to-normal layer, with a hand-written backward.

:func:`~depthnormal.geometry.depth_to_normal` reduces each pixel's weighted cross
products to

.. math::

    \tilde P = \sum_p s\,(\delta v_1 a_p - \delta v_0 b_p), \quad
    \tilde Q = \sum_p s\,(\delta u_1 a_p - \delta u_0 b_p), \quad
    \tilde S = \sum_p s^2 A_p\, w_p D_0 D_1,

with :math:`a_p = w_p (D_0 - D) D_1`, :math:`b_p = w_p D_0 (D_1 - D)`, neighbor depths
:math:`D_k(x) = D(x + s\,o_k)`, pair area :math:`A_p = \delta u_0 \delta v_1 - \delta v_0
\delta u_1` and dilation :math:`s` (see that module). Autograd would keep every
product :math:`a_p, b_p` and every neighbor map for the backward: about twenty maps of
the image's size. The sums are bilinear in the depths, so their vector-Jacobian
product is short: with incoming gradients :math:`g_P, g_Q, g_S`, per pair
:math:`c_a = s(\delta v_1 g_P + \delta u_1 g_Q)`, :math:`c_b = -s(\delta v_0 g_P +
\delta u_0 g_Q)`, :math:`c_s = s^2 A_p g_S` and :math:`t = w_p (c_a + c_b + c_s)`,

.. math::

    \frac{\partial L}{\partial D_0} = t D_1 - w_p c_b D, \qquad
    \frac{\partial L}{\partial D_1} = t D_0 - w_p c_a D, \qquad
    \frac{\partial L}{\partial D}\Big|_{\text{direct}} = -w_p (c_a D_1 + c_b D_0),

and a neighbor's gradient returns to its pixel by the opposite shift (the adjoint of
a zero-filling shift; outside the image the weights are 0). The backward keeps only
the depth and the pair weights, and recomputes the neighbor maps. It is written in
differentiable operations, so higher-order gradients work too.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal.geometry._stencil import Offset, accumulate, accumulate_product, shift

__all__: list[str] = []

Pair = tuple[Offset, Offset]


def _neighbors(d: Tensor, pairs: tuple[Pair, ...], s: int) -> dict[Offset, Tensor]:
    """``D(x + s o)`` for every offset ``o`` of the pairs: views of one zero-padded copy.

    Zero outside the image, where the pair weights are zero. One padded copy, not a
    shift per neighbor: eager it is one pass instead of eight, and compiled it is the
    form that measured faster (the benchmarks page, *Compiled forms*). Forward and
    backward each pad, so a compiled joint graph has no neighbor map of the forward's
    to keep for the backward.
    """
    padded = F.pad(d, (s, s, s, s))
    height, width = d.shape[-2:]
    return {
        (du, dv): padded[..., s + dv * s : s + dv * s + height, s + du * s : s + du * s + width]
        for pair in pairs
        for du, dv in pair
    }


def _forward_sums(d: Tensor, weights: tuple[Tensor, ...], pairs: tuple[Pair, ...], s: int) -> list[Tensor]:
    neighbor = _neighbors(d, pairs, s)
    step = {o: d_o - d for o, d_o in neighbor.items()}
    p_sum = q_sum = s_sum = None
    for (o0, o1), w in zip(pairs, weights, strict=True):
        (du0, dv0), (du1, dv1) = o0, o1
        d0, d1 = neighbor[o0], neighbor[o1]
        w_d0 = w * d0
        a = (w * step[o0]) * d1
        b = w_d0 * step[o1]
        p_sum = accumulate(accumulate(p_sum, a, dv1 * s), b, -dv0 * s)
        q_sum = accumulate(accumulate(q_sum, a, du1 * s), b, -du0 * s)
        s_sum = accumulate(s_sum, w_d0 * d1, (du0 * dv1 - dv0 * du1) * s * s)
    if p_sum is None or q_sum is None or s_sum is None:  # pragma: no cover - pair tables
        raise RuntimeError("internal error: a pair table without x, y or area terms")
    return [p_sum, q_sum, s_sum]


def _backward_sums(
    d: Tensor,
    weights: tuple[Tensor, ...],
    pairs: tuple[Pair, ...],
    s: int,
    g_p: Tensor,
    g_q: Tensor,
    g_s: Tensor,
) -> Tensor:
    neighbor = _neighbors(d, pairs, s)
    # s (dv g_P + du g_Q) for an offset (du, dv) of a pair, as a map times an integer:
    # the 8 offsets need only g_P, g_Q and, for the diagonals, their sum and difference.
    combined: dict[str, Tensor] = {}

    def along(du: int, dv: int) -> tuple[Tensor, int]:
        if du == 0:
            return g_p, dv * s
        if dv == 0:
            return g_q, du * s
        key = "sum" if du == dv else "difference"
        if key not in combined:
            combined[key] = g_p + g_q if du == dv else g_p - g_q
        return combined[key], dv * s

    at_neighbor: dict[Offset, Tensor | None] = {}
    direct: Tensor | None = None  # the pixel's own term, dL/dD|direct
    for (o0, o1), w in zip(pairs, weights, strict=True):
        (du0, dv0), (du1, dv1) = o0, o1
        d0, d1 = neighbor[o0], neighbor[o1]
        # c_a = k_a m_a and c_b = k_b m_b
        m_a, k_a = along(du1, dv1)
        m_b, k_b = along(du0, dv0)
        k_b = -k_b
        inner = g_s * ((du0 * dv1 - dv0 * du1) * s * s)
        inner = torch.add(torch.add(inner, m_a, alpha=k_a), m_b, alpha=k_b)
        t = w * inner
        w_a, w_b = w * m_a, w * m_b  # w c_a = k_a w_a, w c_b = k_b w_b
        g0 = torch.addcmul(t * d1, w_b, d, value=-k_b)
        g1 = torch.addcmul(t * d0, w_a, d, value=-k_a)
        direct = accumulate_product(accumulate_product(direct, w_a, d1, -k_a), w_b, d0, -k_b)
        at_neighbor[o0] = accumulate(at_neighbor.get(o0), g0)
        at_neighbor[o1] = accumulate(at_neighbor.get(o1), g1)
    if direct is None:  # pragma: no cover - pair tables
        raise RuntimeError("internal error: an empty pair table")
    grad = direct
    for (du, dv), g in at_neighbor.items():
        grad = grad + shift(g, (-du, -dv), s)  # type: ignore[arg-type]
    return grad


class _PairSums(torch.autograd.Function):
    @staticmethod
    def forward(
        ctx: Any, pairs: tuple[Pair, ...], dilation: int, d: Tensor, *weights: Tensor
    ) -> tuple[Tensor, ...]:
        ctx.pairs, ctx.dilation = pairs, dilation
        ctx.save_for_backward(d, *weights)
        return tuple(_forward_sums(d, weights, pairs, dilation))

    @staticmethod
    def backward(ctx: Any, g_p: Tensor, g_q: Tensor, g_s: Tensor) -> tuple[Tensor | None, ...]:
        d, *weights = ctx.saved_tensors
        grad = _backward_sums(d, tuple(weights), ctx.pairs, ctx.dilation, g_p, g_q, g_s)
        return (None, None, grad, *([None] * len(weights)))


def pair_sums(
    d: Tensor, weights: list[Tensor], pairs: tuple[Pair, ...], dilation: int
) -> tuple[Tensor, Tensor, Tensor]:
    """``(P, Q, S)`` of the pairs, each ``(B, 1, H, W)``; gradients flow to ``d`` only.

    ``weights`` (one per pair, zero where the pair is incomplete) are constants.
    """
    p_sum, q_sum, s_sum = _PairSums.apply(pairs, dilation, d, *(w.detach() for w in weights))
    return p_sum, q_sum, s_sum
