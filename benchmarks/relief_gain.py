r"""Can the reversal check's photometric term set the relief as well as the branch?

The reversal check (:mod:`depthnormal.sfm.reversal`) compares a run's depth with its
mirror image. Between and beyond the two lie the depths with the relief scaled about
each image's median inverse depth :math:`m`:

.. math:: \frac{1}{D_g} = m + g \left(\frac{1}{D} - m\right),

:math:`g = 1` the run's depth, :math:`g = -1` its reversal
(:func:`~depthnormal.sfm.reversal.reverse_depth`, the same clamp: an inverse depth
below a tenth of the image's smallest is clamped there). For each gain this scores the
check's snippets of a frames run (:func:`~depthnormal.sfm.reversal_command.check_snippets`)
with the check's refitted photometric term (for a negative gain the lower of the fits
from the translation reversed and as given, as the check does) and the scaled depth's
Abs Rel and depth order on a video with ground truth (every frame, median-scaled, as
``depthnormal evaluate`` scores them). If the lowest term marked the best relief, the
check could correct the relief too.

Usage::

    python -m benchmarks.relief_gain m0/run/checkpoint.pt --video m0/train_video
    python -m benchmarks.relief_gain RUN --video DIR --gains -1 1 --stride 16 --snippets 8 --steps 150
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
from torch import Tensor, nn

from benchmarks.harness import machine, markdown_table
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.evaluate import evaluate_dataset
from depthnormal.sfm.models import disparity_to_depth
from depthnormal.sfm.reversal import refitted_photometric, run_depth_and_poses
from depthnormal.sfm.reversal_command import check_snippets

GAINS = (-2.0, -1.0, -0.5, 0.5, 1.0, 2.0)


def scale_relief(depth: Tensor, gain: float) -> Tensor:
    """The depth with its inverse scaled by ``gain`` about each image's median (see the module notes)."""
    inverse = 1.0 / depth
    median = torch.quantile(inverse.flatten(1), 0.5, dim=1).view(-1, 1, 1, 1)
    floor = 0.1 * inverse.amin(dim=(1, 2, 3), keepdim=True)
    return 1.0 / torch.maximum(median + gain * (inverse - median), floor)


class ReliefScaled(nn.Module):
    """A depth network whose depth comes out with its relief scaled (:func:`scale_relief`) at every scale."""

    def __init__(self, disp_net: nn.Module, gain: float) -> None:
        super().__init__()
        self.disp_net, self.gain = disp_net, gain

    def forward(self, image: Tensor) -> list[Tensor]:
        return [1.0 / scale_relief(disparity_to_depth(d), self.gain) for d in self.disp_net(image)]


def relief_rows(
    checkpoint: Path, video: Path, gains: tuple[float, ...], *, stride: int, snippets: int, steps: int
) -> list[dict[str, float]]:
    """One row a gain: the refitted photometric term on the check's snippets, Abs Rel and ρ on ``video``."""
    run, batch = check_snippets(checkpoint, stride=stride, snippets=snippets)
    disp_net = run.depth_network()
    target, sources, intrinsics = batch["target"], batch["sources"], batch["intrinsics"]
    depth, poses = run_depth_and_poses(disp_net, run.pose_network(), target, sources)
    backwards = poses.clone()
    backwards[..., :3, 3] = -backwards[..., :3, 3]
    frames = FrameFolderEvaluation(video / "frames", video / "depth")
    rows = []
    for gain in gains:
        started = time.perf_counter()
        scaled = scale_relief(depth, gain)  # not renormalised: the check scores the reversal as it comes
        term = min(
            refitted_photometric(
                target.double(), sources.double(), intrinsics.double(), scaled, start, steps=steps
            )
            for start in ((poses, backwards) if gain < 0 else (poses,))
        )
        scores = evaluate_dataset(
            ReliefScaled(disp_net, gain), frames, input_size=(run.config.height, run.config.width)
        )
        rows.append(
            {
                "gain": gain,
                "photometric": term,
                "abs_rel": scores["abs_rel"],
                "depth_order": scores["depth_order"],
                "seconds": time.perf_counter() - started,
            }
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", type=Path, help="a checkpoint.pt of depthnormal train --data frames")
    parser.add_argument(
        "--video", type=Path, required=True, help="a folder with frames/ and depth/ to score on"
    )
    parser.add_argument("--gains", type=float, nargs="+", default=list(GAINS), help="the relief gains")
    parser.add_argument("--stride", type=int, default=16, help="the check's stride (16)")
    parser.add_argument("--snippets", type=int, default=8, help="the check's snippets (8)")
    parser.add_argument("--steps", type=int, default=150, help="Adam steps of each pose fit (150)")
    args = parser.parse_args(argv)
    if 0.0 in args.gains:
        parser.error("--gains: 0 is a flat depth, whose inverse the relief scaling cannot undo")
    rows = relief_rows(
        args.checkpoint,
        args.video,
        tuple(args.gains),
        stride=args.stride,
        snippets=args.snippets,
        steps=args.steps,
    )
    lowest = min(rows, key=lambda r: r["photometric"])
    best = min(rows, key=lambda r: r["abs_rel"])
    print(f"# Relief gain: {args.checkpoint} on {args.video}\n\n{machine()}\n")
    table = [
        [f"{r['gain']:+.1f}", f"{r['photometric']:.4f}", f"{r['abs_rel']:.3f}", f"{r['depth_order']:+.2f}"]
        for r in rows
    ]
    print(markdown_table(["gain", "refitted photometric", "Abs Rel", "depth order ρ"], table))
    print(
        f"\nlowest term at gain {lowest['gain']:+.1f} (Abs Rel {lowest['abs_rel']:.3f}); "
        f"best Abs Rel at gain {best['gain']:+.1f} ({best['abs_rel']:.3f}); "
        f"{sum(r['seconds'] for r in rows):.0f} s"
    )


if __name__ == "__main__":
    main()
