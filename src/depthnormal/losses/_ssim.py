r"""The 3x3 SSIM map of the photometric term, with its five local moments filtered in one pass.

.. math::

    \mathrm{SSIM}(x, y) = \frac{(2\mu_x\mu_y + c_1)(2\sigma_{xy} + c_2)}
    {(\mu_x^2 + \mu_y^2 + c_1)(\sigma_x^2 + \sigma_y^2 + c_2) + \epsilon}

with :math:`c_1 = 0.01^2`, :math:`c_2 = 0.03^2`, :math:`\epsilon = 10^{-12}`, and the
local moments taken under a 3x3 sampled Gaussian window (:math:`\sigma = 1.5`) over a
reflect-padded image: exactly the map of ``kornia.metrics.ssim(x, y, window_size=3)``
(Wang et al., 2004), which the tests compare it with.

Kornia's map is the semantics we want, but it filters the five moments
:math:`x, y, x^2, y^2, xy` with five separable convolutions (ten kernel calls
forward and again backward). At the training sizes that made SSIM the largest
cost of the objective, so here the moments are stacked along the channels and
filtered by one depthwise 3x3 convolution.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor

__all__: list[str] = []

_C1 = 0.01**2
_C2 = 0.03**2
_EPS = 1e-12


def _gaussian_taps() -> tuple[float, float]:
    """The outer and middle weights of the normalized 3-tap Gaussian with sigma 1.5."""
    outer = math.exp(-1.0 / (2.0 * 1.5**2))
    return outer / (1.0 + 2.0 * outer), 1.0 / (1.0 + 2.0 * outer)


def _pad_reflect(x: Tensor) -> Tensor:
    """Pad H and W by one pixel, mirrored; a singleton axis repeats its one pixel."""
    if x.shape[-1] > 1 and x.shape[-2] > 1:
        return F.pad(x, (1, 1, 1, 1), mode="reflect")
    width_mode = "reflect" if x.shape[-1] > 1 else "replicate"
    height_mode = "reflect" if x.shape[-2] > 1 else "replicate"
    x = F.pad(x, (1, 1, 0, 0), mode=width_mode)
    return F.pad(x, (0, 0, 1, 1), mode=height_mode)


def ssim_map(x: Tensor, y: Tensor) -> Tensor:
    """Per-pixel, per-channel SSIM of two ``(B, C, H, W)`` images of one floating dtype, in ``[-1, 1]``."""
    channels = x.shape[1]
    moments = torch.cat([x, y, x * x, y * y, x * y], dim=1)
    outer, middle = _gaussian_taps()
    taps = torch.tensor([outer, middle, outer], dtype=x.dtype, device=x.device)
    window = (taps[:, None] * taps[None, :]).expand(5 * channels, 1, 3, 3)
    local = F.conv2d(_pad_reflect(moments), window, groups=5 * channels)
    mu_x, mu_y, xx, yy, xy = local.split(channels, dim=1)
    mu_xy = mu_x * mu_y
    mu_xx = mu_x * mu_x
    mu_yy = mu_y * mu_y
    numerator = (2.0 * mu_xy + _C1) * (2.0 * (xy - mu_xy) + _C2)
    denominator = (mu_xx + mu_yy + _C1) * ((xx - mu_xx) + (yy - mu_yy) + _C2)
    return numerator / (denominator + _EPS)
