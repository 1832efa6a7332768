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

from depthnormal.geometry._stencil import Offset, shift

__all__: list[str] = []

Pair = tuple[Offset, Offset]


def _combine(a: Tensor, ca: int, b: Tensor, cb: int) -> Tensor | None:
    """``ca * a + cb * b`` for small integer coefficients, skipping zero terms."""
    terms = [t * c if c not in (1, -1) else (t if c == 1 else -t) for t, c in ((a, ca), (b, cb)) if c]
    if not terms:
        return None
    return terms[0] if len(terms) == 1 else terms[0] + terms[1]


def _accumulate(total: Tensor | None, term: Tensor | None) -> Tensor | None:
    if term is None:
        return total
    return term if total is None else total + term


def _forward_sums(d: Tensor, weights: tuple[Tensor, ...], pairs: tuple[Pair, ...], s: int) -> list[Tensor]:
    neighbor: dict[Offset, Tensor] = {}
    step: dict[Offset, Tensor] = {}
    for pair in pairs:
        for o in pair:
            if o not in neighbor:
                # Zero outside the image, where the pair weights are zero.
                neighbor[o] = shift(d, o, s)
                step[o] = neighbor[o] - d
    p_sum = q_sum = s_sum = None
    for (o0, o1), w in zip(pairs, weights, strict=True):
        (du0, dv0), (du1, dv1) = o0, o1
        d0, d1 = neighbor[o0], neighbor[o1]
        a = w * step[o0] * d1
        b = w * d0 * step[o1]
        p_sum = _accumulate(p_sum, _combine(a, dv1 * s, b, -dv0 * s))
        q_sum = _accumulate(q_sum, _combine(a, du1 * s, b, -du0 * s))
        s_sum = _accumulate(s_sum, (w * d0 * d1) * ((du0 * dv1 - dv0 * du1) * s * s))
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
    # Neighbors read from one zero-padded copy, not by the forward's shifts: under
    # torch.compile the joint graph would otherwise merge the two and keep every
    # neighbor map alive from the forward to the backward.
    padded = F.pad(d, (s, s, s, s))
    height, width = d.shape[-2:]
    neighbor = {
        (du, dv): padded[..., s + dv * s : s + dv * s + height, s + du * s : s + du * s + width]
        for pair in pairs
        for du, dv in pair
    }
    at_neighbor: dict[Offset, Tensor | None] = {}
    direct: Tensor | None = None
    for (o0, o1), w in zip(pairs, weights, strict=True):
        (du0, dv0), (du1, dv1) = o0, o1
        d0, d1 = neighbor[o0], neighbor[o1]
        c_a = _combine(g_p, dv1 * s, g_q, du1 * s)
        c_b = _combine(g_p, -dv0 * s, g_q, -du0 * s)
        c_s = g_s * ((du0 * dv1 - dv0 * du1) * s * s)
        t = w * _accumulate(_accumulate(c_s, c_a), c_b)  # type: ignore[operator]
        g0, g1 = t * d1, t * d0
        if c_b is not None:
            wc_b = w * c_b
            g0 = g0 - wc_b * d
            direct = _accumulate(direct, wc_b * d0)
        if c_a is not None:
            wc_a = w * c_a
            g1 = g1 - wc_a * d
            direct = _accumulate(direct, wc_a * d1)
        at_neighbor[o0] = _accumulate(at_neighbor.get(o0), g0)
        at_neighbor[o1] = _accumulate(at_neighbor.get(o1), g1)
    grad = -direct if direct is not None else torch.zeros_like(d)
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
