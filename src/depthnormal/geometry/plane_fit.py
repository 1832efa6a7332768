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

from typing import overload

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from depthnormal._checks import (
    check_alpha,
    check_depth_valid,
    check_intrinsics,
    check_like,
    check_positive_int,
)
from depthnormal._dtype import exact_under_autocast, working_dtype
from depthnormal._edges import color_difference, edge_weight
from depthnormal.geometry.camera import _rays
from depthnormal.geometry.depth_to_normal import DEFAULT_ALPHA
from depthnormal.geometry.masked import MaskedNormals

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


def _image_spread(present: Tensor, kernel_size: int, height: int, width: int) -> Tensor:
    """Bool ``(B, 1, H, W)``: whether each window's present pixels span two image directions."""
    offsets = torch.arange(kernel_size, dtype=present.dtype, device=present.device) - kernel_size // 2
    du = offsets.repeat(kernel_size).view(1, 1, -1, 1)
    dv = offsets.repeat_interleave(kernel_size).view(1, 1, -1, 1)
    count = present.sum(dim=2)
    safe = count.clamp_min(1.0)
    mean_u = (present * du).sum(dim=2) / safe
    mean_v = (present * dv).sum(dim=2) / safe
    var_u = (present * du * du).sum(dim=2) / safe - mean_u * mean_u
    var_v = (present * dv * dv).sum(dim=2) / safe - mean_v * mean_v
    cov_uv = (present * du * dv).sum(dim=2) / safe - mean_u * mean_v
    # Offsets are small integers, so a collinear window's determinant is 0 up to rounding;
    # the smallest non-collinear one (three pixels of a 3x3 window) is 2 / 27.
    spread = var_u * var_v - cov_uv * cov_uv > 1e-3
    return spread.view(present.shape[0], 1, height, width)


def _check_options(kernel_size: int, alpha: float) -> float:
    """The option checks shared by :func:`plane_fit_normal` and :class:`PlaneFitNormal`."""
    check_positive_int(kernel_size, "kernel_size")
    if kernel_size < 3 or kernel_size % 2 == 0:
        raise ValueError(f"kernel_size must be odd and >= 3, got {kernel_size}")
    return check_alpha(alpha)


@overload
def plane_fit_normal(
    depth: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: None = None,
    kernel_size: int = 3,
    alpha: float = DEFAULT_ALPHA,
) -> Tensor: ...


@overload
def plane_fit_normal(
    depth: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: Tensor,
    kernel_size: int = 3,
    alpha: float = DEFAULT_ALPHA,
) -> MaskedNormals: ...


@exact_under_autocast
def plane_fit_normal(
    depth: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: Tensor | None = None,
    kernel_size: int = 3,
    alpha: float = DEFAULT_ALPHA,
) -> Tensor | MaskedNormals:
    r"""Normals of the weighted least-squares plane through each pixel's window.

    See the module documentation for the method.

    Conventions:
        OpenCV camera frame; unit normals facing the camera (:math:`N \cdot r < 0`
        for the pixel's ray :math:`r`). Window pixels outside the image are left out.
        Where the window's points do not determine a plane (numerically collinear),
        the normal is :math:`-r / \lVert r \rVert`. Computed in at least float32;
        returned in the dtype of ``depth``. ``image`` is a constant guide. Holes:
        with ``valid``, window pixels outside it are left out too (they may hold any
        value), and a pixel's normal is defined where the pixel is valid and its
        window's valid points determine a plane: at least three pixels, not all on
        one image line (whose points would lie in a plane through the camera center).

    Args:
        depth: z-depth ``(B, 1, H, W)``, finite and positive (where ``valid``),
            ``H, W >= 2``.
        intrinsics: pinhole ``(3, 3)`` or ``(B, 3, 3)``.
        image: optional guide ``(B, C, H, W)`` in ``[0, 1]`` for the weights.
        valid: optional bool ``(B, 1, H, W)``: the measured pixels of depth with holes.
        kernel_size: odd window size ``k >= 3``.
        alpha: edge-weight sharpness; ``0`` (or no image) gives uniform weights.

    Returns:
        Unit normals ``(B, 3, H, W)``; with ``valid``, a
        :class:`~depthnormal.geometry.MaskedNormals` ``(normals, valid)`` whose
        normals are zero where undefined.

    Raises:
        ValueError: on mis-shaped or invalid inputs.
        TypeError: on non-tensor or non-floating inputs.

    Example:
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 40.0, 5.5], [0.0, 0.0, 1.0]])
        >>> normals = plane_fit_normal(torch.full((1, 1, 12, 16), 3.0), K)
        >>> torch.allclose(normals[0, :, 5, 5], torch.tensor([0.0, 0.0, -1.0]))
        True
        >>> holey = torch.full((1, 1, 12, 16), 3.0)
        >>> holey[..., 5, 5] = float("nan")             # no measurement there
        >>> normals, valid = plane_fit_normal(holey, K, valid=holey.isfinite())
        >>> bool(valid[0, 0, 5, 5]), torch.allclose(normals[0, :, 5, 6], torch.tensor([0.0, 0.0, -1.0]))
        (False, True)
    """
    depth, valid = check_depth_valid(depth, valid, min_size=2)
    alpha = _check_options(kernel_size, alpha)
    batch, _, height, width = depth.shape
    k = check_intrinsics(intrinsics, batch, depth)
    if image is not None:
        check_like(image, "image", depth, "depth")

    dtype = working_dtype(depth.dtype)
    rays = _rays(k.to(dtype), height, width).expand(batch, 3, height, width)
    d = depth.to(dtype)
    center = kernel_size * kernel_size // 2
    if valid is None:
        present = _window(torch.ones_like(d[:1]), kernel_size)  # (1, 1, k*k, HW)
    else:
        # Holes are never read: a finite stand-in with zero weight.
        d = torch.where(valid, d, torch.ones_like(d))
        present = _window(valid.to(dtype), kernel_size)  # (B, 1, k*k, HW)
    points = d * rays

    window = _window(points, kernel_size)  # (B, 3, k*k, HW)
    weights = present
    if image is not None and alpha > 0:
        colors = _window(image.to(dtype), kernel_size)
        weights = present * edge_weight(color_difference(colors, colors[:, :, center : center + 1]), alpha)
    total = weights.sum(dim=2, keepdim=True)
    # A window without valid points (only with holes) has total 0; its normal is undefined.
    mean = (weights * window).sum(dim=2, keepdim=True) / torch.where(total > 0, total, 1.0)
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
    if valid is None:
        fallback = -ray / ray.norm(dim=-1, keepdim=True)
        normal = torch.where(determined[..., None], normal, fallback)
        return normal.transpose(1, 2).reshape(batch, 3, height, width).to(depth.dtype)
    # Valid pixels along one image line back-project into a plane through the camera
    # center, which any fit returns: such a window says nothing about the surface.
    spread = _image_spread(present, kernel_size, height, width)
    defined = determined.view(batch, 1, height, width) & valid & spread
    normal = normal.transpose(1, 2).reshape(batch, 3, height, width) * defined.to(dtype)
    return MaskedNormals(normal.to(depth.dtype), defined)


class PlaneFitNormal(nn.Module):
    r"""Module form of :func:`plane_fit_normal`.

    Args:
        kernel_size: odd window size ``k >= 3``.
        alpha: edge-weight sharpness.

    Shape:
        - depth ``(B, 1, H, W)``, intrinsics ``(3, 3)`` or ``(B, 3, 3)``,
          image ``(B, C, H, W)`` or ``None``, valid bool ``(B, 1, H, W)`` or ``None``;
          output ``(B, 3, H, W)`` (with ``valid``, ``MaskedNormals``).

    Example:
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 40.0, 5.5], [0.0, 0.0, 1.0]])
        >>> PlaneFitNormal(kernel_size=5)(torch.ones(1, 1, 6, 8), K).shape
        torch.Size([1, 3, 6, 8])
    """

    def __init__(self, kernel_size: int = 3, alpha: float = DEFAULT_ALPHA) -> None:
        super().__init__()
        self.alpha = _check_options(kernel_size, alpha)
        self.kernel_size = kernel_size

    @overload
    def forward(
        self, depth: Tensor, intrinsics: Tensor, image: Tensor | None = None, valid: None = None
    ) -> Tensor: ...

    @overload
    def forward(
        self, depth: Tensor, intrinsics: Tensor, image: Tensor | None = None, *, valid: Tensor
    ) -> MaskedNormals: ...

    def forward(
        self, depth: Tensor, intrinsics: Tensor, image: Tensor | None = None, valid: Tensor | None = None
    ) -> Tensor | MaskedNormals:
        """Normals ``(B, 3, H, W)`` (with ``valid``, ``MaskedNormals``); see :func:`plane_fit_normal`."""
        size, alpha = self.kernel_size, self.alpha
        if valid is None:
            return plane_fit_normal(depth, intrinsics, image, kernel_size=size, alpha=alpha)
        return plane_fit_normal(depth, intrinsics, image, valid=valid, kernel_size=size, alpha=alpha)

    def extra_repr(self) -> str:
        """The options, for ``repr``."""
        return f"kernel_size={self.kernel_size}, alpha={self.alpha}"
