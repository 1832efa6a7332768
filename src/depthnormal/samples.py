"""Real sample data with ground-truth depth, for examples, docs and tests.

The Middlebury 2014 "motorcycle" stereo pair ships with scikit-image (an optional
dependency: ``pip install depthnormal[examples]``), so it needs no download.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal.geometry.camera import scale_intrinsics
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

    Example:
        >>> depth = torch.ones(1, 1, 4, 5)
        >>> sample = RealDepthSample(torch.zeros(1, 3, 4, 5), depth, depth > 0, torch.eye(3))
        >>> image, depth, valid, K = sample
        >>> tuple(depth.shape), K.shape
        ((1, 1, 4, 5), torch.Size([3, 3]))
    """

    image: Tensor
    depth: Tensor
    valid: Tensor
    intrinsics: Tensor


def middlebury_motorcycle(step: int = 1, dtype: torch.dtype = torch.float64) -> RealDepthSample:
    """The Middlebury 2014 motorcycle scene: left image and metric depth.

    Depth is :math:`f B / (d + d_{offs})` from the ground-truth disparity ``d``;
    pixels with infinite disparity (no measurement) are marked invalid and filled
    with :func:`fill_invalid_depth`. ``step > 1`` downsamples by area averaging over
    ``step x step`` blocks (the image and the disparity; a block is valid where all of
    its pixels were measured) and rescales the
    intrinsics by :func:`~depthnormal.geometry.scale_intrinsics`, whose rule is that
    of this resampling.

    Args:
        step: downsampling factor (1 keeps the 500 x 741 original).
        dtype: floating dtype of the returned tensors.

    Returns:
        A :class:`RealDepthSample`.

    Raises:
        ImportError: if scikit-image is not installed.

    Example:
        >>> sample = middlebury_motorcycle(step=4)  # doctest: +SKIP
        >>> sample.depth.shape  # doctest: +SKIP
        torch.Size([1, 1, 125, 185])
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
    measured = torch.from_numpy(np.isfinite(disparity))[None, None].to(torch.float64)
    disparity_t = torch.from_numpy(np.nan_to_num(disparity, posinf=0.0))[None, None].to(torch.float64)
    image = torch.from_numpy(np.ascontiguousarray(left)).permute(2, 0, 1)[None].to(torch.float64) / 255.0
    if step > 1:
        image = F.avg_pool2d(image, step)
        disparity_t = F.avg_pool2d(disparity_t, step)
        measured = F.avg_pool2d(measured, step)
    valid = measured == 1
    depth = torch.where(valid, _FOCAL * _BASELINE_M / (disparity_t + _DOFFS), 1.0).to(dtype)
    intrinsics = torch.tensor([[_FOCAL, 0.0, _CX], [0.0, _FOCAL, _CY], [0.0, 0.0, 1.0]], dtype=dtype)
    return RealDepthSample(
        image=image.to(dtype),
        depth=fill_invalid_depth(depth, valid),
        valid=valid,
        intrinsics=scale_intrinsics(intrinsics, step) if step > 1 else intrinsics,
    )
