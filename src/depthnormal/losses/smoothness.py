r"""Edge-aware smoothness of order 1 or 2 on any map (paper Eq. 3).

.. math::

    \mathcal{L}_s(V, k) = \sum_x \sum_{d \in \{x, y\}}
        \big|\nabla^k_d V(x)\big|\; e^{-\alpha |\nabla_d I(x)|}

* Order 1: forward differences :math:`\nabla_x V(u) = V(u + 1) - V(u)`, weighted by
  the image difference between the same two pixels.
* Order 2: central second differences :math:`V(u - 1) - 2V(u) + V(u + 1)`, weighted
  by the larger of the two image differences it spans (an edge on either side
  releases the constraint).

:math:`|\cdot|` is averaged over the map's channels (so normals, 3 channels, and
depth, 1 channel, are on the same scale) and :math:`|\nabla I|` over the image's
channels, as the layers' edge weights are. ``alpha = 0`` or no image gives the
plain smoothness of Zhou et al. (2017). The ``"mean"`` reduction is the sum over
directions of the mean over each direction's differences, as in SfMLearner and
monodepth.

Order 2 vanishes exactly on maps affine in the pixel coordinates -- e.g. the
*disparity* (inverse depth) of any 3-D plane; order 1 on constant maps.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from depthnormal._checks import check_alpha, check_choice, check_like, check_map
from depthnormal._dtype import working_dtype
from depthnormal._edges import color_difference, edge_weight
from depthnormal.losses._reduce import REDUCTIONS, Reduction

__all__ = ["SmoothnessLoss", "smoothness_loss"]

#: Default image-edge sharpness of the smoothness terms (images in [0, 1]): the
#: exp(-|grad I|) of monodepth (Godard et al., 2017), a mild discount.
DEFAULT_SMOOTHNESS_ALPHA: float = 1.0


def _differences(x: Tensor, dim: int, order: int) -> Tensor:
    n = x.shape[dim]
    if order == 1:
        return x.narrow(dim, 1, n - 1) - x.narrow(dim, 0, n - 1)
    return x.narrow(dim, 0, n - 2) - 2 * x.narrow(dim, 1, n - 2) + x.narrow(dim, 2, n - 2)


def _edge_weight(image: Tensor | None, dim: int, order: int, alpha: float) -> Tensor | None:
    if image is None or alpha == 0.0:
        return None
    n = image.shape[dim]
    step = color_difference(image.narrow(dim, 1, n - 1), image.narrow(dim, 0, n - 1))
    if order == 2:
        step = torch.maximum(step.narrow(dim, 0, n - 2), step.narrow(dim, 1, n - 2))
    return edge_weight(step, alpha)


def smoothness_loss(
    values: Tensor,
    image: Tensor | None = None,
    *,
    order: int = 1,
    alpha: float = DEFAULT_SMOOTHNESS_ALPHA,
    reduction: Reduction = "mean",
) -> Tensor:
    r"""Edge-aware smoothness :math:`\mathcal{L}_s(V, k)` of a map.

    Args:
        values: map ``(B, C, H, W)``: depth or disparity (``C = 1``), normals (``C = 3``).
        image: optional guide ``(B, C', H, W)`` in ``[0, 1]``; a constant (no gradient).
        order: 1 (first differences) or 2 (second differences).
        alpha: image-edge sharpness; 0 turns edge-awareness off.
        reduction: ``"mean"`` (sum over x and y of the mean over that direction's
            differences), ``"sum"``, or ``"none"``: a ``(B, 1, H, W)`` map holding, at
            each pixel, the penalties of the differences that start (order 1) or are
            centered (order 2) there.

    Returns:
        The loss; ``"none"`` gives the per-pixel map.

    Example:
        >>> import torch
        >>> ramp = torch.arange(8.0).view(1, 1, 1, 8).expand(1, 1, 6, 8)
        >>> float(smoothness_loss(ramp, order=2)), float(smoothness_loss(ramp, order=1))
        (0.0, 1.0)
    """
    check_map(values, "values")
    check_choice(order, "order", (1, 2))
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
    terms = []
    for dim in (-1, -2):
        penalty = _differences(values, dim, order).abs().mean(dim=1, keepdim=True)
        weight = _edge_weight(None if image is None else image.to(values.dtype), dim, order, alpha)
        terms.append(penalty if weight is None else penalty * weight.to(penalty.dtype))
    if reduction == "mean":
        return (terms[0].mean() + terms[1].mean()).to(given)
    if reduction == "sum":
        return (terms[0].sum() + terms[1].sum()).to(given)
    # Place each difference at the pixel where it starts (order 1) or its center (order 2).
    lead = 0 if order == 1 else 1
    x_map = F.pad(terms[0], (lead, order - lead, 0, 0))
    y_map = F.pad(terms[1], (0, 0, lead, order - lead))
    return (x_map + y_map).to(given)


class SmoothnessLoss(nn.Module):
    """Module form of :func:`smoothness_loss`.

    Args:
        order: 1 or 2.
        alpha: image-edge sharpness.
        reduction: ``"mean"``, ``"sum"`` or ``"none"``.

    Example:
        >>> import torch
        >>> float(SmoothnessLoss(order=1)(torch.ones(1, 3, 5, 5)))
        0.0
    """

    def __init__(
        self, order: int = 1, alpha: float = DEFAULT_SMOOTHNESS_ALPHA, reduction: Reduction = "mean"
    ):
        super().__init__()
        check_choice(order, "order", (1, 2))
        self.order = order
        self.alpha = check_alpha(alpha)
        check_choice(reduction, "reduction", REDUCTIONS)
        self.reduction = reduction

    def forward(self, values: Tensor, image: Tensor | None = None) -> Tensor:
        """See :func:`smoothness_loss`."""
        return smoothness_loss(values, image, order=self.order, alpha=self.alpha, reduction=self.reduction)
