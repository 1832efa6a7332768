"""Paired bootstrap intervals over seeds."""

import numpy as np
import pytest

from depthnormal.sfm.paired import paired_difference


def test_identical_differences_give_a_point_interval():
    d = paired_difference([0.3, 0.4, 0.5], [0.2, 0.3, 0.4])
    assert d.mean == pytest.approx(0.1)
    assert d.low == pytest.approx(0.1)
    assert d.high == pytest.approx(0.1)
    assert d.differences == pytest.approx((0.1, 0.1, 0.1))


def test_the_interval_is_the_percentiles_of_the_resampled_means():
    differences = np.array([-0.02, 0.01, 0.03, -0.01, 0.04])
    d = paired_difference(differences, np.zeros(5), resamples=4000, seed=3)
    rng = np.random.default_rng(3)
    means = differences[rng.integers(0, 5, size=(4000, 5))].mean(axis=1)
    assert (d.low, d.high) == pytest.approx(tuple(np.quantile(means, [0.025, 0.975])))
    assert d.low < d.mean < d.high
    assert not d.excludes_zero()


def test_the_interval_covers_the_true_mean_about_as_often_as_claimed():
    # Normal differences, 20 seeds: a percentile bootstrap covers about 93-95 % of the time.
    rng = np.random.default_rng(0)
    covered = 0
    trials = 300
    for trial in range(trials):
        values = rng.normal(0.5, 1.0, size=20)
        d = paired_difference(values, np.zeros(20), resamples=2000, seed=trial)
        covered += d.low <= 0.5 <= d.high
    assert 0.88 <= covered / trials <= 0.99


def test_a_shift_by_a_constant_shifts_the_interval():
    base = [0.25, 0.22, 0.30, 0.27, 0.24]
    variant = [0.23, 0.21, 0.26, 0.27, 0.20]
    d = paired_difference(variant, base, seed=1)
    shifted = paired_difference([v + 1 for v in variant], base, seed=1)
    assert shifted.mean == pytest.approx(d.mean + 1)
    assert (shifted.low, shifted.high) == pytest.approx((d.low + 1, d.high + 1))


@pytest.mark.parametrize(
    ("variant", "baseline", "kwargs", "message"),
    [
        ([0.1, 0.2], [0.1], {}, "one value per seed"),
        ([], [], {}, "one value per seed"),
        ([0.1, float("nan")], [0.1, 0.2], {}, "finite"),
        ([0.1], [0.1], {"confidence": 1.0}, "confidence"),
        ([0.1], [0.1], {"resamples": 0}, "resamples"),
    ],
)
def test_bad_input(variant, baseline, kwargs, message):
    with pytest.raises(ValueError, match=message):
        paired_difference(variant, baseline, **kwargs)
