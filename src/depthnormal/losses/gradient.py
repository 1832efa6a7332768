r"""Image-gradient matching between warped and target images (paper Eq. 8).

.. math:: \mathcal{L}_g = \sum_x M(x)\, \big\| \nabla I_t(x) - \nabla \hat I_s(x) \big\|_1

with forward differences along x and y, averaged over channels. Matching
gradients rather than intensities is insensitive to a brightness offset between
views. A difference counts only where both of its pixels are valid; it is weighted
by the mask at its first pixel.
"""

from __future__ import annotations

from torch import Tensor, nn

from depthnormal._checks import check_choice, check_like, check_map, check_mask
from depthnormal._dtype import exact_under_autocast, working_dtype
from depthnormal.losses._differences import absolute_differences, weighted_absolute_differences
from depthnormal.losses._reduce import REDUCTIONS, Reduction, masked_reduce
from depthnormal.losses._views import view_mean_weights

__all__ = ["GradientMatchingLoss", "gradient_matching_loss"]


@exact_under_autocast
def gradient_matching_loss(
    prediction: Tensor,
    target: Tensor,
    *,
    weight: Tensor | None = None,
    valid: Tensor | None = None,
    reduction: Reduction = "mean",
) -> Tensor:
    r"""L1 distance between the image gradients of a synthesized and a target image.

    Args:
        prediction: warped source :math:`\hat I_s` ``(B, C, H, W)``.
        target: target image, same shape.
        weight: explainability mask ``(B, 1, H, W)`` or None.
        valid: bool ``(B, 1, H, W)`` or None.
        reduction: ``"mean"`` (sum over x and y of the mean over that direction's
            valid differences), ``"sum"``, or ``"none"`` (``(B, 1, H, W)``: the x and y
            terms at the pixel where each difference starts).

    Returns:
        The loss; 0 for identical images and unchanged by adding a constant to one of
        them; 0 with zero gradient when nothing is valid.

    Example:
        >>> import torch
        >>> target = torch.rand(1, 3, 6, 6)
        >>> float(gradient_matching_loss(target + 0.2, target)) < 1e-6
        True
    """
    check_map(prediction, "prediction")
    check_like(target, "target", prediction, "prediction", channels=prediction.shape[1])
    check_choice(reduction, "reduction", REDUCTIONS)
    probe = prediction[:, :1]
    weight = check_mask(weight, "weight", probe, "prediction")
    valid = check_mask(valid, "valid", probe, "prediction")
    h, w = prediction.shape[-2:]
    if h < 2 or w < 2:
        raise ValueError(f"prediction must be at least 2x2 pixels, got {h}x{w}")
    total = None
    directions = _direction_differences(prediction, target, weight, valid)
    for dim, (diff, m, v) in zip((-1, -2), directions, strict=True):
        term = masked_reduce(diff, m, v, reduction)
        if reduction == "none":
            pad = (0, 1, 0, 0) if dim == -1 else (0, 0, 0, 1)
            term = nn.functional.pad(term, pad)
        total = term if total is None else total + term
    assert total is not None
    return total.to(prediction.dtype)


def _direction_differences(
    prediction: Tensor, target: Tensor, weight: Tensor | None, valid: Tensor | None
) -> list[tuple[Tensor, Tensor | None, Tensor | None]]:
    """Along x, then y: the channel-mean ``|grad(prediction - target)|``, its weight and validity.

    Each map is ``(B, 1, H, W - 1)`` or ``(B, 1, H - 1, W)``, indexed by the pixel where
    its difference starts; the weight is taken there and a difference is valid where
    both of its pixels are. Inputs are checked by the caller.
    """
    dtype = working_dtype(prediction.dtype, target.dtype)
    residual = prediction.to(dtype) - target.to(dtype)
    out = []
    for dim, diff in zip((-1, -2), absolute_differences(residual), strict=True):
        n = residual.shape[dim]
        m = None if weight is None else weight.narrow(dim, 0, n - 1)
        v = None
        if valid is not None:
            vb = valid.bool()
            v = vb.narrow(dim, 0, n - 1) & vb.narrow(dim, 1, n - 1)
        out.append((diff, m, v))
    return out


def _sum_of_view_means(
    prediction: Tensor, target: Tensor, weight: Tensor | None, valid: Tensor | None, n_src: int
) -> Tensor:
    """The objective's gradient term: per source view, the ``"mean"`` loss; summed over views.

    Rows ``b * S + s`` as in :mod:`~depthnormal.losses._views`; the same numbers as
    the sum over views of :func:`gradient_matching_loss` of each view, in one autograd
    node for both directions (:func:`~depthnormal.losses._differences.weighted_absolute_differences`).
    """
    dtype = working_dtype(prediction.dtype, target.dtype)
    residual = prediction.to(dtype) - target.to(dtype)
    kept = None if valid is None else valid.to(dtype)
    shares = []
    for dim in (-1, -2):
        n = residual.shape[dim]
        m = None if weight is None else weight.narrow(dim, 0, n - 1)
        # A difference is valid where both of its pixels are.
        v = None if kept is None else kept.narrow(dim, 0, n - 1) * kept.narrow(dim, 1, n - 1)
        shares.append(view_mean_weights(m, v, n_src, residual.narrow(dim, 0, n - 1)))
    return weighted_absolute_differences(residual, shares[0], shares[1])


class GradientMatchingLoss(nn.Module):
    """Module form of :func:`gradient_matching_loss`.

    Args:
        reduction: ``"mean"``, ``"sum"`` or ``"none"``.

    Example:
        >>> import torch
        >>> float(GradientMatchingLoss()(torch.zeros(1, 1, 4, 4), torch.zeros(1, 1, 4, 4)))
        0.0
    """

    def __init__(self, reduction: Reduction = "mean") -> None:
        super().__init__()
        check_choice(reduction, "reduction", REDUCTIONS)
        self.reduction = reduction

    def forward(
        self, prediction: Tensor, target: Tensor, weight: Tensor | None = None, valid: Tensor | None = None
    ) -> Tensor:
        """See :func:`gradient_matching_loss`."""
        return gradient_matching_loss(
            prediction, target, weight=weight, valid=valid, reduction=self.reduction
        )
