r"""Edge-aware smoothness of order 1 or 2 on any map (paper Eq. 3).

.. math::

    \mathcal{L}_s(V, k) = \sum_x \sum_{d \in \{x, y\}}
        \big|\nabla^k_d V(x)\big|\; e^{-\alpha |\nabla_d I(x)|}

* Order 1: forward differences :math:`\nabla_x V(u) = V(u + 1) - V(u)`, weighted by
  the image difference between the same two pixels.
* Order 2: central second differences :math:`V(u - 1) - 2V(u) + V(u + 1)`, weighted
  by the larger of the two image differences it spans (an edge on either side
  releases the constraint).
* Order 2 with ``mixed=True``: also the mixed second difference of each 2x2 block,
  :math:`\nabla_x \nabla_y V = V(u{+}1, v{+}1) - V(u{+}1, v) - V(u, v{+}1) + V(u, v)`,
  counted twice (as :math:`\partial_x \partial_y` and :math:`\partial_y \partial_x`),
  weighted by the largest of the four image differences along the block's sides.
  This is the second-order smoothness of SfMLearner's code (Zhou et al., 2017),
  which the paper's Eq. 3 writes without the mixed terms; without them a saddle
  such as :math:`V = uv` costs nothing.

:math:`|\cdot|` is averaged over the map's channels (so normals, 3 channels, and
depth, 1 channel, are on the same scale) and :math:`|\nabla I|` over the image's
channels, as the layers' edge weights are. ``alpha = 0`` or no image gives the
plain smoothness (with ``mixed=True`` at order 2, exactly SfMLearner's). The
``"mean"`` reduction is the sum over terms of the mean over each term's differences,
as in SfMLearner and monodepth.

Order 2 vanishes exactly on maps affine in the pixel coordinates -- e.g. the
*disparity* (inverse depth) of any 3-D plane; order 1 on constant maps.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from depthnormal._checks import check_alpha, check_choice, check_like, check_map
from depthnormal._dtype import exact_under_autocast, working_dtype
from depthnormal._edges import color_difference, edge_weight
from depthnormal.losses._differences import absolute_differences, weighted_absolute_differences
from depthnormal.losses._reduce import REDUCTIONS, Reduction

__all__ = ["SmoothnessLoss", "smoothness_loss"]

#: Default image-edge sharpness of the smoothness terms (images in [0, 1]): the
#: exp(-|grad I|) of monodepth (Godard et al., 2017), a mild discount.
DEFAULT_SMOOTHNESS_ALPHA: float = 1.0


def _second_differences(x: Tensor, dim: int) -> Tensor:
    n = x.shape[dim]
    return x.narrow(dim, 0, n - 2) - 2 * x.narrow(dim, 1, n - 2) + x.narrow(dim, 2, n - 2)


def _edge_weight(image: Tensor | None, dim: int, order: int, alpha: float) -> Tensor | None:
    if image is None or alpha == 0.0:
        return None
    n = image.shape[dim]
    step = color_difference(image.narrow(dim, 1, n - 1), image.narrow(dim, 0, n - 1))
    if order == 2:
        step = torch.maximum(step.narrow(dim, 0, n - 2), step.narrow(dim, 1, n - 2))
    return edge_weight(step, alpha)


def _mixed_differences(x: Tensor) -> Tensor:
    forward_x = x[..., 1:] - x[..., :-1]
    return forward_x[..., 1:, :] - forward_x[..., :-1, :]


def _mixed_edge_weight(image: Tensor | None, alpha: float) -> Tensor | None:
    if image is None or alpha == 0.0:
        return None
    step_x = color_difference(image[..., 1:], image[..., :-1])
    step_y = color_difference(image[..., 1:, :], image[..., :-1, :])
    step = torch.maximum(
        torch.maximum(step_x[..., 1:, :], step_x[..., :-1, :]),
        torch.maximum(step_y[..., 1:], step_y[..., :-1]),
    )
    return edge_weight(step, alpha)


def _first_order_total(values: Tensor, image: Tensor | None, alpha: float, reduction: Reduction) -> Tensor:
    """The ``"mean"`` or ``"sum"`` first-order smoothness: both directions' weighted sums at once."""
    b, _, h, w = values.shape
    coefficients = []
    for dim, count in ((-1, b * h * (w - 1)), (-2, b * (h - 1) * w)):
        weight = _edge_weight(image, dim, 1, alpha)
        scale = 1.0 / count if reduction == "mean" else 1.0
        if weight is None:
            coefficients.append(values.new_full((), scale))
        else:
            coefficients.append(weight.mul_(scale) if scale != 1.0 else weight)
    return weighted_absolute_differences(values, coefficients[0], coefficients[1])


@exact_under_autocast
def smoothness_loss(
    values: Tensor,
    image: Tensor | None = None,
    *,
    order: int = 1,
    alpha: float = DEFAULT_SMOOTHNESS_ALPHA,
    mixed: bool = False,
    reduction: Reduction = "mean",
) -> Tensor:
    r"""Edge-aware smoothness :math:`\mathcal{L}_s(V, k)` of a map.

    Args:
        values: map ``(B, C, H, W)``: depth or disparity (``C = 1``), normals (``C = 3``).
        image: optional guide ``(B, C', H, W)`` in ``[0, 1]``; a constant (no gradient).
        order: 1 (first differences) or 2 (second differences).
        alpha: image-edge sharpness; 0 turns edge-awareness off.
        mixed: at order 2, add the mixed terms of Zhou et al. (twice the mixed second
            difference); an error at order 1.
        reduction: ``"mean"`` (sum over the terms of the mean over each term's
            differences), ``"sum"``, or ``"none"``: a ``(B, 1, H, W)`` map holding, at
            each pixel, the penalties of the differences that start (order 1) or are
            centered (order 2) there, and of the mixed differences of the 2x2 block
            whose top-left pixel it is.

    Returns:
        The loss; ``"none"`` gives the per-pixel map.

    Example:
        >>> import torch
        >>> ramp = torch.arange(8.0).view(1, 1, 1, 8).expand(1, 1, 6, 8)
        >>> float(smoothness_loss(ramp, order=2)), float(smoothness_loss(ramp, order=1))
        (0.0, 1.0)
        >>> v, u = torch.meshgrid(torch.arange(6.0), torch.arange(8.0), indexing="ij")
        >>> saddle = (u * v).view(1, 1, 6, 8)
        >>> float(smoothness_loss(saddle, order=2)), float(smoothness_loss(saddle, order=2, mixed=True))
        (0.0, 2.0)
    """
    check_map(values, "values")
    check_choice(order, "order", (1, 2))
    if mixed and order != 2:
        raise ValueError(f"mixed terms need order 2, got order {order}")
    check_choice(reduction, "reduction", REDUCTIONS)
    alpha = check_alpha(alpha)
    if image is not None:
        check_like(image, "image", values, "values")
    h, w = values.shape[-2:]
    if min(h, w) < order + 1:
        raise ValueError(
            f"values must be at least {order + 1}x{order + 1} pixels for order {order}, got {h}x{w}"
        )
    given = values.dtype
    values = values.to(working_dtype(given))
    guide = None if image is None else image.to(values.dtype)
    if order == 1 and reduction != "none":
        # The weighted sum in one node with a short backward (losses._differences).
        return _first_order_total(values, guide, alpha, reduction).to(given)
    if order == 1:  # along x and y in one pass, with a short backward (losses._differences)
        penalties = list(absolute_differences(values))
    else:
        penalties = [_second_differences(values, dim).abs().mean(dim=1, keepdim=True) for dim in (-1, -2)]
    terms = []
    for dim, penalty in zip((-1, -2), penalties, strict=True):
        weight = _edge_weight(guide, dim, order, alpha)
        terms.append(penalty if weight is None else penalty * weight.to(penalty.dtype))
    if mixed:
        # d/dx d/dy and d/dy d/dx of forward differences are the same numbers; SfMLearner
        # averages both, so the block's difference counts twice.
        penalty = 2 * _mixed_differences(values).abs().mean(dim=1, keepdim=True)
        weight = _mixed_edge_weight(guide, alpha)
        terms.append(penalty if weight is None else penalty * weight.to(penalty.dtype))
    if reduction != "none":
        reduce = Tensor.mean if reduction == "mean" else Tensor.sum
        total = reduce(terms[0])
        for term in terms[1:]:
            total = total + reduce(term)
        return total.to(given)
    # Place each difference at the pixel where it starts (order 1) or its center (order 2).
    lead = 0 if order == 1 else 1
    out = F.pad(terms[0], (lead, order - lead, 0, 0)) + F.pad(terms[1], (0, 0, lead, order - lead))
    if mixed:
        out = out + F.pad(terms[2], (0, 1, 0, 1))
    return out.to(given)


class SmoothnessLoss(nn.Module):
    """Module form of :func:`smoothness_loss`.

    Args:
        order: 1 or 2.
        alpha: image-edge sharpness.
        mixed: at order 2, add Zhou et al.'s mixed terms.
        reduction: ``"mean"``, ``"sum"`` or ``"none"``.

    Example:
        >>> import torch
        >>> float(SmoothnessLoss(order=1)(torch.ones(1, 3, 5, 5)))
        0.0
    """

    def __init__(
        self,
        order: int = 1,
        alpha: float = DEFAULT_SMOOTHNESS_ALPHA,
        mixed: bool = False,
        reduction: Reduction = "mean",
    ):
        super().__init__()
        check_choice(order, "order", (1, 2))
        if mixed and order != 2:
            raise ValueError(f"mixed terms need order 2, got order {order}")
        self.order = order
        self.mixed = mixed
        self.alpha = check_alpha(alpha)
        check_choice(reduction, "reduction", REDUCTIONS)
        self.reduction = reduction

    def forward(self, values: Tensor, image: Tensor | None = None) -> Tensor:
        """See :func:`smoothness_loss`."""
        return smoothness_loss(
            values, image, order=self.order, alpha=self.alpha, mixed=self.mixed, reduction=self.reduction
        )
