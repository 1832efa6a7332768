"""The training objective's terms for several networks of one frames run, on the same snippets.

Why does training take a run where it takes it? This scores the networks of each given
checkpoint (a run, its fine-tuned or continued versions: ``benchmarks/reversed_fine_tune.py``
writes ``distilled/``, ``fine_tuned/`` and ``continued/``) with the run's stage objective
(:meth:`~depthnormal.sfm.TrainConfig.stage_objective`; ``--stage``), term by term, on
``--batches`` seeded batches of the first checkpoint's own snippets, the depth over its
per-image mean as training sees it; beside them the photometric term with the pose
network's explainability masks left out. A lower total for a worse depth says that the
objective itself leads there, and the two photometric columns say whether the masks do.

Usage::

    python -m benchmarks.objective_terms m0/run/checkpoint.pt m0/warm/distilled/checkpoint.pt \\
        m0/warm/fine_tuned/checkpoint.pt m0/warm/continued/checkpoint.pt
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from benchmarks.harness import machine, markdown_table
from benchmarks.reversed_fine_tune import snippet_batches
from depthnormal.geometry.pose import pose_vec_to_matrix
from depthnormal.losses.objective import DepthNormalLoss
from depthnormal.sfm.restore import read_run_checkpoint
from depthnormal.sfm.step import training_step


def objective_terms(
    checkpoints: list[Path], *, batches: int, stage: int, seed: int = 5
) -> list[dict[str, float]]:
    """Each checkpoint's mean terms: ``"total"``, the objective's own, ``"photometric_unmasked"``."""
    first = read_run_checkpoint(checkpoints[0], resume=False, pose=True)
    snippets = list(snippet_batches(first, batches, first.config.batch_size, seed))
    objective = DepthNormalLoss(first.config.stage_objective(1 if stage == 1 else 2))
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
                values = {"total": total, **terms, "photometric_unmasked": unmasked["photometric"]}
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
