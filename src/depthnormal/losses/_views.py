r"""Reductions over the source views of the batched objective, with the automask.

The objective warps all ``S`` source views of a batch at once: per-pixel maps are
``(B * S, 1, h, w)`` with row ``b * S + s`` for view ``s`` of item ``b``. Two ways to
reduce a photometric error map :math:`e_s` (already weighted by the explainability
mask, zero outside the valid pixels :math:`V_s` of each view) are offered:

* the paper's and SfMLearner's, a **sum over views of each view's mean**,
  :math:`\sum_s \frac{1}{|V_s|} \sum_{x \in V_s} e_s(x)`;
* the **per-pixel minimum reprojection** of Godard et al. (*Digging into
  self-supervised monocular depth estimation*, ICCV 2019): each pixel takes the view
  that explains it best, :math:`m(x) = \min_{s : x \in V_s} e_s(x)`, so a pixel that is
  occluded or out of view in one source is scored by the other instead of pushing the
  depth to make the wrong view match. The term is :math:`S` times the mean of
  :math:`m` over the pixels valid in some view, so that for identical views it equals
  the per-view sum and its balance with the other terms is unchanged.

The **automask** (same reference) drops the pixels that a source explains at least as
well *without* warping, :math:`e_s(x) \ge e^{\mathrm{id}}_s(x)` with
:math:`e^{\mathrm{id}}_s` the error of the unwarped source: frames where the camera
stands still, and objects that move with the camera, which would otherwise teach
infinite depth. With the minimum it compares the minima over the views, as the
reference does. The comparison uses the errors before the explainability weights and
carries no gradient.
"""

from __future__ import annotations

import torch
from torch import Tensor

__all__: list[str] = []


def _per_view(values: Tensor, n_src: int) -> Tensor:
    """``(B * S, 1, h, w)`` as ``(B, S, h, w)``."""
    return values.unflatten(0, (-1, n_src)).squeeze(2)


def view_mean_weights(weight: Tensor | None, valid: Tensor | None, n_src: int, like: Tensor) -> Tensor:
    """Per pixel, its share in the sum over views of each view's mean weighted value.

    ``weight * valid / |V_s|`` for a pixel of view ``s`` with ``|V_s|`` valid pixels
    (``(B * S, 1, h, w)``; a view without valid pixels gets 0), so that the sum over
    views of the means of a map ``values`` is ``(values * shares).sum()``. ``valid`` is
    bool or 0/1; without it every pixel counts, and ``like`` (any ``(B * S, C, h, w)``
    tensor) gives the pixels' number and the dtype; without either, a scalar.
    Gradients flow to ``weight``.
    """
    if valid is None:
        share = n_src / (like.shape[0] * like.shape[-2] * like.shape[-1])  # per view: numel / S
        return like.new_full((), share) if weight is None else weight.to(like.dtype) * share
    kept = valid.to(like.dtype)
    counts = _per_view(kept, n_src).sum(dim=(0, 2, 3))
    per_row = counts.clamp_min(1.0).reciprocal().repeat(kept.shape[0] // n_src).view(-1, 1, 1, 1)
    # A cast is a fresh map that the shares may overwrite; a given 0/1 map is not.
    shares = kept.mul_(per_row) if valid.dtype == torch.bool else kept * per_row
    return shares if weight is None else shares * weight.to(like.dtype)


def sum_of_view_means(values: Tensor, weight: Tensor | None, valid: Tensor | None, n_src: int) -> Tensor:
    """Sum over source views of each view's mean weighted value over its valid pixels.

    ``values``, ``weight`` and ``valid`` are ``(B * S, 1, h, w)`` (the last two may be
    None, as in :func:`~depthnormal.losses._reduce.masked_reduce`). A view without valid
    pixels contributes 0. Invalid pixels are weighted by 0 rather than selected out:
    their values must be finite.
    """
    return (values * view_mean_weights(weight, valid, n_src, values)).sum()


def _lowest(values: Tensor, valid: Tensor | None, n_src: int) -> tuple[Tensor, Tensor | None]:
    """Per pixel ``(B, h, w)``: the lowest value over the valid views, and whether any is valid.

    Where no view is valid the value is the largest float, with no gradient to any
    view: callers leave those pixels out.
    """
    per_view = _per_view(values, n_src)
    if valid is None:
        return per_view.amin(dim=1), None
    ok = _per_view(valid, n_src)
    big = torch.finfo(per_view.dtype).max
    lowest = torch.where(ok, per_view, big).amin(dim=1)
    return lowest, ok.any(dim=1)


def sum_of_view_minima(
    values: Tensor,
    weight: Tensor | None,
    valid: Tensor | None,
    n_src: int,
    identity: Tensor | None = None,
) -> Tensor:
    """``S`` times the mean over pixels of the minimum over valid views of the weighted values.

    With ``identity`` (the unweighted errors of the unwarped sources, same shape), a
    pixel counts only where its lowest unweighted error over the valid views is below
    the lowest identity error (the automask). Pixels valid in no view do not count; 0
    when none counts.
    """
    weighted = values if weight is None else values * weight.to(values.dtype)
    lowest, counted = _lowest(weighted, valid, n_src)
    if identity is not None:
        with torch.no_grad():
            unweighted = lowest if weight is None else _lowest(values, valid, n_src)[0]
            moving = unweighted < _per_view(identity, n_src).amin(dim=1)
        counted = moving if counted is None else counted & moving
    if counted is None:
        return lowest.mean() * n_src
    total = torch.where(counted, lowest, 0.0).sum()
    return total / counted.sum().to(total.dtype).clamp_min(1.0) * n_src


def automask(values: Tensor, identity: Tensor, valid: Tensor | None) -> Tensor:
    """Per view, the valid pixels whose warped error is below the unwarped source's error."""
    moving = values < identity  # a comparison: no gradient flows through the mask
    return moving if valid is None else valid & moving
