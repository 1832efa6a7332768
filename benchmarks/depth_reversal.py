r"""Does a trained network's depth, or its reversal, explain the video better?

Through a narrow lens a scene and its reflection in depth move nearly alike (the
depth-reversal ambiguity, :mod:`depthnormal.sfm.reversal`), and a network trained on
such footage can settle in either branch. This script runs
:func:`~depthnormal.sfm.reversal.check_run_reversal` on the runs of a frames study of
the re-filmed motorcycle (``--scene motorcycle``): for snippets of the training video
(8 at stride 16 by default) the refitted photometric term of each run's depth and of its
reversal, beside the Abs Rel and depth order :math:`\rho` of both against the video's
true depth (pixels whose whole footprint was measured), so that whether the lower loss
marks the depth that is the right way round can be read off. The first row is the true
depth's (over its mean, with the true poses over the mean depth): the loss a run could
reach, and what its reversal costs.

Usage::

    python -m benchmarks.frames_study --scene motorcycle --out runs/m0 --seed 0 --variants "$R"
    python -m benchmarks.depth_reversal runs/m0 --seed 0
    python -m benchmarks.depth_reversal runs/m0 --seed 0 --whole-videos   # and on every frame
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import cast

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch.utils.data import Dataset

from benchmarks.depth_ambiguity import snippets, spaced_targets
from benchmarks.hand_held import TRAIN_SIZE
from benchmarks.harness import machine, markdown_table
from benchmarks.real_scene import refilmed_video
from depthnormal.metrics import depth_metrics, depth_order
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.evaluate import Predictor, evaluate_predictor
from depthnormal.sfm.predict import predict_depth
from depthnormal.sfm.restore import read_run_checkpoint
from depthnormal.sfm.reversal import ReversalCheck, check_reversal, reverse_depth
from depthnormal.sfm.reversal_command import check_run_snippets
from depthnormal.synthetic import SyntheticSequence


def run_reversal_check(
    checkpoint: Path, batch: dict[str, Tensor], steps: int
) -> tuple[Tensor, ReversalCheck]:
    """:func:`~depthnormal.sfm.reversal.check_run_reversal` of the networks of ``checkpoint`` on ``batch``."""
    return check_run_snippets(read_run_checkpoint(checkpoint, resume=False, pose=True), batch, steps=steps)


def reversal_rows(
    runs: Sequence[Path], video: SyntheticSequence, start: int, stride: int, count: int, steps: int
) -> list[list[str]]:
    """Rows ``[run, own loss, reversed loss, lower, Abs Rel, rho, reversed: Abs Rel, rho]``, truth first."""
    targets = spaced_targets(video, stride, start, count)
    batch = snippets(video, stride, targets)
    size = tuple(batch["target"].shape[-2:])
    # Score only pixels whose whole area-resized footprint has a measured depth.
    valid = F.interpolate((video.depth[targets] > 0).double(), size=size, mode="area") > 0.999
    # The floor: the true depth at the scale the runs see, with the true poses.
    mean = batch["depth"].mean(dim=(-2, -1), keepdim=True)
    true_poses = batch["poses"].clone()
    true_poses[..., :3, 3] /= mean.view(-1, 1, 1)
    rows = []
    for name, checkpoint in [("true depth", None), *((c.parent.name, c) for c in runs)]:
        if checkpoint is None:
            depth = batch["depth"] / mean
            check = check_reversal(
                batch["target"], batch["sources"], batch["intrinsics"], depth, true_poses, steps=steps
            )
        else:
            depth, check = run_reversal_check(checkpoint, batch, steps)
        scores = []
        for d in (depth, check.reversed_depth):
            abs_rel = float(depth_metrics(d, batch["depth"], valid=valid)["abs_rel"])
            scores += [f"{abs_rel:.3f}", f"{float(depth_order(d, batch['depth'], valid=valid)):+.2f}"]
        lower = "own" if check.own <= check.reversed else "reversed"
        rows.append([name, f"{check.own:.4f}", f"{check.reversed:.4f}", lower, *scores])
    return rows


def _predictors(disp_net: nn.Module, size: tuple[int, int]) -> tuple[Predictor, Predictor]:
    """The network's depth of a batch of images, and its reversal (per image)."""

    def own(images: Tensor, _: object) -> Tensor:
        return torch.stack([predict_depth(disp_net, image, size) for image in images])

    def reversal(images: Tensor, batch: object) -> Tensor:
        return reverse_depth(own(images, batch))

    return own, reversal


def whole_video_rows(checkpoints: Sequence[Path], size: tuple[int, int]) -> list[list[str]]:
    """Rows ``[run, video, Abs Rel, rho, reversed: Abs Rel, rho]`` over every frame of a study's videos.

    The videos are the frames folders the study wrote beside its ``runs`` folder
    (``train_video``, ``test_video``), scored as the study scores them
    (:func:`~depthnormal.sfm.evaluate.evaluate_predictor`), the reversal taken per image
    about its median inverse depth.
    """
    rows = []
    for checkpoint in checkpoints:
        out = checkpoint.parents[2]  # OUT/runs/<variant>/checkpoint.pt
        predictors = _predictors(read_run_checkpoint(checkpoint, resume=False).depth_network(), size)
        for video in ("train_video", "test_video"):
            evaluation = FrameFolderEvaluation(out / video / "frames", out / video / "depth")
            items = cast(Dataset, [evaluation[i] for i in range(len(evaluation))])
            cells = [checkpoint.parent.name, video]
            for predict in predictors:
                metrics = evaluate_predictor(predict, items)
                cells += [f"{metrics['abs_rel']:.4f}", f"{metrics['depth_order']:+.2f}"]
            rows.append(cells)
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("out", type=Path, nargs="+", help="frames_study --scene motorcycle --out folders")
    parser.add_argument("--seed", type=int, required=True, help="the path seed the study filmed")
    parser.add_argument("--forward", type=float, default=None, help="the study's --forward, if given")
    parser.add_argument("--frames", type=int, default=120, help="the study's --frames")
    parser.add_argument("--static", type=int, default=None, help="the study's --static (default: a third)")
    parser.add_argument("--stride", type=int, default=16, help="stride of the scored snippets")
    parser.add_argument("--snippets", type=int, default=8, help="snippets scored")
    parser.add_argument("--steps", type=int, default=150, help="Adam steps of each pose fit")
    parser.add_argument(
        "--whole-videos",
        action="store_true",
        help="also score both depths on every frame of the study's training and held-out videos",
    )
    args = parser.parse_args(argv)
    static = args.frames // 3 if args.static is None else args.static
    runs = sorted(p for out in args.out for p in (out / "runs").glob("*/checkpoint.pt"))
    if not runs:
        parser.error(f"no runs/*/checkpoint.pt under {', '.join(map(str, args.out))}")
    video = refilmed_video(args.seed, args.frames, static, forward=args.forward)
    print(f"{machine()}; path seed {args.seed}; {args.snippets} snippets at stride {args.stride}\n")
    header = ["run", "own loss", "reversed loss", "lower", "Abs Rel", "ρ", "reversed: Abs Rel", "ρ"]
    rows = reversal_rows(runs, video, static, args.stride, args.snippets, args.steps)
    print(markdown_table(header, rows))
    if args.whole_videos:
        header = ["run", "video", "Abs Rel", "ρ", "reversed: Abs Rel", "ρ"]
        rows = whole_video_rows(runs, TRAIN_SIZE)
        print(f"\nevery frame of the videos\n\n{markdown_table(header, rows)}")


if __name__ == "__main__":
    main()
