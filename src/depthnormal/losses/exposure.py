r"""Exposure gains between a synthesized and a target image.

A phone's automatic exposure and white balance change the brightness of its frames
while it films, so a source view warped into the target view can be right in
geometry and still brighter or darker by a few per cent: an error that the
photometric term (Eq. 2) asks the depth to explain. The gain of channel :math:`c`,

.. math:: g_c = \frac{\sum_x v(x)\, I_{t,c}(x)}{\sum_x v(x)\, \hat I_{s,c}(x)},

the ratio of the two images' means over the pixels :math:`v` that both show (the
warp's validity), scales :math:`\hat I_s` to the target's exposure before the
error is taken. It is the exposure correction of direct visual odometry (the
affine brightness of Engel et al., *Direct Sparse Odometry*, 2018, without its
offset) in the closed form of one ratio per image and channel, as a per-pixel
colour gain of the sensor is.
"""

from __future__ import annotations

import torch
from torch import Tensor

from depthnormal._checks import check_like, check_map, check_mask, check_number

__all__ = ["DEFAULT_MAX_GAIN", "exposure_gain"]

#: Gains are clamped to ``[1 / DEFAULT_MAX_GAIN, DEFAULT_MAX_GAIN]``: a larger change of
#: exposure between neighbouring frames is more likely a different content than a gain.
DEFAULT_MAX_GAIN = 2.0


def exposure_gain(
    prediction: Tensor,
    target: Tensor,
    valid: Tensor | None = None,
    *,
    max_gain: float = DEFAULT_MAX_GAIN,
) -> Tensor:
    r"""Per-image, per-channel gains ``g`` with ``g * prediction`` at the exposure of ``target``.

    Args:
        prediction: synthesized image :math:`\hat I_s` ``(B, C, H, W)`` (e.g. a warped
            source view), values >= 0.
        target: target image :math:`I_t`, same shape.
        valid: bool ``(B, 1, H, W)`` of the pixels both images show (e.g.
            :func:`~depthnormal.geometry.inverse_warp`'s validity), or None for all.
        max_gain: gains are clamped to ``[1 / max_gain, max_gain]`` (> 1).

    Returns:
        ``(B, C, 1, 1)`` gains in the dtype of ``prediction`` (sums taken in at least
        float32), without gradient: the ratio of the target's to the prediction's mean
        over the valid pixels, 1 where no valid pixel of ``prediction`` is above zero.

    Note:
        The gain is a constant of the loss (computed without gradient), so the depth
        cannot lower a photometric error by moving which pixels it averages; applied as
        ``g * prediction``, the error's gradient still reaches the prediction, scaled by
        :math:`g`.

    Example:
        >>> import torch
        >>> target = torch.rand(2, 3, 8, 8)
        >>> gains = exposure_gain(0.8 * target, target)
        >>> gains.shape, bool(torch.allclose(gains, torch.tensor(1.25)))
        (torch.Size([2, 3, 1, 1]), True)
    """
    check_map(prediction, "prediction")
    check_like(target, "target", prediction, "prediction", channels=prediction.shape[1])
    valid = check_mask(valid, "valid", prediction[:, :1], "prediction")
    max_gain = check_number(max_gain, "max_gain", low=1.0, strict=True)
    return _exposure_gain(prediction, target, valid, max_gain)


@torch.no_grad()
def _exposure_gain(prediction: Tensor, target: Tensor, valid: Tensor | None, max_gain: float) -> Tensor:
    """Unchecked :func:`exposure_gain`."""
    out_dtype, dtype = prediction.dtype, torch.promote_types(prediction.dtype, torch.float32)
    prediction, target = prediction.detach().to(dtype), target.detach().to(dtype)
    if valid is not None:
        weight = valid.to(dtype)
        prediction, target = prediction * weight, target * weight
    numerator = target.sum(dim=(-2, -1), keepdim=True)
    denominator = prediction.sum(dim=(-2, -1), keepdim=True)
    # Non-negative images: a zero sum means a prediction black wherever valid, nothing to scale.
    seen = denominator > 0
    gain = torch.where(seen, numerator / torch.where(seen, denominator, 1.0), 1.0)
    return gain.clamp(1.0 / max_gain, max_gain).to(out_dtype)
