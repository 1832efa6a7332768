r"""Depth metrics of the KITTI protocol (Eigen et al., 2014; Tables 1-2 of the paper).

For each image, over the valid ground-truth pixels :math:`i` (``min_depth < gt <
max_depth``, inside the crop, and inside ``valid`` if given), with prediction
:math:`p` and ground truth :math:`g`:

* Abs Rel :math:`\mathrm{mean}(|g - p| / g)`, Sq Rel :math:`\mathrm{mean}((g - p)^2 / g)`,
* RMSE :math:`\sqrt{\mathrm{mean}((g - p)^2)}`, RMSE log
  :math:`\sqrt{\mathrm{mean}((\log g - \log p)^2)}`,
* :math:`\delta < 1.25^k`: the fraction with :math:`\max(g / p, p / g) < 1.25^k`, k = 1, 2, 3.

The metrics are computed per image and averaged over images, as the KITTI
evaluation code of SfMLearner and monodepth does. With ``median_scaling`` each
prediction is first multiplied by :math:`\mathrm{median}(g) / \mathrm{median}(p)`
over its valid pixels (monocular depth is known up to scale); predictions are then
clamped to ``[min_depth, max_depth]`` (the 80 m cap). The median of an even number of
pixels is the mean of the two middle values, as ``np.median`` in those evaluations
(``torch.median`` would take the lower one and change the scale).

Crops (fractions of the image height and width, rows then columns):

* ``"garg"`` (Garg et al., 2016): rows 0.40810811-0.99189189, columns 0.03594771-0.96405229.
* ``"eigen"`` (Eigen et al., 2014): rows 0.3324324-0.91351351, columns 0.0359477-0.96405229.

Published Eigen-*split* tables (SfMLearner, monodepth2, the paper's Table 1) use the
Garg crop; monodepth2 calls that evaluation its ``"eigen"`` split, but its crop is
``"garg"`` here. ``"eigen"`` is Eigen et al.'s own, larger crop.
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import Tensor

from depthnormal._checks import check_choice, check_like, check_map, check_mask, checks_enabled
from depthnormal.metrics._median import even_median

__all__ = ["DEPTH_METRICS", "crop_mask", "depth_metrics"]

#: Metric names in the order of the paper's tables (lower is better for the first four).
DEPTH_METRICS = ("abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3")

Crop = Literal["garg", "eigen"]
_CROPS = {
    "garg": (0.40810811, 0.99189189, 0.03594771, 0.96405229),
    "eigen": (0.3324324, 0.91351351, 0.0359477, 0.96405229),
}


def crop_mask(height: int, width: int, crop: Crop, device: torch.device | None = None) -> Tensor:
    """Bool ``(1, 1, H, W)`` mask of the Garg or Eigen evaluation crop.

    Row and column bounds are ``int(fraction * size)``, as in the reference code.

    Example:
        >>> crop_mask(375, 1242, "garg").sum().item() == (371 - 153) * (1197 - 44)
        True
    """
    check_choice(crop, "crop", tuple(_CROPS))
    top, bottom, left, right = _CROPS[crop]
    mask = torch.zeros(1, 1, height, width, dtype=torch.bool, device=device)
    mask[..., int(top * height) : int(bottom * height), int(left * width) : int(right * width)] = True
    return mask


def depth_metrics(
    prediction: Tensor,
    ground_truth: Tensor,
    *,
    valid: Tensor | None = None,
    median_scaling: bool = True,
    min_depth: float = 1e-3,
    max_depth: float = 80.0,
    crop: Crop | None = None,
    per_image: bool = False,
) -> dict[str, Tensor]:
    """Depth metrics averaged per image (KITTI protocol).

    Args:
        prediction: predicted depth ``(B, 1, H, W)``, finite, positive at every evaluated
            pixel, at the ground truth's resolution (resize before calling, as the
            protocol does).
        ground_truth: ``(B, 1, H, W)``, finite; pixels outside ``(min_depth, max_depth)``
            (e.g. 0 for no Velodyne return) are ignored.
        valid: optional bool ``(B, 1, H, W)`` of further pixels to use.
        median_scaling: rescale each prediction by the ratio of medians.
        min_depth: ground truth at or below is ignored; predictions are clamped to it.
        max_depth: ground truth at or above is ignored; predictions are clamped to it.
        crop: ``"garg"``, ``"eigen"`` or None.
        per_image: return ``(B,)`` tensors instead of their means.

    Returns:
        Dict with the keys of :data:`DEPTH_METRICS` (0-dim tensors, or ``(B,)``), and
        ``"scale"``: the median-scaling factor of each image (``(B,)``; ones when
        off). An image without valid pixels, non-finite inputs and a non-positive
        prediction at an evaluated pixel raise ``ValueError``: no pixel is dropped silently.

    Example:
        >>> gt = torch.rand(2, 1, 8, 8) * 10 + 1
        >>> m = depth_metrics(3.0 * gt, gt)   # right up to scale
        >>> float(m["abs_rel"]) < 1e-6, float(m["a1"])
        (True, 1.0)
    """
    mask = evaluated_pixels(prediction, ground_truth, valid, min_depth, max_depth, crop)
    b = prediction.shape[0]
    if checks_enabled():
        non_positive = int(((prediction <= 0) & mask).sum())
        if non_positive:
            raise ValueError(
                f"prediction must be positive at every evaluated pixel, got {non_positive} "
                "non-positive values"
            )
    rows: dict[str, list[Tensor]] = {name: [] for name in (*DEPTH_METRICS, "scale")}
    for i in range(b):
        m = mask[i]
        g = ground_truth[i][m].double()
        p = prediction[i][m].double()
        if g.numel() == 0:
            raise ValueError(f"ground_truth of image {i} has no valid pixel")
        scale = even_median(g) / even_median(p) if median_scaling else g.new_ones(())
        p = (p * scale).clamp(min_depth, max_depth)
        ratio = torch.maximum(g / p, p / g)
        rows["abs_rel"].append(((g - p).abs() / g).mean())
        rows["sq_rel"].append(((g - p) ** 2 / g).mean())
        rows["rmse"].append(((g - p) ** 2).mean().sqrt())
        rows["rmse_log"].append(((g.log() - p.log()) ** 2).mean().sqrt())
        for k, name in enumerate(("a1", "a2", "a3"), start=1):
            rows[name].append((ratio < 1.25**k).double().mean())
        rows["scale"].append(scale)
    out = {name: torch.stack(values) for name, values in rows.items()}
    if not per_image:
        out = {name: (v.mean() if name != "scale" else v) for name, v in out.items()}
    return out


def evaluated_pixels(
    prediction: Tensor,
    ground_truth: Tensor,
    valid: Tensor | None,
    min_depth: float,
    max_depth: float,
    crop: Crop | None,
) -> Tensor:
    """Check the inputs of a depth metric; bool ``(B, 1, H, W)`` of the pixels it evaluates.

    Those with ``min_depth < ground_truth < max_depth``, inside ``valid`` and the crop.
    """
    check_map(prediction, "prediction", channels=1)
    check_like(ground_truth, "ground_truth", prediction, "prediction", channels=1)
    valid = check_mask(valid, "valid", prediction, "prediction")
    if not 0 <= min_depth < max_depth:
        raise ValueError(f"need 0 <= min_depth < max_depth, got {min_depth} and {max_depth}")
    _, _, h, w = prediction.shape
    mask = (ground_truth > min_depth) & (ground_truth < max_depth)
    if valid is not None:
        mask = mask & valid.bool()
    if crop is not None:
        mask = mask & crop_mask(h, w, crop, prediction.device)
    return mask


def evaluated_values(prediction: Tensor, ground_truth: Tensor, mask: Tensor) -> list[tuple[Tensor, Tensor]]:
    """Per image, the 1-D predicted and true values where ``mask`` (of :func:`evaluated_pixels`) is set.

    Raises:
        ValueError: for an image without evaluated pixels.
    """
    values = []
    for i in range(prediction.shape[0]):
        m = mask[i]
        if not bool(m.any()):
            raise ValueError(f"ground_truth of image {i} has no valid pixel")
        values.append((prediction[i][m], ground_truth[i][m]))
    return values
