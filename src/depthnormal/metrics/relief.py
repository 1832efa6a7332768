r"""Depth relief: how deep a prediction's structure is against the ground truth's.

The depth order (:func:`~depthnormal.metrics.depth_order`) says whether near and far
are the right way round; it cannot say whether the relief is too shallow or too deep,
which median-scaled Abs Rel punishes as much. For each image, over the evaluated
pixels :math:`i`, with the inverse depths divided by their medians,
:math:`u_i = (1/p_i) / \operatorname{med}(1/p)` and
:math:`v_i = (1/g_i) / \operatorname{med}(1/g)`, the *relief gain* is the least-squares
slope of :math:`u` on :math:`v`,

.. math::

    r = \frac{\operatorname{cov}(u, v)}{\operatorname{var}(v)} .

:math:`r = 1`: the prediction's inverse depth is the truth's up to a scale (median
scaling then makes it exact); :math:`0 < r < 1`: the right order, too shallow;
:math:`r > 1`: too deep; :math:`r = 0`: no linear relation, or a constant map;
:math:`r < 0`: near and far swapped, :math:`r = -1` the mirror image about the median
inverse depth that :func:`~depthnormal.sfm.reversal.reverse_depth` makes. A depth whose
relief is scaled about its median inverse depth :math:`m`,
:math:`1/D_g = m + g\,(1/D - m)`, has :math:`g` times the relief gain of :math:`D`, and
a scale of the prediction leaves :math:`r` unchanged. Inverse depth, because the warp
sees parallax, which is proportional to it. The slope measures the part of the
prediction that follows the truth: variation that does not (noise, structure the truth
lacks) leaves it unchanged on average but adds to Abs Rel, so read it beside the depth
order; a map with :math:`r = 0.9` and :math:`\rho = 0.4` spreads its relief far wider
than the truth does. A ground truth constant over an image's
evaluated pixels has no relief; its :math:`r` is defined as 0.
"""

from __future__ import annotations

import torch
from torch import Tensor

from depthnormal.metrics._median import even_median
from depthnormal.metrics.depth import Crop, evaluated_pixels, evaluated_values

__all__ = ["depth_relief"]


def _centred_normalised_inverse(depth: Tensor) -> Tensor:
    inverse = 1.0 / depth.double()
    normalised = inverse / even_median(inverse)
    return normalised - normalised.mean()


def _relief_gain(prediction: Tensor, ground_truth: Tensor) -> Tensor:
    u, v = _centred_normalised_inverse(prediction), _centred_normalised_inverse(ground_truth)
    variance = v.square().sum()
    # A constant ground truth has no relief: 0 rather than 0 / 0.
    return torch.where(variance > 0, (u * v).sum() / variance.clamp_min(1e-300), 0.0)


def depth_relief(
    prediction: Tensor,
    ground_truth: Tensor,
    *,
    valid: Tensor | None = None,
    min_depth: float = 1e-3,
    max_depth: float = 80.0,
    crop: Crop | None = None,
    per_image: bool = False,
) -> Tensor:
    """The relief gain of a predicted depth against the ground truth, per image, then averaged.

    See the module notes for the definition. The pixels are those of
    :func:`~depthnormal.metrics.depth_metrics` with the same arguments; the prediction
    is used as it is (median scaling and a scale cancel out).

    Args:
        prediction: predicted depth ``(B, 1, H, W)``, finite and positive on the
            evaluated pixels, at the ground truth's resolution.
        ground_truth: ``(B, 1, H, W)``, finite; pixels outside ``(min_depth, max_depth)``
            are ignored.
        valid: optional bool ``(B, 1, H, W)`` of further pixels to use.
        min_depth: ground truth at or below is ignored.
        max_depth: ground truth at or above is ignored.
        crop: ``"garg"``, ``"eigen"`` or None.
        per_image: return the ``(B,)`` gains instead of their mean.

    Returns:
        float64 relief gain: a 0-dim tensor, or ``(B,)`` with ``per_image``.

    Raises:
        ValueError: on the inputs :func:`~depthnormal.metrics.depth_metrics` refuses,
            for an image without evaluated pixels, and for a prediction that is not
            positive on them.

    Example:
        >>> gt = torch.arange(1.0, 17.0).reshape(1, 1, 4, 4)
        >>> depth_relief(3.0 * gt, gt).item()  # a scale does not change the relief
        1.0
        >>> flat = 1.0 / (0.5 * (1 / gt) + 0.5 * (1 / gt).quantile(0.5))  # half the relief
        >>> round(depth_relief(flat, gt).item(), 6), depth_relief(torch.ones_like(gt), gt).item()
        (0.5, 0.0)
    """
    mask = evaluated_pixels(prediction, ground_truth, valid, min_depth, max_depth, crop)
    pairs = evaluated_values(prediction, ground_truth, mask)
    for i, (p, _) in enumerate(pairs):
        if not bool((p > 0).all()):
            raise ValueError(f"prediction of image {i} must be positive where the ground truth is valid")
    per = torch.stack([_relief_gain(p, g) for p, g in pairs])
    return per if per_image else per.mean()
