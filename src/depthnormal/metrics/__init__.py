"""Evaluation metrics: KITTI-protocol depth metrics, depth order and relief, surface-normal angular errors."""

from depthnormal.metrics.depth import DEPTH_METRICS, crop_mask, depth_metrics
from depthnormal.metrics.normal import (
    NORMAL_METRICS,
    angular_errors,
    normal_metrics,
    normal_metrics_from_errors,
)
from depthnormal.metrics.order import depth_order
from depthnormal.metrics.relief import depth_relief

__all__ = [
    "DEPTH_METRICS",
    "NORMAL_METRICS",
    "angular_errors",
    "crop_mask",
    "depth_metrics",
    "depth_order",
    "depth_relief",
    "normal_metrics",
    "normal_metrics_from_errors",
]
