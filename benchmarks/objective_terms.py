"""The training objective's terms for several networks of one frames run, on the same snippets.

Why does training take a run where it takes it? This scores the networks of each given
checkpoint (a run, its fine-tuned or continued versions: ``benchmarks/reversed_fine_tune.py``
writes ``distilled/``, ``fine_tuned/`` and ``continued/``) with the run's stage objective
(:meth:`~depthnormal.sfm.TrainConfig.stage_objective`; ``--stage``), term by term, on
``--batches`` seeded batches of the first checkpoint's own snippets, the depth over its
per-image mean as training sees it; beside them the photometric term with the pose
network's explainability masks left out, and that term again scored as Godard et al. (2019)
score it, by the per-pixel minimum over the source views with the automask
(``photometric_minimum``), and the share of the pixels whose minimum that automask keeps
at full resolution (``automask_kept``: the warped sources explain them better than the
unwarped ones do). A lower total for a worse depth says that the objective itself
leads there, the two photometric columns say whether the masks do, and the third whether
the minimum would.

Usage::

    python -m benchmarks.objective_terms m0/run/checkpoint.pt m0/warm/distilled/checkpoint.pt \\
        m0/warm/fine_tuned/checkpoint.pt m0/warm/continued/checkpoint.pt
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import torch
from torch import Tensor

from benchmarks.harness import machine, markdown_table
from benchmarks.reversed_fine_tune import snippet_batches
from depthnormal.geometry import depth_to_normal, inverse_warp, normal_to_depth
from depthnormal.geometry.pose import pose_vec_to_matrix
from depthnormal.losses import ObjectiveConfig, photometric_error
from depthnormal.losses.objective import DepthNormalLoss
from depthnormal.sfm.restore import read_run_checkpoint
from depthnormal.sfm.step import training_step


def automask_kept(config: ObjectiveConfig, batch: dict[str, Tensor], depth: Tensor, poses: Tensor) -> float:
    """The share of the pixels some warped source fills whose lowest error beats every unwarped source's.

    At full resolution, with the depth the objective warps with (through the d-n layers
    where ``config.depth_normal``): the pixels that the minimum's automask keeps.
    """
    target, sources, intrinsics = batch["target"], batch["sources"], batch["intrinsics"]
    if config.depth_normal:
        alpha, neighbors = config.layer_alpha, config.neighbors
        normals = depth_to_normal(depth, intrinsics, target, alpha=alpha, neighbors=neighbors)
        depth = normal_to_depth(
            depth, normals, intrinsics, target, alpha=alpha, neighbors=neighbors, max_ratio=config.max_ratio
        )
    n_src = sources.shape[1]
    flat = sources.flatten(0, 1)
    images = target.repeat_interleave(n_src, dim=0)
    depths, cameras = (x.repeat_interleave(n_src, dim=0) for x in (depth, intrinsics))
    warped, valid = inverse_warp(flat, depths, poses.flatten(0, 1), cameras)
    ssim = config.ssim_weight
    warped_error = photometric_error(warped, images, ssim_weight=ssim).masked_fill(~valid, float("inf"))
    identity = photometric_error(flat, images, ssim_weight=ssim)
    per_view = (-1, n_src, *warped_error.shape[1:])
    lowest = warped_error.reshape(per_view).amin(dim=1)
    filled = valid.reshape(per_view).any(dim=1)
    kept = filled & (lowest < identity.reshape(per_view).amin(dim=1))
    return float(kept.sum() / filled.sum().clamp_min(1))


def objective_terms(
    checkpoints: list[Path], *, batches: int, stage: int, seed: int = 5
) -> list[dict[str, float]]:
    """Each checkpoint's mean terms: ``"total"``, the objective's own, ``"photometric_unmasked"``,
    ``"photometric_minimum"``, ``"automask_kept"``."""
    first = read_run_checkpoint(checkpoints[0], resume=False, pose=True)
    snippets = list(snippet_batches(first, batches, first.config.batch_size, seed))
    config = first.config.stage_objective(1 if stage == 1 else 2)
    objective = DepthNormalLoss(config)
    minimum = DepthNormalLoss(replace(config, min_reprojection=True, automask=True))
    rows = []
    for checkpoint in checkpoints:
        run = read_run_checkpoint(checkpoint, resume=False, pose=True)
        disp_net, pose_net = run.depth_network().eval(), run.pose_network().eval()
        sums: dict[str, float] = {}
        with torch.no_grad():
            for batch in snippets:
                total, terms, predicted = training_step(
                    disp_net, pose_net, objective, batch, normalize_depth=run.config.normalize_depth
                )
                poses = pose_vec_to_matrix(predicted["pose_vec"], "euler")
                _, unmasked = objective(
                    batch["target"], batch["sources"], predicted["depths"], poses, batch["intrinsics"], None
                )
                _, best_view = minimum(
                    batch["target"], batch["sources"], predicted["depths"], poses, batch["intrinsics"], None
                )
                values = {
                    "total": total,
                    **terms,
                    "photometric_unmasked": unmasked["photometric"],
                    "photometric_minimum": best_view["photometric"],
                    "automask_kept": automask_kept(config, batch, predicted["depths"][0], poses),
                }
                for name, value in values.items():
                    sums[name] = sums.get(name, 0.0) + float(value) / len(snippets)
        rows.append(sums)
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "checkpoints", type=Path, nargs="+", help="checkpoints of one frames run (the first's snippets)"
    )
    parser.add_argument("--batches", type=int, default=24, help="batches scored (24)")
    parser.add_argument("--stage", type=int, choices=(1, 2), default=2, help="the stage's objective (2)")
    args = parser.parse_args(argv)
    rows = objective_terms(args.checkpoints, batches=args.batches, stage=args.stage)
    names = list(rows[0])
    print(f"# Objective terms, stage {args.stage}, {args.batches} batches\n\n{machine()}\n")
    table = [
        [str(c), *(f"{r.get(n, 0.0):.5f}" for n in names)]
        for c, r in zip(args.checkpoints, rows, strict=True)
    ]
    print(markdown_table(["checkpoint", *names], table))


if __name__ == "__main__":
    main()
