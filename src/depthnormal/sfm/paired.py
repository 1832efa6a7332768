"""Paired comparisons over seeds: the mean difference and its bootstrap confidence interval.

Two variants trained from the same seed share their data, initial weights and batch
order (and, for variants that differ in stage 2 only, stage 1 exactly), so what
measures the effect of a variant is the per-seed difference to the baseline, not
the difference of the two means. :func:`paired_difference` reports the mean of
the per-seed differences and a percentile bootstrap interval for it (Efron and
Tibshirani, *An Introduction to the Bootstrap*, 1993, ch. 13): the seeds are
resampled with replacement, the mean difference recomputed for each resample, and
the interval is the central ``confidence`` share of those means. With few seeds
the interval is too narrow rather than too wide (the bootstrap cannot see spread
the seeds did not show); it is an honest summary of the seeds run, not a
guarantee.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["PairedDifference", "paired_difference"]


@dataclass(frozen=True)
class PairedDifference:
    """Mean per-seed difference ``variant - baseline`` and its bootstrap interval.

    Attributes:
        mean: the mean of the per-seed differences.
        low: the lower end of the interval.
        high: the upper end of the interval.
        differences: the per-seed differences, in the order given.
    """

    mean: float
    low: float
    high: float
    differences: tuple[float, ...]

    def excludes_zero(self) -> bool:
        """Whether the interval lies entirely on one side of 0."""
        return self.low > 0 or self.high < 0


def paired_difference(
    variant: Sequence[float],
    baseline: Sequence[float],
    *,
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int = 0,
) -> PairedDifference:
    """The mean per-seed difference ``variant - baseline`` with a percentile bootstrap interval.

    Args:
        variant: one value per seed (e.g. test Abs Rel).
        baseline: the baseline's value for the same seeds, in the same order.
        confidence: the interval's coverage, in ``(0, 1)``.
        resamples: bootstrap resamples.
        seed: seed of the resampling (the interval is reproducible).

    Returns:
        A :class:`PairedDifference`.

    Raises:
        ValueError: on sequences of different or zero length, non-finite values, or bad options.

    Example:
        >>> d = paired_difference([0.20, 0.22, 0.25], [0.24, 0.25, 0.27])
        >>> round(d.mean, 4), d.low <= d.mean <= d.high, d.excludes_zero()
        (-0.03, True, True)
    """
    a = np.asarray(variant, dtype=np.float64)
    b = np.asarray(baseline, dtype=np.float64)
    if a.ndim != 1 or a.shape != b.shape or a.size == 0:
        raise ValueError(
            f"variant and baseline must be one value per seed, the same seeds, got {a.shape} and {b.shape}"
        )
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("variant and baseline must be finite")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    if resamples < 1:
        raise ValueError(f"resamples must be >= 1, got {resamples}")
    differences = a - b
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, differences.size, size=(resamples, differences.size))
    means = differences[picks].mean(axis=1)
    tail = (1 - confidence) / 2
    low, high = np.quantile(means, [tail, 1 - tail])
    return PairedDifference(
        float(differences.mean()), float(low), float(high), tuple(float(x) for x in differences)
    )
