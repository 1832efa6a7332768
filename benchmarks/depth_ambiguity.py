r"""What the photometric loss can tell apart on a slow hand-held video, with the pose left free.

:func:`depthnormal.sfm.photometric_contrast` scores depths with the *true* poses. A
network picks its poses too, so a wrong depth counts as told apart only if no pose
makes it explain the frames as well. For snippets of a video (target frame ``t``,
sources ``t - s`` and ``t + s``, at the training size), this script fits a pose
correction to each source by Adam on the photometric term (SSIM share 0.85 + L1, one
scale, no mask: the term of :func:`~depthnormal.sfm.photometric_contrast`), starting
from the true pose, for

* the true depth :math:`D`;
* a flat depth (each image's median): no structure;
* the *mirrored* depth :math:`1 / (2 / z_f - 1 / D)`, the inverse depth reflected about
  that of the point the camera keeps looking at, :math:`z_f`: near and far swapped.
  For a narrow lens and a camera that sways while it keeps a point in view, the flow of
  a point is close to an affine function of its inverse depth, so this depth with the
  translation reversed (and the rotation refitted) explains nearly the same flow;

and prints each fitted loss beside the true-pose losses. The training dynamics part
(``--dynamics``) trains the quick recipe's stage 1 on the video alone and prints, every
few steps, the sigmoid disparity's mean and its coefficient of variation, the share of
pixels within 1 % of the head's bound, and the predicted translation beside the true one
(both over the mean depth), so the race between a flattening disparity and a growing
translation can be watched.

Usage::

    python -m benchmarks.depth_ambiguity                 # motorcycle and room, strides 8 and 16
    python -m benchmarks.depth_ambiguity --dynamics 150  # and 150 steps of training on each
    python -m benchmarks.depth_ambiguity --videos motorcycle --forward 1   # swaying forward too
    python -m benchmarks.depth_ambiguity --videos motorcycle --size 192 256  # a finer image
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor

from benchmarks.hand_held import TRAIN_SIZE, hand_held_video
from benchmarks.harness import machine, markdown_table
from benchmarks.real_scene import LOOK_AT, refilmed_video
from depthnormal.geometry import scale_intrinsics
from depthnormal.inpaint import fill_invalid_depth
from depthnormal.losses.objective import DepthNormalLoss
from depthnormal.sfm import QUICK, build_models
from depthnormal.sfm.reversal import REVERSAL_PHOTOMETRIC, refitted_photometric, reverse_depth
from depthnormal.sfm.step import training_step
from depthnormal.synthetic import SyntheticSequence


@functools.cache
def _photometric_objective() -> DepthNormalLoss:
    """The objective of :data:`~depthnormal.sfm.reversal.REVERSAL_PHOTOMETRIC`, built once."""
    return DepthNormalLoss(REVERSAL_PHOTOMETRIC)


def spaced_targets(video: SyntheticSequence, stride: int, start: int, count: int) -> list[int]:
    """``count`` target frames evenly spaced over those after ``start`` that have both sources."""
    first, last = start + stride, len(video) - 1 - stride
    if last < first:
        raise ValueError(
            f"a video of {len(video)} frames has no snippet at stride {stride} after frame {start}"
        )
    return torch.linspace(first, last, count).round().long().tolist()


def snippets(
    video: SyntheticSequence, stride: int, targets: Sequence[int], size: tuple[int, int] = TRAIN_SIZE
) -> dict[str, Tensor]:
    """The snippets of ``targets`` (each with its sources at ``-stride`` and ``+stride``), as one batch.

    Frames are area-resized to ``size`` with the intrinsics rescaled by
    :func:`~depthnormal.geometry.scale_intrinsics`; the target depth's holes (0) are filled
    (:func:`~depthnormal.inpaint.fill_invalid_depth`). Returns ``target``
    ``(B, 3, h, w)``, ``sources`` ``(B, 2, 3, h, w)``, ``intrinsics``, ``poses``
    (``T_target_to_source`` ``(B, 2, 4, 4)``) and ``depth`` ``(B, 1, h, w)``, float64.
    """
    height, width = video.images.shape[-2:]
    targets = list(targets)

    def frame(k: int) -> Tensor:
        return F.interpolate(video.images[k][None].double(), size=size, mode="area")[0]

    depth = video.depth[targets].double()
    depth = F.interpolate(fill_invalid_depth(depth, depth > 0), size=size, mode="area")
    K = scale_intrinsics(video.intrinsics.double(), (height / size[0], width / size[1]))
    return {
        "target": torch.stack([frame(t) for t in targets]),
        "sources": torch.stack([torch.stack([frame(t - stride), frame(t + stride)]) for t in targets]),
        "intrinsics": K.expand(len(targets), 3, 3),
        "poses": torch.stack(
            [
                torch.stack([video.relative_pose(t, t - stride), video.relative_pose(t, t + stride)])
                for t in targets
            ]
        ).double(),
        "depth": depth,
    }


def photometric(batch: dict[str, Tensor], depth: Tensor, poses: Tensor | None = None) -> Tensor:
    """The photometric term of ``depth`` ``(B, 1, h, w)`` with ``poses`` (default: the true ones)."""
    poses = batch["poses"] if poses is None else poses
    _, terms = _photometric_objective()(
        batch["target"], batch["sources"], [depth], poses, batch["intrinsics"]
    )
    return terms["photometric"]


def fitted_photometric(batch: dict[str, Tensor], depth: Tensor, steps: int = 300, lr: float = 2e-3) -> float:
    """The lowest photometric term of ``depth`` that fitting a pose correction to every source finds.

    :func:`~depthnormal.sfm.reversal.refitted_photometric` from the batch's poses (the
    true ones, unless the batch was given others).
    """
    return refitted_photometric(
        batch["target"], batch["sources"], batch["intrinsics"], depth, batch["poses"], steps=steps, lr=lr
    )


def candidate_depths(depth: Tensor, fixation: float) -> dict[str, Tensor]:
    """The true, flat and mirrored depths (:func:`~depthnormal.sfm.reversal.reverse_depth`, ``fixation``)."""
    flat = depth.flatten(1).median(dim=1).values.view(-1, 1, 1, 1).expand_as(depth).contiguous()
    return {"true": depth, "flat": flat, "mirrored": reverse_depth(depth, fixation)}


def ambiguity_rows(
    videos: dict[str, tuple[SyntheticSequence, int, float]],
    strides: Sequence[int],
    count: int,
    steps: int,
    size: tuple[int, int] = TRAIN_SIZE,
) -> list[list[str]]:
    """Rows ``[video, stride, true pose: true, flat | fitted: true, flat, mirrored]`` of the table."""
    rows = []
    for name, (video, start, fixation) in videos.items():
        for stride in strides:
            batch = snippets(video, stride, spaced_targets(video, stride, start, count), size)
            depths = candidate_depths(batch["depth"], fixation)
            with torch.no_grad():
                fixed = [float(photometric(batch, depths[k])) for k in ("true", "flat")]
            fitted = [fitted_photometric(batch, depths[k], steps) for k in ("true", "flat", "mirrored")]
            rows.append([name, str(stride), *(f"{v:.4f}" for v in fixed + fitted)])
    return rows


def dynamics(
    video: SyntheticSequence,
    start: int,
    steps: int,
    every: int,
    seed: int = 0,
    size: tuple[int, int] = TRAIN_SIZE,
) -> list[list[str]]:
    """Stage 1 of the quick recipe on the moving frames of the video: rows of the race of the module notes.

    Each step trains on 4 snippets drawn at random (strides 4, 8 or 16, targets after
    frame ``start``) at ``size``.
    """
    config = dataclasses.replace(QUICK, seed=seed)
    disp_net, pose_net = build_models(config)
    objective = DepthNormalLoss(config.stage_objective(1))
    optimizer = torch.optim.Adam([*disp_net.parameters(), *pose_net.parameters()], lr=config.learning_rate)
    generator = torch.Generator().manual_seed(seed)
    strides = (4, 8, 16)
    bound = 10.0 + 0.01  # the sigmoid head's largest disparity (DispNet: 10 sigmoid + 0.01)
    rows = []
    for step in range(1, steps + 1):
        stride = strides[int(torch.randint(len(strides), (), generator=generator))]
        targets = torch.randint(start + stride, len(video) - stride, (4,), generator=generator).tolist()
        batch = {k: v.float() for k, v in snippets(video, stride, targets, size).items()}
        total, _, predictions = training_step(disp_net, pose_net, objective, batch, normalize_depth=True)
        optimizer.zero_grad()
        total.backward()
        optimizer.step()
        if step % every == 0:
            with torch.no_grad():
                disparity = disp_net(batch["target"])[0]
            # Translations over the mean depth: the scale normalized depth trains at.
            true_t = batch["poses"][..., :3, 3].norm(dim=-1) / batch["depth"].mean(dim=(1, 2, 3))[:, None]
            predicted_t = predictions["pose_vec"].detach()[..., :3].norm(dim=-1)
            rows.append(
                [
                    str(step),
                    f"{float(disparity.mean()):.3f}",
                    f"{float(disparity.std() / disparity.mean()):.3f}",
                    f"{float((disparity > 0.99 * bound).float().mean()):.2f}",
                    f"{float(predicted_t.mean()):.4f}",
                    f"{float(true_t.mean()):.4f}",
                ]
            )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seed", type=int, default=0, help="path seed of the motorcycle, seed of the room")
    parser.add_argument("--strides", type=int, nargs="+", default=[8, 16])
    parser.add_argument("--snippets", type=int, default=12, help="snippets scored per video and stride")
    parser.add_argument("--steps", type=int, default=300, help="Adam steps of each pose fit")
    parser.add_argument("--dynamics", type=int, default=0, metavar="STEPS", help="also train this many steps")
    parser.add_argument("--videos", nargs="+", choices=("motorcycle", "room"), default=["motorcycle", "room"])
    parser.add_argument(
        "--forward",
        type=float,
        default=None,
        metavar="SHARE",
        help="the motorcycle's forward sway, a share of its sideways one (benchmarks.real_scene)",
    )
    parser.add_argument(
        "--size",
        type=int,
        nargs=2,
        default=list(TRAIN_SIZE),
        metavar=("HEIGHT", "WIDTH"),
        help="size the snippets are scored (and trained) at (default: %(default)s)",
    )
    args = parser.parse_args(argv)
    size = (args.size[0], args.size[1])
    static = 40
    videos = {}
    if "motorcycle" in args.videos:
        videos["motorcycle"] = (refilmed_video(args.seed, 120, static, forward=args.forward), static, LOOK_AT)
    if "room" in args.videos:
        room = hand_held_video(args.seed, 120, 0.25, static)
        # The room camera keeps no point in view: mirror it about its median depth.
        videos["room"] = (room, static, float(room.depth[static:].median()))
    forward = "" if args.forward is None else f"; motorcycle forward sway {args.forward:g} x sideways"
    print(f"{machine()}; seed {args.seed}; {args.snippets} snippets a row at {size[0]}x{size[1]}{forward}\n")
    header = ["video", "stride", "true pose: true", "flat", "fitted pose: true", "flat", "mirrored"]
    print(markdown_table(header, ambiguity_rows(videos, args.strides, args.snippets, args.steps, size)))
    if args.dynamics:
        header = ["step", "disparity mean", "its CV", "at the bound", "translation / depth", "true"]
        for name, (video, start, _) in videos.items():
            rows = dynamics(video, start, args.dynamics, max(1, args.dynamics // 10), size=size)
            print(f"\n**{name}**, stage 1 on the video alone\n\n{markdown_table(header, rows)}")


if __name__ == "__main__":
    main()
