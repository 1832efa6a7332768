"""Results of the geometry ops on depth with holes: the values and where they are defined.

Every geometry op takes an optional bool ``valid`` mask ``(B, 1, H, W)``. Without it,
every depth must be finite and positive. With it, the pixels outside ``valid`` may
hold anything (0, negative, NaN, inf): they are never read, and they and the
neighborhoods they would complete drop out, like the outside of the image. The ops
then return one of these named tuples, whose values are zero where not ``valid``.
"""

from __future__ import annotations

from typing import NamedTuple

from torch import Tensor

__all__ = ["MaskedDepth", "MaskedNormals"]


class MaskedNormals(NamedTuple):
    """Normals of depth with holes, and where they are defined.

    Returned by :func:`~depthnormal.geometry.depth_to_normal` and
    :func:`~depthnormal.geometry.plane_fit_normal` when given ``valid``.

    Attributes:
        normals: unit normals ``(B, 3, H, W)``; the zero vector where not ``valid``
            (what :func:`~depthnormal.metrics.angular_errors` reads as no normal).
        valid: bool ``(B, 1, H, W)``.

    Example:
        >>> import torch
        >>> result = MaskedNormals(torch.zeros(1, 3, 2, 2), torch.zeros(1, 1, 2, 2, dtype=torch.bool))
        >>> normals, valid = result
        >>> result.valid.shape
        torch.Size([1, 1, 2, 2])
    """

    normals: Tensor
    valid: Tensor


class MaskedDepth(NamedTuple):
    """Depth with holes, and where it is defined.

    Returned by :func:`~depthnormal.geometry.normal_to_depth` when given ``valid``.

    Attributes:
        depth: ``(B, 1, H, W)``; 0 where not ``valid`` (the holes of sensor depth).
        valid: bool ``(B, 1, H, W)``.

    Example:
        >>> import torch
        >>> depth, valid = MaskedDepth(torch.ones(1, 1, 2, 2), torch.ones(1, 1, 2, 2, dtype=torch.bool))
        >>> bool(valid.all())
        True
    """

    depth: Tensor
    valid: Tensor
