r"""Masked photometric reconstruction error (paper Eq. 2), with an optional SSIM mix.

.. math:: \mathcal{L}_{vs} = \sum_{x} M(x)\, \big| I_t(x) - \hat I_s(x) \big|

per source view, where :math:`\hat I_s` is the source warped into the target view
and :math:`M` the explainability mask. The absolute difference is averaged over
channels. As a documented extension (Godard et al., 2017), ``ssim_weight = w``
mixes in structural dissimilarity:
:math:`(1 - w)\,|I_t - \hat I_s| + w\,(1 - \mathrm{SSIM}(I_t, \hat I_s)) / 2`,
with the 3x3 Gaussian-window SSIM map of ``kornia.metrics.ssim`` (the same map,
its five local moments filtered in one pass); ``w = 0`` (the default) is the paper.
"""

from __future__ import annotations

from torch import Tensor, nn

from depthnormal._checks import check_choice, check_like, check_map, check_mask, check_number
from depthnormal._dtype import exact_under_autocast, working_dtype
from depthnormal.losses._reduce import REDUCTIONS, Reduction, masked_reduce
from depthnormal.losses._ssim import ssim_map

__all__ = ["PhotometricLoss", "photometric_error", "photometric_loss"]


@exact_under_autocast
def photometric_error(prediction: Tensor, target: Tensor, *, ssim_weight: float = 0.0) -> Tensor:
    """Per-pixel photometric error ``(B, 1, H, W)``: channel-mean L1, optionally mixed with SSIM.

    Args:
        prediction: synthesized image ``(B, C, H, W)`` in ``[0, 1]``.
        target: target image of the same shape.
        ssim_weight: weight ``w`` in ``[0, 1]`` of the SSIM term.

    Returns:
        The error map ``(B, 1, H, W)``.

    Example:
        >>> import torch
        >>> photometric_error(torch.zeros(1, 3, 4, 4), torch.full((1, 3, 4, 4), 0.5)).unique()
        tensor([0.5000])
    """
    check_map(prediction, "prediction")
    check_like(target, "target", prediction, "prediction", channels=prediction.shape[1])
    ssim_weight = check_number(ssim_weight, "ssim_weight", low=0.0, high=1.0)
    return _photometric_error(prediction, target, ssim_weight).to(prediction.dtype)


def _photometric_error(prediction: Tensor, target: Tensor, ssim_weight: float) -> Tensor:
    """Unchecked error map in the working dtype (half types widened to float32)."""
    dtype = working_dtype(prediction.dtype, target.dtype)
    prediction, target = prediction.to(dtype), target.to(dtype)
    l1 = (prediction - target).abs().mean(dim=1, keepdim=True)
    if ssim_weight == 0.0:
        return l1
    ssim = ssim_map(prediction, target).mean(dim=1, keepdim=True)
    return (1.0 - ssim_weight) * l1 + ssim_weight * (1.0 - ssim).clamp(0.0, 2.0) / 2.0


@exact_under_autocast
def photometric_loss(
    prediction: Tensor,
    target: Tensor,
    *,
    weight: Tensor | None = None,
    valid: Tensor | None = None,
    ssim_weight: float = 0.0,
    reduction: Reduction = "mean",
) -> Tensor:
    r"""Masked photometric loss between a synthesized and a target image (Eq. 2).

    Args:
        prediction: warped source :math:`\hat I_s` ``(B, C, H, W)``, images in ``[0, 1]``.
        target: target image :math:`I_t`, same shape.
        weight: explainability mask :math:`M` ``(B, 1, H, W)`` in ``[0, 1]``, or None.
        valid: bool ``(B, 1, H, W)`` of pixels that count (e.g. ``inverse_warp``'s
            validity), or None for all.
        ssim_weight: SSIM share ``w``; 0 is the paper's L1.
        reduction: ``"mean"`` (over valid pixels), ``"sum"`` or ``"none"`` (the
            weighted per-pixel map, zero where invalid).

    Returns:
        A scalar, or ``(B, 1, H, W)`` for ``"none"``. 0 with zero gradient when no
        pixel is valid.

    Example:
        >>> import torch
        >>> target = torch.rand(2, 3, 8, 8)
        >>> float(photometric_loss(target, target))
        0.0
    """
    check_map(prediction, "prediction")
    check_like(target, "target", prediction, "prediction", channels=prediction.shape[1])
    ssim_weight = check_number(ssim_weight, "ssim_weight", low=0.0, high=1.0)
    probe = prediction[:, :1]
    weight = check_mask(weight, "weight", probe, "prediction")
    valid = check_mask(valid, "valid", probe, "prediction")
    error = _photometric_error(prediction, target, ssim_weight)
    return masked_reduce(error, weight, valid, reduction).to(prediction.dtype)


class PhotometricLoss(nn.Module):
    """Module form of :func:`photometric_loss`.

    Args:
        ssim_weight: SSIM share ``w``; 0 is the paper's L1.
        reduction: ``"mean"``, ``"sum"`` or ``"none"``.

    Example:
        >>> import torch
        >>> PhotometricLoss()(torch.zeros(1, 3, 4, 4), torch.ones(1, 3, 4, 4))
        tensor(1.)
    """

    def __init__(self, ssim_weight: float = 0.0, reduction: Reduction = "mean") -> None:
        super().__init__()
        self.ssim_weight = check_number(ssim_weight, "ssim_weight", low=0.0, high=1.0)
        check_choice(reduction, "reduction", REDUCTIONS)
        self.reduction = reduction

    def forward(
        self, prediction: Tensor, target: Tensor, weight: Tensor | None = None, valid: Tensor | None = None
    ) -> Tensor:
        """See :func:`photometric_loss`."""
        return photometric_loss(
            prediction,
            target,
            weight=weight,
            valid=valid,
            ssim_weight=self.ssim_weight,
            reduction=self.reduction,
        )
