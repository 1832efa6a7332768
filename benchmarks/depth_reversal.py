r"""Does a trained network's depth, or its reversal, explain the video better?

Through a narrow lens, a camera that sways while it keeps a point in view sees nearly
the same flow from a depth :math:`D` as from its *reversal* about the inverse depth
:math:`1 / z_f` of the point it looks at, :math:`1 / (2 / z_f - 1 / D)`, with the
translation reversed: the depth-reversal ambiguity of affine structure from motion
(Huang & Lee, 1989; Koenderink & van Doorn, 1991), which only perspective effects and
motion along the optical axis break (:mod:`benchmarks.depth_ambiguity` measures how
much on the re-filmed motorcycle). A network trained on such a video can settle in
either branch. This script asks the photometric term which branch a trained run is in:
for snippets of its training video it takes the run's depth (mean-normalized, as
training uses it) and poses (its pose network's), fits a pose correction to each source
by Adam (:func:`~benchmarks.depth_ambiguity.fitted_photometric`), and does the same for
the reversed depth (:math:`z_f`: each image's median inverse depth) from the reversed
and from the unreversed translation, keeping the lower. It prints both losses and the
Abs Rel and depth order :math:`\rho` of both depths against the video's true depth, so
that whether the lower loss marks the better depth can be read off.

Usage::

    python -m benchmarks.frames_study --scene motorcycle --out runs/m0 --seed 0 --variants "$R"
    python -m benchmarks.depth_reversal runs/m0 --seed 0
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor

from benchmarks.depth_ambiguity import fitted_photometric, mirrored_depth, snippets, spaced_targets
from benchmarks.harness import machine, markdown_table
from benchmarks.real_scene import refilmed_video
from depthnormal.geometry.pose import pose_vec_to_matrix
from depthnormal.metrics import depth_metrics, depth_order
from depthnormal.sfm.models import disparity_to_depth
from depthnormal.sfm.restore import read_run_checkpoint
from depthnormal.sfm.step import build_models
from depthnormal.synthetic import SyntheticSequence


def run_depth_and_poses(checkpoint: Path, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
    """A run's depth of the batch's targets, over its per-image mean, and its poses (float64).

    Returns ``(depth (B, 1, h, w), T_target_to_source (B, S, 4, 4))``: the scale the
    objective sees in training (``normalize_depth``).
    """
    run = read_run_checkpoint(checkpoint, resume=False, pose=True)
    disp_net, pose_net = build_models(run.config)
    disp_net.load_state_dict(run.disp_net)
    assert run.pose_net is not None  # read with pose=True
    pose_net.load_state_dict(run.pose_net)
    disp_net.eval()
    pose_net.eval()
    with torch.no_grad():
        target, sources = batch["target"].float(), batch["sources"].float()
        depth = disparity_to_depth(disp_net(target)[0]).double()
        pose_vec, _ = pose_net(target, sources)
    depth = depth / depth.mean(dim=(-2, -1), keepdim=True)
    return depth, pose_vec_to_matrix(pose_vec.double(), "euler")


@dataclass(frozen=True)
class ReversalCheck:
    """The fitted photometric terms of a depth (``own``) and of its reversal (``reversed``)."""

    own: float
    reversed: float
    reversed_depth: Tensor


def reversal_check(depth: Tensor, poses: Tensor, batch: dict[str, Tensor], steps: int = 150) -> ReversalCheck:
    """The fitted photometric term of ``depth`` and of its reversal, from ``poses`` (see the module notes)."""
    fixation = 1.0 / (1.0 / depth).flatten(1).median(dim=1).values.view(-1, 1, 1, 1)
    reversed_depth = mirrored_depth(depth, fixation)
    back = poses.clone()
    back[..., :3, 3] *= -1
    own = fitted_photometric({**batch, "poses": poses}, depth, steps)
    reversal = min(
        fitted_photometric({**batch, "poses": start}, reversed_depth, steps) for start in (back, poses)
    )
    return ReversalCheck(own, reversal, reversed_depth)


def reversal_rows(
    runs: Sequence[Path], video: SyntheticSequence, start: int, stride: int, count: int, steps: int
) -> list[list[str]]:
    """Rows ``[run, own loss, reversed loss, lower, Abs Rel, rho, reversed: Abs Rel, rho]``.

    The first row is the video's true depth (over its mean, with the true poses over the
    mean depth): the loss a run could reach, and how much its reversal costs.
    """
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
            depth, poses = batch["depth"] / mean, true_poses
        else:
            depth, poses = run_depth_and_poses(checkpoint, batch)
        check = reversal_check(depth, poses, batch, steps)
        scores = []
        for d in (depth, check.reversed_depth):
            abs_rel = float(depth_metrics(d, batch["depth"], valid=valid)["abs_rel"])
            scores += [f"{abs_rel:.3f}", f"{float(depth_order(d, batch['depth'], valid=valid)):+.2f}"]
        lower = "own" if check.own <= check.reversed else "reversed"
        rows.append([name, f"{check.own:.4f}", f"{check.reversed:.4f}", lower, *scores])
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


if __name__ == "__main__":
    main()
