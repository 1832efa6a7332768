"""Neighborhood machinery shared by the depth/normal layers.

Offsets are ``(du, dv)``: ``du`` along columns (x, right positive) and ``dv``
along rows (y, down positive), matching the OpenCV camera frame.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import overload

import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal._edges import edge_weight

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

#: The 4 axis and the 4 diagonal neighbors, in the order of returned weights.
OFFSETS_4: tuple[Offset, ...] = (RIGHT, DOWN, LEFT, UP)
OFFSETS_8: tuple[Offset, ...] = (RIGHT, DOWN, LEFT, UP, DOWN_RIGHT, DOWN_LEFT, UP_LEFT, UP_RIGHT)


def check_size_for_dilation(depth: Tensor, dilation: int, minimum: int) -> None:
    """Raise ``ValueError`` unless ``depth`` is at least ``minimum`` pixels high and wide."""
    height, width = depth.shape[-2:]
    if height < minimum or width < minimum:
        raise ValueError(
            f"depth must be at least {minimum}x{minimum} pixels for dilation={dilation}, got {height}x{width}"
        )


def shift(x: Tensor, offset: Offset, scale: int = 1) -> Tensor:
    """``x`` read at ``(u + du*scale, v + dv*scale)``, zero where that lies outside.

    A negative/positive constant pad: its backward is one pad too, whereas the
    backward of a slice of a padded tensor fills a padded-size zero buffer per view.
    """
    du, dv = offset[0] * scale, offset[1] * scale
    if du == 0 and dv == 0:
        return x
    return F.pad(x, (-du, du, -dv, dv))


@overload
def accumulate(total: Tensor, term: Tensor, coefficient: int = 1) -> Tensor: ...


@overload
def accumulate(total: None, term: Tensor, coefficient: int = 1) -> Tensor | None: ...


def accumulate(total: Tensor | None, term: Tensor, coefficient: int = 1) -> Tensor | None:
    """``total + coefficient * term`` in one pass (``None``: no terms yet; 0: no term).

    For the small integer coefficients of the stencils, ``torch.add(..., alpha=c)``
    fuses the scaling into the sum, one pass over the maps instead of two or three.
    """
    if coefficient == 0:
        return total
    if total is None:
        return term if coefficient == 1 else term * coefficient
    return torch.add(total, term, alpha=coefficient)


def accumulate_product(total: Tensor | None, x: Tensor, y: Tensor, coefficient: int = 1) -> Tensor:
    """``total + coefficient * x * y``, one pass (``addcmul``) once there is a total."""
    if total is None:
        product = x * y
        return product if coefficient == 1 else product * coefficient
    return torch.addcmul(total, x, y, value=coefficient)


def indicator(comparison: Callable[..., Tensor], x: Tensor, threshold: float) -> Tensor:
    """``comparison(x, threshold)`` as 0/1 in the dtype of ``x`` (e.g. ``indicator(torch.gt, x, 0)``).

    The layers keep their validity masks in the working dtype and combine them by
    products: a comparison written straight into a floating tensor, and a product of
    two masks, each cost about one arithmetic pass, whereas on CPUs the boolean forms
    (a comparison into ``bool``, ``torch.where`` on a mask, a cast of a mask) cost 4 to
    15 times that. Compiled, the comparison is cast instead: the compiler fuses the
    cast, and an ``out=`` buffer would be one more tensor to materialize. No gradient
    flows through a mask.
    """
    if torch.compiler.is_compiling():  # a cast the compiler fuses into the comparison's consumers
        return comparison(x.detach(), threshold).to(x.dtype)
    return comparison(x.detach(), threshold, out=torch.empty_like(x, memory_format=torch.contiguous_format))


def image_differences(image: Tensor, offsets: tuple[Offset, ...], scale: int) -> dict[Offset, Tensor]:
    """``sum_c |I(x + o) - I(x)|`` for each offset ``o * scale``, each ``(B, 1, H, W)``.

    A channel *sum*: callers fold the ``1 / C`` of the channel mean in the edge weight
    (:mod:`depthnormal._edges`) into ``alpha``, one division fewer per offset. The
    difference is symmetric, ``|I(x - o) - I(x)|`` is the map of ``+o`` read at
    ``x - o``, so only one offset of each opposite pair is computed and the other is
    the same block read shifted. Where ``x + o`` lies outside the image
    the value is finite but meaningless (the replicated border eager, 0 compiled) and
    must be masked by the caller.

    The image is treated as a constant (no gradient flows to it), which is how every
    op here uses it: as a guide for the edge weights, never as a prediction.
    """
    with torch.no_grad():
        s = scale
        height, width = image.shape[-2:]
        # Eager, the differences are taken on a replicate-padded copy of the image and
        # each map is a view of them. Compiled, they are taken between two slices of the
        # image itself and each map is zero-padded once: that form measured faster
        # compiled and slower eager (the benchmarks page, *Compiled forms*).
        margin = 0 if torch.compiler.is_compiling() else s
        grid = F.pad(image, (s, s, s, s), mode="replicate") if margin else image
        grid_height, grid_width = grid.shape[-2:]
        out: dict[Offset, Tensor] = {}
        for o in offsets:
            if o in out:
                continue
            du, dv = o[0] * s, o[1] * s
            # Rows/cols a of the grid where a and a + o both lie inside it.
            r0, r1 = max(0, -dv), grid_height - max(0, dv)
            c0, c1 = max(0, -du), grid_width - max(0, du)
            moved = grid[..., r0 + dv : r1 + dv, c0 + du : c1 + du]
            diff = (moved - grid[..., r0:r1, c0:c1]).abs_().sum(dim=1, keepdim=True)
            # Pixel x sits at grid a = x + margin, that is at diff[a - (r0, c0)]; its
            # -o neighbor's difference is the map of +o read at a - o.
            out[o] = _window(diff, margin - r0, margin - c0, height, width)
            opposite = (-o[0], -o[1])
            if opposite in offsets:
                out[opposite] = _window(diff, margin - r0 - dv, margin - c0 - du, height, width)
        return out


def _window(x: Tensor, top: int, left: int, height: int, width: int) -> Tensor:
    """The ``height x width`` map whose pixel ``(v, u)`` is ``x[..., v + top, u + left]``, 0 outside ``x``."""
    rows, cols = x.shape[-2:]
    if top >= 0 and left >= 0 and top + height <= rows and left + width <= cols:
        return x[..., top : top + height, left : left + width]
    return F.pad(x, (-left, left + width - cols, -top, top + height - rows))


# Relative weights are floored at exp(-60) ~ 1e-26 of a pixel's largest: far below any
# effect on a normalized sum, and it keeps exp() and later products out of subnormal
# numbers, which on x86 CPUs are 15-35x slower than normal ones.
_MAX_EXPONENT = 60.0
# Added to invalid candidates' dissimilarities: far above any sum of color differences,
# and finite in float32 (the narrowest working dtype).
_INVALID = 1.0e30


def shifted_exp_weights(dissimilarity: list[Tensor], valid: list[Tensor], alpha: float) -> list[Tensor]:
    """``exp(-alpha * (g - min_valid g))`` for valid candidates, 0 for the others.

    The edge weight of :mod:`depthnormal._edges` for the dissimilarities ``g``;
    ``valid`` are 0/1 masks in the dtype of ``g``, all of one shape broadcastable to it.

    Subtracting the per-pixel minimum over valid candidates rescales a pixel's
    weights by a common positive factor, which every caller normalizes away, while
    keeping the largest weight at 1 so that large ``alpha`` cannot underflow all
    weights to zero. No gradient flows through the weights (they depend on the
    image guide only).
    """
    with torch.no_grad():
        if torch.compiler.is_compiling():
            # One weight per candidate, which the compiler fuses into its consumers; the
            # stack updated in place (below) is the cheaper form only in eager mode.
            # stack + amin: inductor fuses it far better than a chain of torch.minimum.
            stacked = torch.stack(dissimilarity)
            stacked.add_(torch.stack(valid).neg_().add_(1.0), alpha=_INVALID)
            lowest = stacked.amin(dim=0)
            # The lifted values: never below the minimum, so no exponent is positive.
            return [
                edge_weight(lifted - lowest, alpha, max_exponent=_MAX_EXPONENT) * m
                for lifted, m in zip(stacked.unbind(0), valid, strict=True)
            ]
        # Eager: all candidates in one stack, each step below one pass over it, in place.
        # Invalid candidates are lifted far above any valid one before the minimum, each
        # written straight into the stack; a pixel without valid candidates gets a finite
        # minimum and all-zero weights.
        g0 = dissimilarity[0]
        stacked = g0.new_empty((len(dissimilarity), *g0.shape))
        for g, m, row in zip(dissimilarity, valid, stacked.unbind(0), strict=True):
            torch.add(g, 1.0 - m, alpha=_INVALID, out=row)
        lowest = stacked.amin(dim=0)
        weights = edge_weight(stacked.sub_(lowest), alpha, max_exponent=_MAX_EXPONENT, in_place=True)
        # w * mask: w where valid, exactly 0 elsewhere.
        rows = weights.unbind(0)
        for w, m in zip(rows, valid, strict=True):
            w.mul_(m)
        return list(rows)
