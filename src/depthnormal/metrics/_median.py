"""The median as NumPy and the published KITTI evaluations compute it."""

from __future__ import annotations

from torch import Tensor


def even_median(values: Tensor) -> Tensor:
    """Median of a non-empty 1-D tensor; of an even count, the mean of the two middle values.

    ``torch.median`` returns the lower of the two middle values instead, which changes
    median-scaled depth metrics whenever an image has an even number of valid pixels;
    SfMLearner's and monodepth2's evaluations use ``np.median``.
    """
    ordered = values.sort().values
    n = ordered.numel()
    if n % 2:
        return ordered[n // 2]
    return (ordered[n // 2 - 1] + ordered[n // 2]) / 2
