r"""Depth order: Spearman's rank correlation of predicted and true depth.

The KITTI metrics of :func:`~depthnormal.metrics.depth_metrics` say how far a
median-scaled prediction is from the ground truth, but not *what* a network learned:
a flat map, a map with near and far swapped, and a map with the right order but the
wrong relief can score alike. The depth order tells them apart. For each image, over
the evaluated pixels :math:`i`,

.. math::

    \rho = \operatorname{corr}\big(\operatorname{rank}(p_i), \operatorname{rank}(g_i)\big),

Pearson's correlation of the ranks (Spearman, 1904), with tied values given the mean
of their ranks. :math:`\rho = +1`: the prediction orders every pair of pixels as the
ground truth does; :math:`0`: no relation, or a constant map; :math:`-1`: near and far
swapped. Any increasing function of the prediction (a scale, median scaling, depth
against a monotone transform of it) leaves :math:`\rho` unchanged, so it needs no
scaling. A prediction or ground truth that is constant over an image's evaluated
pixels has no order; its :math:`\rho` is defined as 0, not NaN.
"""

from __future__ import annotations

import torch
from torch import Tensor

from depthnormal.metrics.depth import Crop, evaluated_pixels, evaluated_values

__all__ = ["depth_order", "tied_ranks"]


def tied_ranks(values: Tensor) -> Tensor:
    """Ranks ``0 .. n-1`` of a 1-D tensor, tied values sharing the mean of their ranks.

    Example:
        >>> tied_ranks(torch.tensor([3.0, 1.0, 3.0, 2.0])).tolist()
        [2.5, 0.0, 2.5, 1.0]
    """
    ordered, positions = values.sort()
    _, group, counts = torch.unique_consecutive(ordered, return_inverse=True, return_counts=True)
    ends = counts.cumsum(0)
    # A group of k equal values occupying sorted places s .. s+k-1 shares their mean.
    mean_rank = (ends - counts + ends - 1).double() / 2
    ranks = torch.empty(values.numel(), dtype=torch.float64, device=values.device)
    ranks[positions] = mean_rank[group]
    return ranks


def _rank_correlation(p: Tensor, g: Tensor) -> Tensor:
    rp = tied_ranks(p)
    rg = tied_ranks(g)
    rp = rp - rp.mean()
    rg = rg - rg.mean()
    denominator = (rp.square().sum() * rg.square().sum()).sqrt()
    # A constant map has no order: 0 rather than 0 / 0.
    return torch.where(denominator > 0, (rp * rg).sum() / denominator.clamp_min(1e-300), 0.0)


def depth_order(
    prediction: Tensor,
    ground_truth: Tensor,
    *,
    valid: Tensor | None = None,
    min_depth: float = 1e-3,
    max_depth: float = 80.0,
    crop: Crop | None = None,
    per_image: bool = False,
) -> Tensor:
    """Spearman's rank correlation of predicted and true depth, per image, then averaged.

    The pixels are those of :func:`~depthnormal.metrics.depth_metrics` with the same
    arguments: ground truth strictly inside ``(min_depth, max_depth)``, inside
    ``valid`` and the crop. The prediction is used as it is (no scaling or clamping:
    neither can change its order, except that clamping would tie values).

    Args:
        prediction: predicted depth ``(B, 1, H, W)``, finite, at the ground truth's
            resolution. Predicted disparity works too, with the sign of ρ flipped.
        ground_truth: ``(B, 1, H, W)``, finite; pixels outside ``(min_depth, max_depth)``
            are ignored.
        valid: optional bool ``(B, 1, H, W)`` of further pixels to use.
        min_depth: ground truth at or below is ignored.
        max_depth: ground truth at or above is ignored.
        crop: ``"garg"``, ``"eigen"`` or None.
        per_image: return the ``(B,)`` correlations instead of their mean.

    Returns:
        float64 ρ in ``[-1, 1]``: a 0-dim tensor, or ``(B,)`` with ``per_image``.

    Raises:
        ValueError: on the inputs :func:`~depthnormal.metrics.depth_metrics` refuses,
            and for an image without evaluated pixels.

    Example:
        >>> gt = torch.arange(1.0, 17.0).reshape(1, 1, 4, 4)
        >>> depth_order(gt.sqrt(), gt).item(), depth_order(1 / gt, gt).item()
        (1.0, -1.0)
        >>> depth_order(torch.ones_like(gt), gt).item()   # a constant map has no order
        0.0
    """
    mask = evaluated_pixels(prediction, ground_truth, valid, min_depth, max_depth, crop)
    pairs = evaluated_values(prediction, ground_truth, mask)
    per = torch.stack([_rank_correlation(p, g) for p, g in pairs])
    return per if per_image else per.mean()
