"""Neighbourhood machinery shared by the depth/normal layers.

Offsets are ``(du, dv)``: ``du`` along columns (x, right positive) and ``dv``
along rows (y, down positive), matching the OpenCV camera frame.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

__all__: list[str] = []

Offset = tuple[int, int]

RIGHT: Offset = (1, 0)
LEFT: Offset = (-1, 0)
DOWN: Offset = (0, 1)
UP: Offset = (0, -1)
DOWN_RIGHT: Offset = (1, 1)
DOWN_LEFT: Offset = (-1, 1)
UP_RIGHT: Offset = (1, -1)
UP_LEFT: Offset = (-1, -1)

#: The 4 axis and the 4 diagonal neighbours, in the order of returned weights.
OFFSETS_4: tuple[Offset, ...] = (RIGHT, DOWN, LEFT, UP)
OFFSETS_8: tuple[Offset, ...] = (RIGHT, DOWN, LEFT, UP, DOWN_RIGHT, DOWN_LEFT, UP_LEFT, UP_RIGHT)


class Padded:
    """A map padded by ``pad`` pixels on every side, read back at integer offsets.

    Replicate padding keeps every read finite and (for depth) positive; reads that
    fall outside the image are masked by the caller, never used.
    """

    def __init__(self, x: Tensor, pad: int) -> None:
        self.pad = pad
        self.height, self.width = x.shape[-2:]
        self.padded = F.pad(x, (pad, pad, pad, pad), mode="replicate") if pad else x

    def at(self, offset: Offset, scale: int = 1) -> Tensor:
        """The map shifted so that pixel ``(u, v)`` reads ``(u + du*scale, v + dv*scale)``."""
        du, dv = offset[0] * scale, offset[1] * scale
        p = self.pad
        return self.padded[..., p + dv : p + dv + self.height, p + du : p + du + self.width]


def inside(height: int, width: int, offset: Offset, device: torch.device, scale: int = 1) -> Tensor:
    """Bool ``(1, 1, H, W)``: whether pixel ``(u, v) + offset * scale`` lies inside the image."""
    du, dv = offset[0] * scale, offset[1] * scale
    u = torch.arange(width, device=device)
    v = torch.arange(height, device=device)
    cols = (u + du >= 0) & (u + du < width)
    rows = (v + dv >= 0) & (v + dv < height)
    return rows.view(1, 1, height, 1) & cols.view(1, 1, 1, width)


def image_differences(image: Tensor, offsets: tuple[Offset, ...], scale: int) -> list[Tensor]:
    """``mean_c |I(x + o) - I(x)|`` for each offset ``o * scale``, each ``(B, 1, H, W)``.

    The image is treated as a constant (no gradient flows to it), which is how every
    op here uses it: as a guide for the edge weights, never as a prediction.
    """
    with torch.no_grad():
        padded = Padded(image, scale)
        centre = padded.at((0, 0))
        return [(padded.at(o, scale) - centre).abs().mean(dim=1, keepdim=True) for o in offsets]


def shifted_exp_weights(
    log_weights: list[Tensor], valid: list[Tensor], alpha: float
) -> list[Tensor]:
    """``valid * exp(-alpha * (g - min_valid g))`` for per-candidate dissimilarities ``g``.

    Subtracting the per-pixel minimum over valid candidates rescales a pixel's
    weights by a common positive factor, which every caller normalises away, while
    keeping the largest weight at 1 so that large ``alpha`` cannot underflow all
    weights to zero.
    """
    big = torch.finfo(log_weights[0].dtype).max
    masked = [torch.where(m, g, big) for g, m in zip(log_weights, valid, strict=True)]
    lowest = torch.stack(masked).amin(dim=0)
    lowest = torch.where(lowest < big, lowest, torch.zeros_like(lowest))
    return [
        torch.where(m, torch.exp(-alpha * (g - lowest)), torch.zeros_like(g))
        for g, m in zip(log_weights, valid, strict=True)
    ]
