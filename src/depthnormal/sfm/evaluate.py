"""Evaluation of a depth network: the KITTI depth protocol and normal metrics.

An evaluation set yields dicts with ``image`` ``(3, H, W)``, ground-truth
``depth`` ``(1, H, W)`` (0 where unknown), ``intrinsics`` ``(3, 3)`` of that
resolution, and optionally ``normals`` ``(3, H, W)`` and ``valid``
``(1, H, W)`` (where normals and depth count). The network sees the image at its
own input size; its depth is resized (bilinearly) to the ground truth's size,
as the protocol of Eigen et al. does, then :func:`~depthnormal.metrics.depth_metrics`
applies median scaling, the depth cap and the crop, averaging per image, and
:func:`~depthnormal.metrics.depth_order` says whether near and far are the right
way round (Spearman's ρ over the same pixels, averaged per image) and
:func:`~depthnormal.metrics.depth_relief` how deep the relief is against the truth's
(1: as deep, 0: flat, negative: reversed; averaged per image). Normals
are computed from the predicted depth with the paper's depth-to-normal layer and
compared with the ground truth at the valid pixels (pooled).

**The KITTI crops** (:data:`KITTI_CROPS`), named on the command line so that the
names cannot be confused:

* ``garg`` -- rows 0.4081-0.9919 and columns 0.0359-0.9641 of the image (rows
  153-371 of 375): Garg et al. (2016)'s crop, which SfMLearner's evaluation uses
  and monodepth2's ``eigen`` split uses too (monodepth2 calls it the Eigen crop).
  This is what published Eigen-split tables mean, and the default of
  ``depthnormal evaluate --data kitti-eigen``.
* ``eigen-0.3324`` -- rows 0.3324-0.9135 (rows 124-342 of 375), the same columns:
  the crop of Eigen et al. (2014) itself.
* ``none`` -- every pixel.

In the library they are :func:`~depthnormal.metrics.depth_metrics`'s ``crop="garg"``,
``crop="eigen"`` and ``crop=None``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch.utils.data import DataLoader, Dataset

from depthnormal.geometry.depth_to_normal import depth_to_normal
from depthnormal.metrics.depth import DEPTH_METRICS, Crop, depth_metrics
from depthnormal.metrics.normal import NORMAL_METRICS, angular_errors, normal_metrics_from_errors
from depthnormal.metrics.order import depth_order
from depthnormal.metrics.relief import depth_relief
from depthnormal.sfm.data import size_batches
from depthnormal.sfm.models import disparity_to_depth

#: The KITTI evaluation crops by their command-line names (see the module notes), as
#: :func:`~depthnormal.metrics.depth_metrics` names them.
KITTI_CROPS: dict[str, Crop | None] = {"garg": "garg", "eigen-0.3324": "eigen", "none": None}

#: One line on each of :data:`KITTI_CROPS`.
KITTI_CROP_HELP: dict[str, str] = {
    "garg": "rows 153-371 of 375 (Garg et al. 2016; SfMLearner's evaluation and monodepth2's 'eigen' split)",
    "eigen-0.3324": "rows 124-342 of 375 (Eigen et al. 2014's own crop)",
    "none": "every pixel",
}

#: A depth predictor: ``(images (B, 3, H, W), batch) -> depth (B, 1, h, w)`` at any size.
Predictor = Callable[[Tensor, dict[str, Tensor]], Tensor]


def constant_predictor(depth: float = 1.0) -> Predictor:
    """A predictor of the same depth at every pixel: the baseline a network must beat.

    Under median scaling every constant scores the same, so ``depth`` matters only
    for unscaled metrics (the commands use the training set's mean depth).

    Example:
        >>> constant_predictor(2.0)(torch.rand(1, 3, 2, 4), {}).unique().tolist()
        [2.0]
    """

    def predict(images: Tensor, batch: dict[str, Tensor]) -> Tensor:
        return torch.full_like(images[:, :1], depth)

    return predict


def _network_predictor(disp_net: nn.Module, input_size: tuple[int, int] | None) -> Predictor:
    def predict(images: Tensor, batch: dict[str, Tensor]) -> Tensor:
        x = images if input_size is None else F.interpolate(images, size=input_size, mode="area")
        return disparity_to_depth(disp_net(x)[0])

    return predict


def evaluate_predictor(
    predict: Predictor,
    dataset: Dataset,
    *,
    batch_size: int = 4,
    max_batches: int | None = None,
    crop: Crop | None = None,
    min_depth: float = 1e-3,
    max_depth: float = 80.0,
    median_scaling: bool = True,
    device: torch.device | str = "cpu",
) -> dict[str, float]:
    """Depth and normal metrics of any depth predictor over an evaluation set.

    Args:
        predict: ``(images (B, 3, H, W), batch) -> depth (B, 1, h, w)`` at any size.
        dataset: evaluation items (see the module documentation).
        batch_size: items per batch.
        max_batches: stop after this many batches (None: all).
        crop: ``"garg"``, ``"eigen"`` or None.
        min_depth: ground truth at or below is ignored.
        max_depth: the cap (80 m in the KITTI protocol).
        median_scaling: per-image median scaling.
        device: where to run.

    Returns:
        ``{"abs_rel": ..., "a3": ..., "depth_order": ..., "depth_relief": ..., "normal_mean": ...}``
        as floats (the seven depth metrics, then the order and the relief); the
        normal metrics only when the items have ``normals``; ``"images"`` counts
        the evaluated images.

    Raises:
        ValueError: if the set is empty.

    Example:
        >>> item = {"image": torch.rand(3, 8, 8), "depth": torch.full((1, 8, 8), 2.0)}
        >>> metrics = evaluate_predictor(constant_predictor(2.0), [item, item], median_scaling=False)
        >>> metrics["abs_rel"], metrics["a1"], metrics["images"]
        (0.0, 1.0, 2.0)
    """
    # One image size per batch: the Eigen split's five dates have five sizes.
    loader = DataLoader(dataset, batch_sampler=size_batches(dataset, batch_size))
    sums = {name: 0.0 for name in (*DEPTH_METRICS, "depth_order", "depth_relief")}
    count = 0
    errors: list[Tensor] = []
    with torch.no_grad():
        for b, batch in enumerate(loader):
            if max_batches is not None and b >= max_batches:
                break
            batch = {k: v.to(device) for k, v in batch.items() if isinstance(v, Tensor)}
            gt = batch["depth"]
            pred = predict(batch["image"], batch)
            if pred.shape[-2:] != gt.shape[-2:]:
                pred = F.interpolate(pred, size=gt.shape[-2:], mode="bilinear", align_corners=False)
            valid = batch.get("valid")
            per_image = depth_metrics(
                pred,
                gt,
                valid=valid,
                median_scaling=median_scaling,
                min_depth=min_depth,
                max_depth=max_depth,
                crop=crop,
                per_image=True,
            )
            for name in DEPTH_METRICS:
                sums[name] += float(per_image[name].sum())
            for name, metric in (("depth_order", depth_order), ("depth_relief", depth_relief)):
                per_image_values = metric(
                    pred, gt, valid=valid, min_depth=min_depth, max_depth=max_depth, crop=crop, per_image=True
                )
                sums[name] += float(per_image_values.sum())
            count += gt.shape[0]
            if "normals" in batch:
                normals = depth_to_normal(pred.clamp_min(min_depth), batch["intrinsics"], batch["image"])
                mask = (gt > min_depth) if valid is None else valid.bool()
                errors.append(angular_errors(normals, batch["normals"], mask))
    if count == 0:
        raise ValueError("the evaluation set is empty")
    result = {name: total / count for name, total in sums.items()}
    if errors:
        normal = normal_metrics_from_errors(torch.cat(errors))
        result.update({f"normal_{name}": float(normal[name]) for name in NORMAL_METRICS})
    result["images"] = float(count)
    return result


def evaluate_dataset(
    disp_net: nn.Module,
    dataset: Dataset,
    *,
    input_size: tuple[int, int] | None = None,
    **kwargs: Any,
) -> dict[str, float]:
    """:func:`evaluate_predictor` for a :class:`~depthnormal.sfm.DispNet`.

    Args:
        disp_net: the depth network (put in eval mode by the caller).
        dataset: evaluation items.
        input_size: resize images to this ``(H, W)`` (area averaging) before the network (None: as is).
        **kwargs: passed to :func:`evaluate_predictor`.

    Returns:
        The metrics of :func:`evaluate_predictor`.

    Example:
        >>> from depthnormal.sfm import DispNet
        >>> item = {"image": torch.rand(3, 32, 96), "depth": torch.full((1, 32, 96), 2.0)}
        >>> metrics = evaluate_dataset(DispNet(width=0.125).eval(), [item], input_size=(16, 48))
        >>> sorted(metrics)[:3], metrics["images"]
        (['a1', 'a2', 'a3'], 1.0)
    """
    return evaluate_predictor(_network_predictor(disp_net, input_size), dataset, **kwargs)


def metrics_table(rows: dict[str, dict[str, float]]) -> str:
    """A Markdown table of metric dicts, one row per name, columns in the paper's order.

    Example:
        >>> print(metrics_table({"a": {"abs_rel": 0.1, "a1": 0.9}}))
        | method | Abs Rel | δ<1.25 |
        | --- | --- | --- |
        | a | 0.1000 | 0.9000 |
    """
    labels = {
        "abs_rel": "Abs Rel",
        "sq_rel": "Sq Rel",
        "rmse": "RMSE",
        "rmse_log": "RMSE log",
        "a1": "δ<1.25",
        "a2": "δ<1.25²",
        "a3": "δ<1.25³",
        "depth_order": "depth order ρ",
        "depth_relief": "relief",
        "normal_mean": "normal mean°",
        "normal_median": "normal median°",
        "normal_within_11.25": "<11.25°",
        "normal_within_22.5": "<22.5°",
        "normal_within_30": "<30°",
    }
    keys = [k for k in labels if any(k in r for r in rows.values())]
    lines = ["| method | " + " | ".join(labels[k] for k in keys) + " |", "| --- |" + " --- |" * len(keys)]
    for name, metrics in rows.items():
        cells = [f"{metrics[k]:.4f}" if k in metrics else "" for k in keys]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_results(
    out_dir: str | Path, rows: dict[str, dict[str, float]], info: dict[str, Any]
) -> tuple[Path, Path]:
    """Write ``metrics.json`` and ``metrics.md`` into ``out_dir``; return their paths.

    Args:
        out_dir: the folder (created).
        rows: metric dicts by method name, as :func:`metrics_table` takes them.
        info: what was evaluated (listed above the table and stored in the JSON).

    Returns:
        The paths of ``metrics.json`` and ``metrics.md``.

    Example:
        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     json_path, md_path = write_results(d, {"model": {"abs_rel": 0.2}}, {"data": "synthetic"})
        ...     print(md_path.read_text())
        - data: synthetic
        <BLANKLINE>
        | method | Abs Rel |
        | --- | --- |
        | model | 0.2000 |
        <BLANKLINE>
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    json_path, md_path = out / "metrics.json", out / "metrics.md"
    json_path.write_text(json.dumps({"info": info, "results": rows}, indent=2, sort_keys=True))
    header = "\n".join(f"- {k}: {v}" for k, v in info.items())
    md_path.write_text(f"{header}\n\n{metrics_table(rows)}\n")
    return json_path, md_path
