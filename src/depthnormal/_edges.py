r"""The one edge-weight formula of the library.

Every edge-aware op (both layers, the plane fit, the smoothness loss, the inpainting)
weighs a pair of pixels :math:`i, j` of a guide image by

.. math::

    w(i, j) = \exp\!\big(-\alpha\,\mathrm{mean}_c\,|I_c(j) - I_c(i)|\big),

images in :math:`[0, 1]`; :math:`\alpha = 0` gives uniform weights. The guide is a
constant: no gradient flows to it.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

__all__: list[str] = []


def color_difference(a: Tensor, b: Tensor) -> Tensor:
    """``mean_c |a - b|`` over the channel dimension 1, kept as a size-1 dimension."""
    with torch.no_grad():
        return (a - b).abs_().mean(dim=1, keepdim=True)


def edge_weight(
    difference: Tensor, alpha: float, *, max_exponent: float = math.inf, in_place: bool = False
) -> Tensor:
    """``exp(-alpha * difference)``, the exponent capped at ``max_exponent``.

    ``in_place=True`` overwrites ``difference`` with the weights instead of allocating.
    """
    with torch.no_grad():
        # -(alpha d) is (-alpha) d exactly; the one new tensor is then updated in place.
        exponent = difference.mul_(-alpha) if in_place else difference * -alpha
        if max_exponent < math.inf:
            exponent.clamp_(min=-max_exponent)
        return exponent.exp_()
