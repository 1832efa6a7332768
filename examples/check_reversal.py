"""Did a run trained on your video learn its depth the right way round?

Slow hand-held footage through a narrow lens barely tells a depth from its reversal
(near and far swapped, :mod:`depthnormal.sfm.reversal`), and a run can learn either.
This asks the frames: it reads the run's configuration (its frames folder,
intrinsics, lens and training size), drops the frames at rest, takes ``--snippets``
snippets at ``--stride`` spread over the rest, and prints the photometric term of the run's depth and of its
reversal, each with the poses refitted. No ground truth is needed.

    depthnormal train --data frames --data-dir my_video/frames --intrinsics 200,200,128,96 \\
        --frame-strides 8 16 32 --prior-sequences 12 --prior-scenes street+rooms --out-dir runs/my_video
    python examples/check_reversal.py runs/my_video/checkpoint.pt
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch
from torch.utils.data import default_collate

from depthnormal.sfm.data.build import run_frame_folder
from depthnormal.sfm.data.frames import STATIC_THRESHOLD
from depthnormal.sfm.restore import read_run_checkpoint
from depthnormal.sfm.reversal import ReversalCheck, check_run_reversal


def check_run(checkpoint: Path, stride: int = 16, snippets: int = 8, steps: int = 150) -> ReversalCheck:
    """The reversal check of ``checkpoint``'s run on ``snippets`` snippets of its frames at ``stride``."""
    run = read_run_checkpoint(checkpoint, resume=False, pose=True)
    config = run.config
    try:  # frames at rest tell no depth from another
        frames = run_frame_folder(config, strides=stride, static_threshold=STATIC_THRESHOLD)
    except ValueError as error:
        raise ValueError(f"{checkpoint}: {error}") from None
    picks = torch.linspace(0, len(frames) - 1, min(snippets, len(frames))).round().long().unique()
    batch = default_collate([frames[int(i)] for i in picks])
    _, check = check_run_reversal(
        run.depth_network(),
        run.pose_network(),
        batch["target"],
        batch["sources"],
        batch["intrinsics"],
        steps=steps,
    )
    return check


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint", type=Path, help="a run's checkpoint.pt (trained with --data frames)")
    parser.add_argument("--stride", type=int, default=16, help="frames between a snippet's frames")
    parser.add_argument("--snippets", type=int, default=8, help="snippets scored, spread over the video")
    parser.add_argument("--steps", type=int, default=150, help="Adam steps of each pose fit")
    args = parser.parse_args(argv)
    try:
        check = check_run(args.checkpoint, args.stride, args.snippets, args.steps)
    except (FileNotFoundError, ValueError) as error:
        print(f"check_reversal: {error}", file=sys.stderr)
        return 2
    print(
        f"photometric term, poses refitted: the run's depth {check.own:.4f}, "
        f"its reversal {check.reversed:.4f}"
    )
    if check.prefers_reversal:
        print("the reversal explains the frames better: the depth is likely inverted (near and far swapped)")
    else:
        print("the depth explains the frames better than its reversal")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
