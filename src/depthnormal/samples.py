"""Real sample data with ground-truth depth, for examples, docs and tests.

The Middlebury 2014 "motorcycle" stereo pair ships with scikit-image (an optional
dependency: ``pip install depthnormal[examples]``), so it needs no download.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor

from depthnormal.inpaint import fill_invalid_depth

__all__ = ["RealDepthSample", "middlebury_motorcycle"]

# Calibration of the scikit-image copy of Middlebury 2014 "Motorcycle" (its calib.txt):
# focal length and principal point of the left camera in pixels, the disparity offset
# between the two principal points, and the baseline.
_FOCAL = 994.978
_CX, _CY = 311.193, 254.877
_DOFFS = 31.086
_BASELINE_M = 0.193001


class RealDepthSample(NamedTuple):
    """An image with metric ground-truth depth.

    Fields: ``image`` ``(1, 3, H, W)`` float in ``[0, 1]``; ``depth`` ``(1, 1, H, W)``
    in metres, positive everywhere (invalid pixels filled); ``valid`` ``(1, 1, H, W)``
    bool, where the depth was measured; ``intrinsics`` ``(3, 3)``.
    """

    image: Tensor
    depth: Tensor
    valid: Tensor
    intrinsics: Tensor


def middlebury_motorcycle(step: int = 1, dtype: torch.dtype = torch.float64) -> RealDepthSample:
    """The Middlebury 2014 motorcycle scene: left image and metric depth.

    Depth is :math:`f B / (d + d_{offs})` from the ground-truth disparity ``d``;
    pixels with infinite disparity (no measurement) are marked invalid and filled
    with :func:`fill_invalid_depth`. ``step`` keeps every ``step``-th row and
    column (so a pixel center ``u`` becomes ``u / step``, and so do ``f, cx, cy``).

    Args:
        step: subsampling stride (1 keeps the 500 x 741 original).
        dtype: floating dtype of the returned tensors.

    Returns:
        A :class:`RealDepthSample`.

    Raises:
        ImportError: if scikit-image is not installed.

    Example:
        >>> sample = middlebury_motorcycle(step=4)  # doctest: +SKIP
        >>> sample.depth.shape  # doctest: +SKIP
        torch.Size([1, 1, 125, 186])
    """
    try:
        import skimage.data
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError(
            "middlebury_motorcycle needs scikit-image: pip install depthnormal[examples]"
        ) from err
    if not (isinstance(step, int) and step >= 1):
        raise ValueError(f"step must be a positive int, got {step!r}")
    left, _, disparity = skimage.data.stereo_motorcycle()
    measured = np.isfinite(disparity)
    depth = _FOCAL * _BASELINE_M / (np.where(measured, disparity, 0.0) + _DOFFS)
    image = torch.from_numpy(np.ascontiguousarray(left[::step, ::step])).permute(2, 0, 1)[None]
    depth_t = torch.from_numpy(np.ascontiguousarray(depth[::step, ::step]))[None, None].to(dtype)
    valid = torch.from_numpy(np.ascontiguousarray(measured[::step, ::step]))[None, None]
    intrinsics = torch.tensor(
        [[_FOCAL / step, 0.0, _CX / step], [0.0, _FOCAL / step, _CY / step], [0.0, 0.0, 1.0]],
        dtype=dtype,
    )
    return RealDepthSample(
        image=image.to(dtype) / 255.0,
        depth=fill_invalid_depth(depth_t, valid),
        valid=valid,
        intrinsics=intrinsics,
    )
