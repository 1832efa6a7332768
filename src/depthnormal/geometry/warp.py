r"""Inverse warping: synthesize the target view from a source view (paper Eq. 1).

For target pixel :math:`x_t` with depth :math:`D(x_t)`,

.. math:: D(x_s)\, h(x_s) = K_s\, T_{t \to s}\, D(x_t)\, K_t^{-1} h(x_t),

and the warped image is the source sampled bilinearly at :math:`x_s`. Sampling
uses ``grid_sample(align_corners=True)`` with the normalization
:math:`x_n = 2u / (W_s - 1) - 1`, so a point that lands on a pixel center reads that
pixel exactly.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from depthnormal._checks import (
    check_choice,
    check_depth_valid,
    check_intrinsics,
    check_map,
    check_number,
    check_same_device,
)
from depthnormal._dtype import exact_under_autocast, working_dtype
from depthnormal.geometry.camera import _pinhole, _rays
from depthnormal.geometry.pose import check_rigid

__all__ = ["InverseWarp", "WarpResult", "inverse_warp"]

PaddingMode = Literal["zeros", "border", "reflection"]

#: Overshoot (pixels) beyond the outermost pixel centers still counted as inside.
_BORDER_TOLERANCE = 1e-3


class WarpResult(NamedTuple):
    """The result of :func:`inverse_warp`: the warped image and where it is valid.

    Attributes:
        warped: ``(B, C, H, W)`` the source image seen from the target view, zero where
            not valid.
        valid: bool ``(B, 1, H, W)``, see :func:`inverse_warp`.

    Example:
        >>> result = WarpResult(torch.zeros(1, 3, 2, 2), torch.ones(1, 1, 2, 2, dtype=torch.bool))
        >>> warped, valid = result
        >>> result.valid.shape
        torch.Size([1, 1, 2, 2])
    """

    warped: Tensor
    valid: Tensor


def _check_options(padding_mode: str, eps: float) -> float:
    """The option checks shared by :func:`inverse_warp` and :class:`InverseWarp`."""
    check_choice(padding_mode, "padding_mode", ("zeros", "border", "reflection"))
    return check_number(eps, "eps", low=0.0)


@exact_under_autocast
def inverse_warp(
    source: Tensor,
    depth: Tensor,
    pose: Tensor,
    intrinsics: Tensor,
    *,
    valid: Tensor | None = None,
    source_intrinsics: Tensor | None = None,
    padding_mode: PaddingMode = "zeros",
    eps: float = 1e-3,
) -> WarpResult:
    r"""Warp ``source`` into the target view using the target depth and the pose.

    Conventions:
        ``pose`` is ``T_target_to_source`` (maps target-camera points into the
        source camera). Pixel centers at integers, ``align_corners=True``
        sampling. Holes: without ``valid`` every target depth must be finite and
        positive; with it, pixels outside ``valid`` may hold anything, are never
        read and are invalid in the result (the rule of every geometry op).

    Args:
        source: source image ``(B, C, H_s, W_s)``.
        depth: target depth ``(B, 1, H, W)``, finite and positive (where ``valid``).
        pose: ``T_target_to_source`` ``(B, 4, 4)``, or ``(4, 4)`` / ``(1, 4, 4)`` for the
            whole batch; rigid.
        intrinsics: target camera ``(3, 3)`` or ``(B, 3, 3)``.
        valid: optional bool ``(B, 1, H, W)``: the measured target pixels of depth
            with holes.
        source_intrinsics: source camera, default ``intrinsics``.
        padding_mode: ``grid_sample`` padding for samples outside the source; only
            matters for invalid pixels' values, which are zeroed anyway.
        eps: smallest depth in the source camera that counts as in front of it.

    Returns:
        A :class:`WarpResult` ``(warped, valid)``: ``warped`` ``(B, C, H, W)`` in the dtype of ``source``,
        zero where invalid; ``valid`` bool ``(B, 1, H, W)``, false exactly where the
        target pixel is a hole, the point is not in front of the source camera
        (:math:`z_s \le \epsilon`), or it projects outside the source image
        (:math:`u \notin [0, W_s - 1]` or :math:`v \notin [0, H_s - 1]`, with
        :math:`10^{-3}` pixel of tolerance so that rounding never drops a point that
        lands on a border pixel center; such points sample the border).

    Raises:
        ValueError: on mis-shaped, non-finite or non-rigid inputs, mismatched batch
            sizes or devices.
        TypeError: on non-floating inputs.

    Example:
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 50.0, 5.5], [0.0, 0.0, 1.0]])
        >>> image = torch.rand(1, 3, 12, 16)
        >>> warped, valid = inverse_warp(image, torch.ones(1, 1, 12, 16), torch.eye(4)[None], K)
        >>> torch.allclose(warped, image, atol=1e-6), bool(valid.all())
        (True, True)
    """
    source = check_map(source, "source")
    depth, measured = check_depth_valid(depth, valid)
    batch, _, height, width = depth.shape
    check_same_device(source, "source", depth, "depth")
    if source.shape[0] != batch:
        raise ValueError(f"source must have batch size {batch} to match depth, got {tuple(source.shape)}")
    eps = _check_options(padding_mode, eps)
    pose = check_rigid(pose, "pose")
    check_same_device(pose, "pose", depth, "depth")
    if pose.dim() == 2:
        pose = pose.unsqueeze(0)
    if pose.dim() != 3 or pose.shape[0] not in (1, batch):
        raise ValueError(
            f"pose must have shape (4, 4) or (B, 4, 4) with B = 1 or {batch} to match depth, "
            f"got {tuple(pose.shape)}"
        )
    pose = pose.expand(batch, 4, 4)
    k_t = check_intrinsics(intrinsics, batch, depth)
    k_s = (
        k_t
        if source_intrinsics is None
        else check_intrinsics(source_intrinsics, batch, depth, "source_intrinsics")
    )
    h_s, w_s = source.shape[-2:]
    if h_s < 2 or w_s < 2:
        raise ValueError(f"source must be at least 2x2 pixels, got {h_s}x{w_s}")

    dtype = working_dtype(depth.dtype)
    d = depth.to(dtype)
    if measured is not None:
        # Holes are never read: a finite stand-in, marked invalid below.
        d = torch.where(measured, d, torch.ones_like(d))
    T = pose.to(dtype)
    points = d * _rays(k_t.to(dtype), height, width)  # (B, 3, H, W)
    moved = torch.einsum("bij,bjhw->bihw", T[:, :3, :3], points) + T[:, :3, 3].view(batch, 3, 1, 1)
    z = moved[:, 2:3]
    in_front = z > eps
    z_safe = torch.where(in_front, z, torch.ones_like(z))
    u, v = _pinhole(moved, k_s.to(dtype), z_safe)
    # Points that land on the border pixel centers must not be lost to rounding: accept
    # _BORDER_TOLERANCE pixels of overshoot and sample those at the border itself.
    tol = _BORDER_TOLERANCE
    inside = (u >= -tol) & (u <= w_s - 1 + tol) & (v >= -tol) & (v <= h_s - 1 + tol)
    # d > 0 holds for checked inputs; kept so that unchecked ones stay invalid, never NaN.
    valid = (d > 0) & in_front & inside
    if measured is not None:
        valid = valid & measured
    # Invalid samples: finite and far outside [-1, 1]; they are zeroed below.
    u = torch.where(valid, u.clamp(0, w_s - 1), torch.full_like(u, -2.0 * w_s))
    v = torch.where(valid, v.clamp(0, h_s - 1), torch.full_like(v, -2.0 * h_s))
    grid = torch.cat([2.0 * u / (w_s - 1) - 1.0, 2.0 * v / (h_s - 1) - 1.0], dim=1).permute(0, 2, 3, 1)
    sampled = F.grid_sample(
        source.to(dtype), grid, mode="bilinear", padding_mode=padding_mode, align_corners=True
    )
    warped = sampled * valid.to(dtype)
    return WarpResult(warped.to(source.dtype), valid)


class InverseWarp(nn.Module):
    """Module form of :func:`inverse_warp`.

    Args:
        padding_mode: ``"zeros"``, ``"border"`` or ``"reflection"``.
        eps: smallest source-camera depth counted as in front.

    Example:
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 50.0, 5.5], [0.0, 0.0, 1.0]])
        >>> warped, valid = InverseWarp()(torch.rand(2, 3, 12, 16), torch.ones(2, 1, 12, 16),
        ...                               torch.eye(4).expand(2, 4, 4), K)
        >>> warped.shape, valid.shape
        (torch.Size([2, 3, 12, 16]), torch.Size([2, 1, 12, 16]))
    """

    def __init__(self, padding_mode: PaddingMode = "zeros", eps: float = 1e-3) -> None:
        super().__init__()
        self.eps = _check_options(padding_mode, eps)
        self.padding_mode = padding_mode

    def forward(
        self,
        source: Tensor,
        depth: Tensor,
        pose: Tensor,
        intrinsics: Tensor,
        source_intrinsics: Tensor | None = None,
        valid: Tensor | None = None,
    ) -> WarpResult:
        """``(warped, valid)``; see :func:`inverse_warp`."""
        return inverse_warp(
            source,
            depth,
            pose,
            intrinsics,
            valid=valid,
            source_intrinsics=source_intrinsics,
            padding_mode=self.padding_mode,
            eps=self.eps,
        )

    def extra_repr(self) -> str:
        """The options, for ``repr``."""
        return f"padding_mode={self.padding_mode!r}, eps={self.eps}"
