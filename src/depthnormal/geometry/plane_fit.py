r"""Reference normals by weighted least-squares plane fitting ("SVD normals").

For pixel :math:`i`, the back-projected points :math:`p_j = \phi(j)` of its
``k x k`` window (inside the image) with weights
:math:`w_j = \exp(-\alpha\,\mathrm{mean}_c |I(j) - I(i)|)` (:math:`w_i = 1`) give the
weighted centroid :math:`\bar p` and covariance
:math:`C = \sum_j w_j (p_j - \bar p)(p_j - \bar p)^T / \sum_j w_j`. The total
least-squares plane normal is the eigenvector of :math:`C` of its smallest
eigenvalue :math:`\lambda_0` -- the right singular vector of the smallest singular
value of the centered, weighted point matrix, hence "SVD normals".

The smallest eigenvalue comes from :func:`torch.linalg.eigvalsh`, whose gradient
:math:`\partial\lambda_0 = v_0^T\,\partial C\,v_0` is always defined. The
eigenvector is the largest cross product of two rows of :math:`C - \lambda_0 I`
(the columns of its adjugate span the null space). This gives the same normal as
:func:`torch.linalg.eigh`, but a finite gradient also where :math:`C` has a
repeated *larger* eigenvalue (e.g. an isotropic window on a fronto-parallel
plane), where ``eigh``'s backward divides by zero.

The fit minimizes *squared* residuals, so a far outlier (a point across a depth
step) needs a much smaller weight to be ignored than in
:func:`~depthnormal.geometry.depth_to_normal`, where weights scale the difference
vectors linearly: near depth edges use a larger ``alpha`` here.

Slow but exact on planes; tests use it as an independent oracle for
:func:`~depthnormal.geometry.depth_to_normal`.

References:
    Hoppe et al., *Surface reconstruction from unorganized points*, SIGGRAPH 1992.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from depthnormal._checks import (
    check_alpha,
    check_depth,
    check_intrinsics,
    check_like,
    check_positive_int,
)
from depthnormal._dtype import working_dtype
from depthnormal._edges import color_difference, edge_weight
from depthnormal.geometry.camera import _rays
from depthnormal.geometry.depth_to_normal import DEFAULT_ALPHA

__all__ = ["PlaneFitNormal", "plane_fit_normal"]

# (row a, row b) pairs of the 3x3 matrix whose cross products span its null space.
_ROW_PAIRS = ((0, 1), (0, 2), (1, 2))


def _window(x: Tensor, kernel_size: int) -> Tensor:
    """``(B, C, k*k, H*W)`` window values around each pixel, zero outside the image."""
    b, c = x.shape[:2]
    cols = F.unfold(x, kernel_size, padding=kernel_size // 2)
    return cols.view(b, c, kernel_size * kernel_size, -1)


def _smallest_eigenvector(cov: Tensor) -> tuple[Tensor, Tensor]:
    """Eigenvector (unnormalized) of the smallest eigenvalue of ``(..., 3, 3)``, and its norm."""
    lowest = torch.linalg.eigvalsh(cov)[..., 0]
    shifted = cov - lowest[..., None, None] * torch.eye(3, dtype=cov.dtype, device=cov.device)
    crosses = torch.stack(
        [torch.linalg.cross(shifted[..., a, :], shifted[..., b, :], dim=-1) for a, b in _ROW_PAIRS],
        dim=-2,
    )
    lengths = crosses.norm(dim=-1)
    best = lengths.argmax(dim=-1, keepdim=True)
    vector = torch.gather(crosses, -2, best[..., None].expand(*best.shape, 3)).squeeze(-2)
    return vector, torch.gather(lengths, -1, best).squeeze(-1)


def _check_options(kernel_size: int, alpha: float) -> float:
    """The option checks shared by :func:`plane_fit_normal` and :class:`PlaneFitNormal`."""
    check_positive_int(kernel_size, "kernel_size")
    if kernel_size < 3 or kernel_size % 2 == 0:
        raise ValueError(f"kernel_size must be odd and >= 3, got {kernel_size}")
    return check_alpha(alpha)


def plane_fit_normal(
    depth: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    kernel_size: int = 3,
    alpha: float = DEFAULT_ALPHA,
) -> Tensor:
    r"""Normals of the weighted least-squares plane through each pixel's window.

    See the module documentation for the method.

    Conventions:
        OpenCV camera frame; unit normals facing the camera (:math:`N \cdot r < 0`
        for the pixel's ray :math:`r`). Window pixels outside the image are left out.
        Where the window's points do not determine a plane (numerically collinear),
        the normal is :math:`-r / \lVert r \rVert`. Computed in at least float32;
        returned in the dtype of ``depth``. ``image`` is a constant guide.

    Args:
        depth: z-depth ``(B, 1, H, W)``, finite and positive, ``H, W >= 2``.
        intrinsics: pinhole ``(3, 3)`` or ``(B, 3, 3)``.
        image: optional guide ``(B, C, H, W)`` in ``[0, 1]`` for the weights.
        kernel_size: odd window size ``k >= 3``.
        alpha: edge-weight sharpness; ``0`` (or no image) gives uniform weights.

    Returns:
        Unit normals ``(B, 3, H, W)``.

    Raises:
        ValueError: on mis-shaped or invalid inputs.
        TypeError: on non-tensor or non-floating inputs.

    Example:
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 40.0, 5.5], [0.0, 0.0, 1.0]])
        >>> normals = plane_fit_normal(torch.full((1, 1, 12, 16), 3.0), K)
        >>> torch.allclose(normals[0, :, 5, 5], torch.tensor([0.0, 0.0, -1.0]))
        True
    """
    depth = check_depth(depth, min_size=2)
    alpha = _check_options(kernel_size, alpha)
    batch, _, height, width = depth.shape
    k = check_intrinsics(intrinsics, batch, depth)
    if image is not None:
        check_like(image, "image", depth, "depth")

    dtype = working_dtype(depth.dtype)
    rays = _rays(k.to(dtype), height, width).expand(batch, 3, height, width)
    points = depth.to(dtype) * rays
    center = kernel_size * kernel_size // 2

    window = _window(points, kernel_size)  # (B, 3, k*k, HW)
    present = _window(torch.ones_like(depth[:1], dtype=dtype), kernel_size)  # (1, 1, k*k, HW)
    weights = present
    if image is not None and alpha > 0:
        colors = _window(image.to(dtype), kernel_size)
        weights = present * edge_weight(color_difference(colors, colors[:, :, center : center + 1]), alpha)
    total = weights.sum(dim=2, keepdim=True)
    mean = (weights * window).sum(dim=2, keepdim=True) / total
    centered = (window - mean) * weights.sqrt()
    # (B, HW, 3, 3) weighted scatter; its scale does not change the eigenvector, and
    # dividing by the trace keeps the eigen-solve well scaled for any depth range.
    cov = torch.einsum("bikn,bjkn->bnij", centered, centered)
    trace = cov.diagonal(dim1=-2, dim2=-1).sum(-1)
    cov = cov / trace.clamp_min(torch.finfo(dtype).tiny)[..., None, None]

    vector, length = _smallest_eigenvector(cov)
    ray = rays.flatten(2).transpose(1, 2)  # (B, HW, 3)
    determined = length > 100 * torch.finfo(dtype).eps
    safe_length = torch.where(determined, length, torch.ones_like(length))
    normal = vector / safe_length[..., None]
    facing_sign = torch.where((normal * ray).sum(-1, keepdim=True) > 0, -1.0, 1.0).to(dtype)
    normal = normal * facing_sign
    fallback = -ray / ray.norm(dim=-1, keepdim=True)
    normal = torch.where(determined[..., None], normal, fallback)
    return normal.transpose(1, 2).reshape(batch, 3, height, width).to(depth.dtype)


class PlaneFitNormal(nn.Module):
    r"""Module form of :func:`plane_fit_normal`.

    Args:
        kernel_size: odd window size ``k >= 3``.
        alpha: edge-weight sharpness.

    Shape:
        - depth ``(B, 1, H, W)``, intrinsics ``(3, 3)`` or ``(B, 3, 3)``,
          image ``(B, C, H, W)`` or ``None``; output ``(B, 3, H, W)``.

    Example:
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 40.0, 5.5], [0.0, 0.0, 1.0]])
        >>> PlaneFitNormal(kernel_size=5)(torch.ones(1, 1, 6, 8), K).shape
        torch.Size([1, 3, 6, 8])
    """

    def __init__(self, kernel_size: int = 3, alpha: float = DEFAULT_ALPHA) -> None:
        super().__init__()
        self.alpha = _check_options(kernel_size, alpha)
        self.kernel_size = kernel_size

    def forward(self, depth: Tensor, intrinsics: Tensor, image: Tensor | None = None) -> Tensor:
        """Normals ``(B, 3, H, W)``; see :func:`plane_fit_normal`."""
        return plane_fit_normal(depth, intrinsics, image, kernel_size=self.kernel_size, alpha=self.alpha)

    def extra_repr(self) -> str:
        """The options, for ``repr``."""
        return f"kernel_size={self.kernel_size}, alpha={self.alpha}"
