r"""Filling holes in depth maps: a quick diffusion fill and an image-guided smooth inpainting.

Sparse ground truth (Velodyne scans, stereo holes) must become dense before the
depth-to-normal layer can turn it into normal ground truth, as the paper does
with the colorization inpainting of the NYUv2 toolbox (Levin et al., 2004).

* :func:`fill_invalid_depth` copies filled neighbors outwards: fast, keeps every
  value within the measured range, but leaves flat plateaus -- fine for giving
  the layers a positive depth everywhere, wrong for normals.
* :func:`inpaint_depth` solves for the smoothest *disparity* (inverse depth) that
  keeps the measured pixels, with image-guided weights: each unknown pixel is the
  weighted mean of its 4 neighbors, :math:`w_{ij} = \exp(-\alpha\,\mathrm{mean}_c
  |I_i - I_j|)`, solved by red-black over-relaxation from coarse to fine. The inverse depth
  of a plane is affine in the pixel coordinates, and affine functions are harmonic,
  so with ``alpha = 0`` a plane sampled all around a hole is filled exactly (where
  a hole reaches the image border, the border acts as a mirror and the fill is
  only approximately planar); with an image, smoothing stops at color edges, as in
  the colorization method.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal._checks import check_alpha, check_like, check_map, check_positive_int, checks_enabled
from depthnormal._dtype import exact_under_autocast, working_dtype
from depthnormal._edges import color_difference, edge_weight

__all__ = ["fill_invalid_depth", "inpaint_depth"]


def _check_valid(depth: Tensor, valid: Tensor) -> None:
    if not isinstance(valid, Tensor) or valid.shape != depth.shape:
        shape = tuple(valid.shape) if isinstance(valid, Tensor) else type(valid).__name__
        raise ValueError(f"valid must have the shape of depth {tuple(depth.shape)}, got {shape}")
    if not bool(valid.flatten(1).any(dim=1).all()):
        raise ValueError("valid must mark at least one pixel of every image")
    # Values under holes are ignored (they may be NaN or inf); measured ones must be finite.
    if checks_enabled() and not bool(torch.isfinite(depth[valid.bool()]).all()):
        raise ValueError("depth must be finite where valid is true, got NaN or inf values")


@exact_under_autocast
def fill_invalid_depth(depth: Tensor, valid: Tensor) -> Tensor:
    """Fill pixels where ``valid`` is false by repeated averaging of filled neighbors.

    Each pass gives every unfilled pixel that touches a filled one the mean of its
    filled 3x3 neighbors. Measured pixels are kept; no value leaves the measured
    range. Use :func:`inpaint_depth` where the filled surface's shape matters.

    Args:
        depth: ``(B, 1, H, W)``; values at invalid pixels are ignored.
        valid: ``(B, 1, H, W)`` bool; every image needs at least one valid pixel.

    Returns:
        The filled depth, same shape and dtype.

    Example:
        >>> d = torch.tensor([[[[1.0, 0.0, 3.0]]]])
        >>> fill_invalid_depth(d, d > 0)
        tensor([[[[1., 2., 3.]]]])
    """
    check_map(depth, "depth", channels=1, finite=False)
    _check_valid(depth, valid)
    known = valid.to(depth.dtype)
    filled = torch.where(valid, depth, torch.zeros_like(depth))
    kernel = torch.ones(1, 1, 3, 3, dtype=depth.dtype, device=depth.device)
    while not bool((known > 0).all()):
        total = F.conv2d(filled * known, kernel, padding=1)
        count = F.conv2d(known, kernel, padding=1)
        grow = (known == 0) & (count > 0)
        filled = torch.where(grow, total / count.clamp_min(1), filled)
        known = torch.where(grow, torch.ones_like(known), known)
    return filled


def _neighbor_weights(image: Tensor | None, alpha: float, like: Tensor) -> Tensor:
    """``(B, 4, H, W)`` weights to the right, left, down and up neighbors (0 outside)."""
    b, _, h, w = like.shape
    ones = torch.ones(b, 1, h, w, dtype=like.dtype, device=like.device)
    inside = [
        F.pad(ones[..., :, 1:], (0, 1)),
        F.pad(ones[..., :, :-1], (1, 0)),
        F.pad(ones[..., 1:, :], (0, 0, 0, 1)),
        F.pad(ones[..., :-1, :], (0, 0, 1, 0)),
    ]
    if image is None or alpha == 0:
        return torch.cat(inside, dim=1)
    g = image.to(like.dtype)
    dx = color_difference(g[..., :, 1:], g[..., :, :-1])
    dy = color_difference(g[..., 1:, :], g[..., :-1, :])
    diffs = [F.pad(dx, (0, 1)), F.pad(dx, (1, 0)), F.pad(dy, (0, 0, 0, 1)), F.pad(dy, (0, 0, 1, 0))]
    return torch.cat([m * edge_weight(d, alpha) for m, d in zip(inside, diffs, strict=True)], dim=1)


def _relax(x: Tensor, known: Tensor, weights: Tensor, iterations: int, omega: float = 1.8) -> Tensor:
    """Red-black successive over-relaxation of the weighted-mean equations."""
    total = weights.sum(dim=1, keepdim=True).clamp_min(torch.finfo(x.dtype).tiny)
    h, w = x.shape[-2:]
    parity = (torch.arange(h, device=x.device).view(-1, 1) + torch.arange(w, device=x.device)) % 2
    colors = [(parity == c) & ~known for c in (0, 1)]
    for _ in range(iterations):
        for free in colors:
            neighbors = torch.cat(
                [
                    F.pad(x[..., :, 1:], (0, 1)),
                    F.pad(x[..., :, :-1], (1, 0)),
                    F.pad(x[..., 1:, :], (0, 0, 0, 1)),
                    F.pad(x[..., :-1, :], (0, 0, 1, 0)),
                ],
                dim=1,
            )
            mean = (weights * neighbors).sum(dim=1, keepdim=True) / total
            x = torch.where(free, x + omega * (mean - x), x)
    return x


@exact_under_autocast
def inpaint_depth(
    depth: Tensor,
    valid: Tensor,
    image: Tensor | None = None,
    *,
    alpha: float = 10.0,
    iterations: int = 60,
) -> Tensor:
    """Smooth, image-guided inpainting of depth through its inverse (see the module notes).

    Args:
        depth: ``(B, 1, H, W)``, positive where ``valid``.
        valid: ``(B, 1, H, W)`` bool of measured pixels (at least one per image).
        image: optional guide ``(B, C, H, W)`` in ``[0, 1]``.
        alpha: edge sharpness of the guide weights (0: plain harmonic interpolation).
        iterations: relaxation sweeps per pyramid level.

    Returns:
        Dense positive depth ``(B, 1, H, W)``, equal to ``depth`` where ``valid``.

    Example:
        >>> v, u = torch.meshgrid(torch.arange(9.0), torch.arange(9.0), indexing="ij")
        >>> plane = 1.0 / (0.1 + 0.01 * u + 0.02 * v)[None, None]   # affine inverse depth
        >>> known = torch.zeros_like(plane, dtype=torch.bool)
        >>> known[..., ::4, :] = True   # scan lines every 4 rows ...
        >>> known[..., :, 0] = known[..., :, -1] = True   # ... and the side columns
        >>> filled = inpaint_depth(plane, known, alpha=0.0)
        >>> bool(((filled - plane).abs() / plane).max() < 1e-5)
        True
    """
    check_map(depth, "depth", channels=1, finite=False)
    _check_valid(depth, valid)
    if image is not None:
        check_like(image, "image", depth, "depth")
    alpha = check_alpha(alpha)
    check_positive_int(iterations, "iterations")
    dtype = working_dtype(depth.dtype)
    valid = valid.bool() & (depth > 0)
    disparity = torch.where(valid, 1.0 / depth.to(dtype).clamp_min(1e-12), torch.zeros((), dtype=dtype))
    # Coarse-to-fine: relaxation smooths only a few pixels per sweep, so solve the holes at
    # lower resolutions first and use the upsampled result as the start.
    levels = [(disparity, valid.to(dtype), image)]
    while min(levels[-1][0].shape[-2:]) >= 16:
        d, k, im = levels[-1]
        weight = F.avg_pool2d(k, 2, ceil_mode=True)
        value = F.avg_pool2d(d * k, 2, ceil_mode=True) / weight.clamp_min(1e-12)
        small = None if im is None else F.avg_pool2d(im.to(dtype), 2, ceil_mode=True)
        levels.append((value, (weight > 0).to(dtype), small))
    solution = None
    for d, k, im in reversed(levels):
        known = k > 0
        if solution is None:
            start = fill_invalid_depth(torch.where(known, d, 1.0), known)
        else:
            up = F.interpolate(solution, size=d.shape[-2:], mode="bilinear", align_corners=False)
            start = torch.where(known, d, up)
        solution = _relax(start, known, _neighbor_weights(im, alpha, d), iterations)
    assert solution is not None
    filled = 1.0 / solution.clamp_min(torch.finfo(dtype).tiny)
    return torch.where(valid, depth.to(dtype), filled).to(depth.dtype)
