r"""The 3x3 SSIM map of the photometric term, with a hand-written backward.

.. math::

    \mathrm{SSIM}(x, y) = \frac{A B}{E F + \epsilon}, \quad
    A = 2\mu_x\mu_y + c_1, \; B = 2(\overline{xy} - \mu_x\mu_y) + c_2, \;
    E = \mu_x^2 + \mu_y^2 + c_1, \; F = \overline{x^2} - \mu_x^2 + \overline{y^2} - \mu_y^2 + c_2,

with :math:`c_1 = 0.01^2`, :math:`c_2 = 0.03^2`, :math:`\epsilon = 10^{-12}`, and the
local moments :math:`\mu_x = \mathcal{G}x`, :math:`\overline{xy} = \mathcal{G}(xy)`, ...
taken under a 3x3 sampled Gaussian window (:math:`\sigma = 1.5`) over a reflect-padded
image: exactly the map of ``kornia.metrics.ssim(x, y, window_size=3)`` (Wang et al.,
2004), which the tests compare it with.

Kornia's map is the semantics we want, but it filters the five moments with five
separable convolutions, and autograd keeps and differentiates every intermediate map.
Here the five moments are stacked and filtered in one pass, separably: the window is
the outer product of the taps :math:`(o, m, o)`, so :math:`\mathcal{G}` is a 3-tap
filter along the width, then along the height, each adding views shifted by one pixel
in place (no padded copy).
The backward is short in closed form: with :math:`S = \mathrm{SSIM}` and
:math:`D = E F + \epsilon`,

.. math::

    \frac{\partial S}{\partial \overline{xy}} = \frac{2A}{D}, \quad
    \frac{\partial S}{\partial \overline{x^2}} = \frac{\partial S}{\partial \overline{y^2}}
    = -\frac{S E}{D}, \quad
    \frac{\partial S}{\partial \mu_x} = \frac{2}{D}\big(\mu_y (B - A) - S \mu_x (F - E)\big)

(and :math:`\mu_x \leftrightarrow \mu_y`), and the gradients of the moments return to the
images through the adjoint filter :math:`\mathcal{G}^\top`: the same taps over
shifted views without padding, with the reflected border pixels' shares added back to
the pixels they mirror. Then :math:`\partial L / \partial x = \mathcal{G}^\top g_{\mu_x} +
2x\,\mathcal{G}^\top g_{x^2} + y\,\mathcal{G}^\top g_{xy}`, where :math:`g_{x^2} =
g_{y^2}` is filtered once. The backward is written in differentiable operations; when a
graph of it is asked for (higher-order gradients) it recomputes the moments from the
images, so those gradients are exact too.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import Tensor

__all__: list[str] = []

_C1 = 0.01**2
_C2 = 0.03**2
_EPS = 1e-12


def _gaussian_taps() -> tuple[float, float]:
    """The outer and middle weights of the normalized 3-tap Gaussian with sigma 1.5."""
    outer = math.exp(-1.0 / (2.0 * 1.5**2))
    return outer / (1.0 + 2.0 * outer), 1.0 / (1.0 + 2.0 * outer)


_OUTER, _MIDDLE = _gaussian_taps()


def _three_taps(x: Tensor, dim: int, *, adjoint: bool = False) -> Tensor:
    """The 3-tap Gaussian along ``dim`` over a reflect-padded ``x``, or its adjoint.

    A singleton axis repeats its pixel. Each neighbour is added in place through a
    shifted view, with no padded copy of the map. At the borders, padding made pixel 1
    the left neighbour of pixel 0 and pixel ``n - 2`` the right neighbour of pixel
    ``n - 1``; the adjoint sends those shares back the other way.
    """
    n = x.shape[dim]
    if n == 1:
        return x * (2.0 * _OUTER + _MIDDLE)
    out = x * _MIDDLE
    out.narrow(dim, 1, n - 1).add_(x.narrow(dim, 0, n - 1), alpha=_OUTER)
    out.narrow(dim, 0, n - 1).add_(x.narrow(dim, 1, n - 1), alpha=_OUTER)
    borders = ((1, 0), (n - 2, n - 1)) if adjoint else ((0, 1), (n - 1, n - 2))
    for to, source in borders:
        out.narrow(dim, to, 1).add_(x.narrow(dim, source, 1), alpha=_OUTER)
    return out


def _gaussian(x: Tensor) -> Tensor:
    return _three_taps(_three_taps(x, -1), -2)


def _gaussian_adjoint(g: Tensor) -> Tensor:
    return _three_taps(_three_taps(g, -2, adjoint=True), -1, adjoint=True)


def _moments(x: Tensor, y: Tensor) -> Tensor:
    """The five local moments ``(5, B, C, H, W)``: mu_x, mu_y, E[x^2], E[y^2], E[xy]."""
    return _gaussian(torch.stack([x, y, x * x, y * y, x * y]))


def _factors(local: Tensor) -> tuple[Tensor, ...]:
    mu_x, mu_y, xx, yy, xy = local.unbind(0)
    mu_xy = mu_x * mu_y
    mu_xx = mu_x * mu_x
    mu_yy = mu_y * mu_y
    a = 2.0 * mu_xy + _C1
    b = 2.0 * (xy - mu_xy) + _C2
    e = mu_xx + mu_yy + _C1
    f = (xx - mu_xx) + (yy - mu_yy) + _C2
    return mu_x, mu_y, a, b, e, f, e * f + _EPS


class _SSIMMap(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, x: Tensor, y: Tensor) -> Tensor:
        local = _moments(x, y)
        _, _, a, b, _, _, d = _factors(local)
        ctx.save_for_backward(x, y, local)
        return (a * b) / d

    @staticmethod
    def backward(ctx: Any, grad: Tensor) -> tuple[Tensor | None, Tensor | None]:
        x, y, local = ctx.saved_tensors
        if torch.is_grad_enabled():  # a graph of this backward is built: the moments must be in it
            local = _moments(x, y)
        mu_x, mu_y, a, b, e, f, d = _factors(local)
        scaled = grad / d
        ssim = (a * b) / d
        shape_term = ssim * (f - e)
        g_mu = torch.stack([mu_y * (b - a) - shape_term * mu_x, mu_x * (b - a) - shape_term * mu_y])
        back = _gaussian_adjoint(
            torch.stack([*(2.0 * scaled * g_mu).unbind(0), -ssim * e * scaled, 2.0 * a * scaled])
        )
        g_mu_x, g_mu_y, g_square, g_cross = back.unbind(0)
        grad_x = g_mu_x + 2.0 * x * g_square + y * g_cross if ctx.needs_input_grad[0] else None
        grad_y = g_mu_y + 2.0 * y * g_square + x * g_cross if ctx.needs_input_grad[1] else None
        return grad_x, grad_y


def ssim_map(x: Tensor, y: Tensor) -> Tensor:
    """Per-pixel, per-channel SSIM of two ``(B, C, H, W)`` images of one floating dtype, in ``[-1, 1]``."""
    return _SSIMMap.apply(x, y)
