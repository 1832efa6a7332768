"""Losses of the paper and its multi-scale objective.

Photometric (Eq. 2) with its exposure gains, explainability and smoothness (Eq. 3), gradient matching
(Eq. 8), and the objective (Eq. 7, Eq. 9).
"""

from depthnormal.losses.explainability import ExplainabilityLoss, explainability_loss
from depthnormal.losses.exposure import DEFAULT_MAX_GAIN, exposure_gain
from depthnormal.losses.gradient import GradientMatchingLoss, gradient_matching_loss
from depthnormal.losses.objective import TERMS, DepthNormalLoss, ObjectiveConfig
from depthnormal.losses.photometric import PhotometricLoss, photometric_error, photometric_loss
from depthnormal.losses.smoothness import DEFAULT_SMOOTHNESS_ALPHA, SmoothnessLoss, smoothness_loss

__all__ = [
    "DEFAULT_MAX_GAIN",
    "DEFAULT_SMOOTHNESS_ALPHA",
    "TERMS",
    "DepthNormalLoss",
    "ExplainabilityLoss",
    "GradientMatchingLoss",
    "ObjectiveConfig",
    "PhotometricLoss",
    "SmoothnessLoss",
    "explainability_loss",
    "exposure_gain",
    "gradient_matching_loss",
    "photometric_error",
    "photometric_loss",
    "smoothness_loss",
]
