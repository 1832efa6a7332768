r"""Surface-normal metrics (Eigen & Fergus, 2015; Table 3 of the paper).

Over all valid pixels pooled (the NYUv2 protocol): mean and median angular error
in degrees between predicted and ground-truth normals, and the fractions of
pixels with an error below 11.25, 22.5 and 30 degrees. Angles are computed as
:math:`\mathrm{atan2}(\lVert a \times b \rVert, a \cdot b)`, accurate for small and
large angles alike; inputs need not be unit length.
"""

from __future__ import annotations

import torch
from torch import Tensor

from depthnormal._checks import check_like, check_map, check_mask, checks_enabled
from depthnormal.metrics._median import even_median

__all__ = ["NORMAL_METRICS", "angular_errors", "normal_metrics", "normal_metrics_from_errors"]

#: Metric names in the order of the paper's Table 3.
NORMAL_METRICS = ("mean", "median", "within_11.25", "within_22.5", "within_30")


def angular_errors(prediction: Tensor, ground_truth: Tensor, valid: Tensor | None = None) -> Tensor:
    """Angles in degrees between normal maps at the valid pixels, as a flat tensor.

    Args:
        prediction: ``(B, 3, H, W)`` normals.
        ground_truth: ``(B, 3, H, W)`` normals.
        valid: optional bool ``(B, 1, H, W)``; pixels with a zero-length ground-truth
            normal (no ground truth) are left out too. A zero-length *predicted* normal
            at such a pixel raises ``ValueError`` rather than being dropped.

    Returns:
        ``(N,)`` angles in degrees (float64), for pooling over a data set.

    Example:
        >>> a = torch.tensor([0.0, 0.0, -1.0]).view(1, 3, 1, 1)
        >>> b = torch.tensor([0.0, 1.0, -1.0]).view(1, 3, 1, 1)
        >>> angular_errors(a, b)
        tensor([45.], dtype=torch.float64)
    """
    check_map(prediction, "prediction", channels=3)
    check_like(ground_truth, "ground_truth", prediction, "prediction", channels=3)
    valid = check_mask(valid, "valid", prediction[:, :1], "prediction")
    a, b = prediction.double(), ground_truth.double()
    cross = torch.linalg.cross(a, b, dim=1).norm(dim=1, keepdim=True)
    dot = (a * b).sum(dim=1, keepdim=True)
    usable = b.norm(dim=1, keepdim=True) > 0
    if valid is not None:
        usable = usable & valid.bool()
    if checks_enabled():
        missing = int(((a.norm(dim=1, keepdim=True) == 0) & usable).sum())
        if missing:
            raise ValueError(f"prediction has {missing} zero-length normals where the ground truth has one")
    return torch.rad2deg(torch.atan2(cross, dot))[usable]


def normal_metrics_from_errors(errors: Tensor) -> dict[str, Tensor]:
    """Table 3 metrics from pooled angular errors (degrees).

    Example:
        >>> m = normal_metrics_from_errors(torch.tensor([5.0, 15.0, 25.0, 40.0]))
        >>> [round(float(m[k]), 2) for k in NORMAL_METRICS]
        [21.25, 20.0, 0.25, 0.5, 0.75]
    """
    if errors.dim() != 1 or errors.numel() == 0:
        raise ValueError(f"errors must be a non-empty 1-D tensor, got shape {tuple(errors.shape)}")
    e = errors.double()
    return {
        "mean": e.mean(),
        "median": even_median(e),
        "within_11.25": (e < 11.25).double().mean(),
        "within_22.5": (e < 22.5).double().mean(),
        "within_30": (e < 30.0).double().mean(),
    }


def normal_metrics(
    prediction: Tensor, ground_truth: Tensor, valid: Tensor | None = None
) -> dict[str, Tensor]:
    """Angular-error metrics over the valid pixels of a batch, pooled.

    Args:
        prediction: ``(B, 3, H, W)`` normals.
        ground_truth: ``(B, 3, H, W)`` normals.
        valid: optional bool ``(B, 1, H, W)``.

    Returns:
        Dict with the keys of :data:`NORMAL_METRICS` (0-dim float64 tensors; angles in
        degrees, fractions in [0, 1]).

    Example:
        >>> n = torch.nn.functional.normalize(torch.randn(2, 3, 4, 4), dim=1)
        >>> float(normal_metrics(n, n)["mean"]) < 1e-5
        True
    """
    return normal_metrics_from_errors(angular_errors(prediction, ground_truth, valid))
