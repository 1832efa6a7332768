r"""Pinhole camera helpers: pixel rays, back-projection, projection, rescaling.

Conventions (see the *Conventions* docs page): OpenCV camera frame (x right,
y down, z forward), pixel ``(u, v)`` is column ``u`` and row ``v`` with its
center at integer coordinates, intrinsics
``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` of shape ``(3, 3)`` or
``(B, 3, 3)``, and depth is the z coordinate (not the ray length).

The ray of pixel ``(u, v)`` is :math:`r(u, v) = K^{-1} [u, v, 1]^T =
((u - c_x) / f_x, (v - c_y) / f_y, 1)` and the back-projected point is
:math:`\phi(u, v) = D(u, v)\, r(u, v)`.
"""

from __future__ import annotations

import torch
from torch import Tensor

from depthnormal._checks import (
    check_depth,
    check_floating,
    check_intrinsics,
    check_tensor,
    checks_enabled,
)
from depthnormal._dtype import exact_under_autocast, working_dtype

__all__ = [
    "back_project",
    "intrinsics_parameters",
    "pixel_rays",
    "project",
    "scale_intrinsics",
]


def intrinsics_parameters(intrinsics: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Split ``(B, 3, 3)`` intrinsics into ``fx, fy, cx, cy``, each ``(B, 1, 1, 1)``.

    The shape broadcasts against ``(B, C, H, W)`` maps. No checks: callers check
    the intrinsics first.

    Args:
        intrinsics: pinhole matrices ``(B, 3, 3)``.

    Returns:
        ``(fx, fy, cx, cy)``, each of shape ``(B, 1, 1, 1)``.

    Example:
        >>> K = torch.tensor([[[100.0, 0.0, 20.0], [0.0, 90.0, 10.0], [0.0, 0.0, 1.0]]])
        >>> fx, fy, cx, cy = intrinsics_parameters(K)
        >>> fx.shape, float(cy)
        (torch.Size([1, 1, 1, 1]), 10.0)
    """
    k = intrinsics.reshape(-1, 9, 1, 1)
    return k[:, 0:1], k[:, 4:5], k[:, 2:3], k[:, 5:6]


def _centered_coordinates(intrinsics: Tensor, height: int, width: int) -> tuple[Tensor, Tensor]:
    """``u - cx`` as ``(B, 1, 1, W)`` and ``v - cy`` as ``(B, 1, H, 1)``."""
    _, _, cx, cy = intrinsics_parameters(intrinsics)
    u = torch.arange(width, dtype=intrinsics.dtype, device=intrinsics.device)
    v = torch.arange(height, dtype=intrinsics.dtype, device=intrinsics.device)
    return u.view(1, 1, 1, width) - cx, v.view(1, 1, height, 1) - cy


def _rays(intrinsics: Tensor, height: int, width: int) -> Tensor:
    """Unchecked pixel rays ``(B, 3, H, W)`` with unit z."""
    fx, fy, _, _ = intrinsics_parameters(intrinsics)
    du, dv = _centered_coordinates(intrinsics, height, width)
    b = intrinsics.shape[0]
    x = (du / fx).expand(b, 1, height, width)
    y = (dv / fy).expand(b, 1, height, width)
    return torch.cat([x, y, torch.ones_like(x)], dim=1)


def _pinhole(points: Tensor, intrinsics: Tensor, z: Tensor) -> tuple[Tensor, Tensor]:
    """Unchecked projection ``u = fx X / z + cx``, ``v = fy Y / z + cy`` of ``(B, 3, ...)`` points.

    ``z`` is the caller's (already safe) divisor, broadcastable like ``points[:, 2:3]``;
    the one place the library writes the pinhole model.
    """
    fx, fy, cx, cy = (c.reshape(-1, *([1] * (points.dim() - 1))) for c in intrinsics_parameters(intrinsics))
    return fx * points[:, 0:1] / z + cx, fy * points[:, 1:2] / z + cy


@exact_under_autocast
def pixel_rays(intrinsics: Tensor, height: int, width: int) -> Tensor:
    r"""The ray :math:`K^{-1} [u, v, 1]^T` of every pixel, with unit z.

    Args:
        intrinsics: pinhole matrices ``(3, 3)`` or ``(B, 3, 3)``.
        height: image height ``H`` in pixels.
        width: image width ``W`` in pixels.

    Returns:
        Rays of shape ``(B, 3, H, W)`` (``B = 1`` for ``(3, 3)`` intrinsics) in the
        dtype of ``intrinsics`` (float32 for half types). Channel order
        ``(x, y, z)`` with ``z = 1``.

    Example:
        >>> K = torch.tensor([[2.0, 0.0, 1.0], [0.0, 4.0, 0.0], [0.0, 0.0, 1.0]])
        >>> pixel_rays(K, 1, 3)[0, :, 0]
        tensor([[-0.5000,  0.0000,  0.5000],
                [ 0.0000,  0.0000,  0.0000],
                [ 1.0000,  1.0000,  1.0000]])
    """
    intrinsics = check_tensor(intrinsics, "intrinsics")
    if height < 1 or width < 1:
        raise ValueError(f"height and width must be >= 1, got {height}x{width}")
    batch = intrinsics.shape[0] if intrinsics.dim() == 3 else 1
    k = check_intrinsics(intrinsics, batch, intrinsics, reference_name="itself")
    return _rays(k.to(working_dtype(k.dtype)), height, width)


@exact_under_autocast
def back_project(depth: Tensor, intrinsics: Tensor) -> Tensor:
    r"""Back-project a depth map to camera-frame points :math:`\phi = D\,K^{-1}[u, v, 1]^T`.

    Args:
        depth: z-depth ``(B, 1, H, W)``, finite and positive.
        intrinsics: ``(3, 3)`` or ``(B, 3, 3)``.

    Returns:
        Points ``(B, 3, H, W)`` in the dtype of ``depth``; channel order ``(x, y, z)``,
        and ``z`` equals ``depth``.

    Raises:
        ValueError: if ``depth`` is not ``(B, 1, H, W)``, not finite and positive, or
            ``intrinsics`` are mis-shaped or singular.
        TypeError: if an input is not a floating tensor.

    Example:
        >>> K = torch.tensor([[10.0, 0.0, 1.0], [0.0, 10.0, 1.0], [0.0, 0.0, 1.0]])
        >>> depth = torch.full((1, 1, 3, 3), 2.0)
        >>> back_project(depth, K)[0, :, 0, 0]
        tensor([-0.2000, -0.2000,  2.0000])
    """
    depth = check_depth(depth)
    k = check_intrinsics(intrinsics, depth.shape[0], depth)
    dtype = working_dtype(depth.dtype)
    rays = _rays(k.to(dtype), depth.shape[-2], depth.shape[-1])
    return (depth.to(dtype) * rays).to(depth.dtype)


@exact_under_autocast
def project(points: Tensor, intrinsics: Tensor, *, eps: float = 1e-6) -> Tensor:
    r"""Project camera-frame points to pixel coordinates ``(u, v)``.

    :math:`u = f_x X / Z + c_x`, :math:`v = f_y Y / Z + c_y`. Points with
    ``Z <= eps`` (behind or on the camera plane) are divided by ``eps`` instead,
    so the result stays finite; callers that need to know mark them invalid from
    ``Z`` themselves (as :func:`depthnormal.geometry.inverse_warp` does).

    Args:
        points: ``(B, 3, *)`` points, channel order ``(x, y, z)``, any trailing shape.
        intrinsics: ``(3, 3)`` or ``(B, 3, 3)``.
        eps: smallest depth divided by.

    Returns:
        Pixel coordinates ``(B, 2, *)``, channel order ``(u, v)``.

    Example:
        >>> K = torch.tensor([[10.0, 0.0, 1.0], [0.0, 10.0, 1.0], [0.0, 0.0, 1.0]])
        >>> project(torch.tensor([[[-0.2], [-0.2], [2.0]]]), K)
        tensor([[[0.],
                 [0.]]])
    """
    points = check_tensor(points, "points")
    check_floating(points, "points")
    if points.dim() < 2 or points.shape[1] != 3:
        raise ValueError(f"points must have shape (B, 3, ...), got {tuple(points.shape)}")
    k = check_intrinsics(intrinsics, points.shape[0], points, reference_name="points")
    dtype = working_dtype(points.dtype)
    k = k.to(dtype)
    p = points.to(dtype)
    trailing = p.shape[2:]
    p = p.reshape(p.shape[0], 3, -1)
    z = p[:, 2:3]
    u, v = _pinhole(p, k, torch.where(z > eps, z, torch.full_like(z, eps)))
    return torch.cat([u, v], dim=1).reshape(p.shape[0], 2, *trailing).to(points.dtype)


def scale_intrinsics(intrinsics: Tensor, factor: float | tuple[float, float]) -> Tensor:
    r"""Intrinsics of an image downsampled by ``factor`` (the one multi-scale rule).

    Resampling with ``align_corners=False`` (``F.interpolate``'s default for
    ``bilinear``/``area``) maps the pixel center ``u`` of the input to
    ``(u + 0.5) / s - 0.5`` of the output, so

    .. math:: f' = f / s, \qquad c' = (c + 0.5) / s - 0.5 .

    ``s > 1`` downsamples, ``s < 1`` upsamples. For a resize from ``(H, W)`` to
    ``(H', W')`` use ``factor=(H / H', W / W')``. The one other rescaling in the
    library is the training zoom (:func:`depthnormal.sfm.augment.zoom_snippets`), a
    crop of a per-snippet zoom that samples with ``align_corners=True`` instead.

    Args:
        intrinsics: ``(3, 3)`` or ``(B, 3, 3)``.
        factor: ``s`` for both axes, or ``(s_y, s_x)`` in torch's ``(H, W)`` order.

    Returns:
        Rescaled intrinsics of the same shape and dtype.

    Example:
        >>> K = torch.tensor([[100.0, 0.0, 63.5], [0.0, 100.0, 31.5], [0.0, 0.0, 1.0]])
        >>> scale_intrinsics(K, 2.0)
        tensor([[50.0000,  0.0000, 31.5000],
                [ 0.0000, 50.0000, 15.5000],
                [ 0.0000,  0.0000,  1.0000]])
    """
    intrinsics = check_tensor(intrinsics, "intrinsics")
    check_floating(intrinsics, "intrinsics")
    if intrinsics.shape[-2:] != (3, 3) or intrinsics.dim() not in (2, 3):
        raise ValueError(f"intrinsics must have shape (3, 3) or (B, 3, 3), got {tuple(intrinsics.shape)}")
    s_y, s_x = (factor, factor) if isinstance(factor, (int, float)) else factor
    for name, s in (("factor_y", s_y), ("factor_x", s_x)):
        if not (isinstance(s, (int, float)) and s > 0 and s < float("inf")):
            raise ValueError(f"factor must be positive and finite, got {name}={s!r}")
    if checks_enabled() and not bool(torch.isfinite(intrinsics).all()):
        raise ValueError("intrinsics must be finite, got NaN or inf entries")
    out = intrinsics.clone()
    out[..., 0, 0] = intrinsics[..., 0, 0] / s_x
    out[..., 1, 1] = intrinsics[..., 1, 1] / s_y
    out[..., 0, 2] = (intrinsics[..., 0, 2] + 0.5) / s_x - 0.5
    out[..., 1, 2] = (intrinsics[..., 1, 2] + 0.5) / s_y - 0.5
    return out
