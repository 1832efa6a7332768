r"""Turn an inverted run round in training: distil its reversed depth, then fine-tune.

``depthnormal check-reversal`` tells a run that learned near and far swapped, and
``--reverse-depth`` then reverses its output; the network itself stays in the wrong
branch. This script asks whether training can do better. For a run trained on a frames
folder it

1. distils :class:`~depthnormal.sfm.reversal.ReversedDepthNetwork` of the run's depth
   network into a copy of that network (``--distil-steps`` Adam steps on the targets of
   the run's own snippets; L1 between the log disparities at every scale), beside a
   fresh pose network: the run's poses belong to the other branch. With
   ``--pose-warmup N`` the pose network first trains alone for N steps on the
   distilled depth (the photometric term of the check), so that fine-tuning does not
   start from random poses;
2. trains from there (``init_from``) with the run's own configuration, at its budget
   unless ``--stage1-steps`` / ``--stage2-steps`` say otherwise;

and scores, on every frame of the training and held-out videos that
``frames_study --export-only`` wrote (``--videos``), the run as it is, its reversal,
the distilled network and the fine-tuned one (Abs Rel and depth order :math:`\rho`,
median-scaled as ``depthnormal evaluate`` scores them), with the reversal check of the
fine-tuned run. The control, the same budget trained from the run's own weights (its
branch kept), and that run reversed, say what the extra training alone gives.

Usage::

    python -m benchmarks.frames_study --scene motorcycle --seed 0 --out m0 --export-only
    depthnormal train --data frames --data-dir m0/train_video/frames ... --out-dir m0/run
    python -m benchmarks.reversed_fine_tune m0/run/checkpoint.pt --videos m0 --out m0/turned
    python -m benchmarks.reversed_fine_tune m0/run/checkpoint.pt --videos m0 --out m0/warm --pose-warmup 300
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import time
from collections.abc import Iterator
from pathlib import Path
from typing import cast

import torch
from torch import Tensor, nn
from torch.utils.data import DataLoader, Dataset

from benchmarks.harness import machine, markdown_table
from depthnormal.geometry.pose import pose_vec_to_matrix
from depthnormal.losses.objective import DepthNormalLoss
from depthnormal.sfm import build_models, save_checkpoint, train
from depthnormal.sfm.data.build import run_frame_folder
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.evaluate import evaluate_dataset
from depthnormal.sfm.models import disparity_to_depth
from depthnormal.sfm.restore import RunCheckpoint, read_run_checkpoint
from depthnormal.sfm.reversal import REVERSAL_PHOTOMETRIC, ReversedDepthNetwork
from depthnormal.sfm.reversal_command import check_run_frames


def distil_reversal(
    run: RunCheckpoint, steps: int, *, lr: float = 1e-3, batch_size: int = 4, seed: int = 0
) -> tuple[nn.Module, list[float]]:
    """A copy of the run's depth network trained to predict its reversed depth.

    Returns:
        The network (eval mode) and the distillation loss of every step.
    """
    teacher = ReversedDepthNetwork(run.depth_network()).eval()
    student = copy.deepcopy(teacher.disp_net).train()
    optimizer = torch.optim.Adam(student.parameters(), lr=lr)
    losses: list[float] = []
    for batch in snippet_batches(run, steps, batch_size, seed):
        image = batch["target"]
        with torch.no_grad():
            wanted = [d.log() for d in teacher(image)]
        loss = sum(
            ((d.log() - w).abs().mean() for d, w in zip(student(image), wanted, strict=True)),
            torch.zeros(()),
        )
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
    return student.eval(), losses


def warm_pose(
    run: RunCheckpoint,
    disp_net: nn.Module,
    steps: int,
    *,
    lr: float = 1e-3,
    batch_size: int = 4,
    seed: int = 0,
) -> tuple[nn.Module, list[float]]:
    """A fresh pose network trained alone (``steps`` Adam steps) on ``disp_net``'s depth of the snippets.

    The depth is over its per-image mean, as training with ``normalize_depth`` sees it; the
    loss is the check's photometric term (:data:`~depthnormal.sfm.reversal.REVERSAL_PHOTOMETRIC`).
    """
    _, pose_net = build_models(run.config)
    objective = DepthNormalLoss(REVERSAL_PHOTOMETRIC)
    optimizer = torch.optim.Adam(pose_net.parameters(), lr=lr)
    disp_net.eval()
    pose_net.train()
    losses: list[float] = []
    for batch in snippet_batches(run, steps, batch_size, seed=1):
        target, sources = batch["target"], batch["sources"]
        with torch.no_grad():
            depth = disparity_to_depth(disp_net(target)[0])
            depth = depth / depth.mean(dim=(-2, -1), keepdim=True)
        pose_vec, _ = pose_net(target, sources)
        poses = pose_vec_to_matrix(pose_vec, "euler")
        _, terms = objective(target, sources, [depth], poses, batch["intrinsics"])
        optimizer.zero_grad()
        terms["photometric"].backward()
        optimizer.step()
        losses.append(float(terms["photometric"].detach()))
    return pose_net, losses


def snippet_batches(
    run: RunCheckpoint, steps: int, batch_size: int, seed: int
) -> Iterator[dict[str, Tensor]]:
    """``steps`` shuffled batches of the run's own snippets."""
    loader = DataLoader(
        cast(Dataset, run_frame_folder(run.config)),
        batch_size=batch_size,
        shuffle=True,
        drop_last=True,
        generator=torch.Generator().manual_seed(seed),
    )
    done = 0
    while done < steps:
        for batch in loader:
            yield batch
            done += 1
            if done == steps:
                return


def turned_checkpoint(
    run: RunCheckpoint, disp_net: nn.Module, path: Path, pose_net: nn.Module | None = None
) -> Path:
    """A checkpoint of the run's configuration: ``disp_net`` beside ``pose_net`` (default: a fresh one)."""
    if pose_net is None:
        _, pose_net = build_models(run.config)
    state = {
        "step": 0,
        "config": run.config.to_dict(),
        "disp_net": disp_net.state_dict(),
        "pose_net": pose_net.state_dict(),
    }
    return save_checkpoint(path, state)


def score(disp_net: nn.Module, videos: Path, size: tuple[int, int]) -> list[str]:
    """Abs Rel and rho on the training and held-out videos under ``videos``."""
    cells = []
    for video in ("train_video", "test_video"):
        evaluation = FrameFolderEvaluation(videos / video / "frames", videos / video / "depth")
        metrics = evaluate_dataset(disp_net.eval(), evaluation, input_size=size)
        cells += [f"{metrics['abs_rel']:.3f}", f"{metrics['depth_order']:+.2f}"]
    return cells


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint", type=Path, help="a checkpoint.pt of depthnormal train --data frames")
    parser.add_argument("--videos", type=Path, required=True, help="frames_study --export-only --out folder")
    parser.add_argument("--out", type=Path, required=True, help="where the distilled and fine-tuned runs go")
    parser.add_argument("--distil-steps", type=int, default=300, help="distillation steps")
    parser.add_argument("--check-stride", type=int, default=16, help="stride of the check's snippets")
    parser.add_argument("--pose-warmup", type=int, default=0, help="pose-only steps on the distilled depth")
    parser.add_argument("--seed", type=int, default=None, help="the fine-tuning's seed (default: the run's)")
    parser.add_argument(
        "--prior-sequences", type=int, default=None, help="the prior's sequences (default: the run's)"
    )
    for stage in (1, 2):
        parser.add_argument(f"--stage{stage}-steps", type=int, default=None, help="default: the run's")
    args = parser.parse_args(argv)
    run = read_run_checkpoint(args.checkpoint, resume=False, pose=True)
    config = run.config
    size = (config.height, config.width)
    started = time.perf_counter()
    student, losses = distil_reversal(run, args.distil_steps)
    distilled = time.perf_counter() - started
    pose_net, pose_losses = warm_pose(run, student, args.pose_warmup) if args.pose_warmup else (None, [])
    init = turned_checkpoint(run, student, args.out / "distilled" / "checkpoint.pt", pose_net)
    prior = config.prior_sequences if args.prior_sequences is None else args.prior_sequences
    fine = dataclasses.replace(
        config,
        init_from=str(init),
        out_dir=str(args.out / "fine_tuned"),
        stage1_steps=config.stage1_steps if args.stage1_steps is None else args.stage1_steps,
        stage2_steps=config.stage2_steps if args.stage2_steps is None else args.stage2_steps,
        seed=config.seed if args.seed is None else args.seed,
        prior_sequences=prior,
        prior_scenes=config.prior_scenes if prior else "street",  # the default, which needs no sequences
    )
    result = train(fine, progress=False, overwrite=True)
    check = check_run_frames(args.out / "fine_tuned" / "checkpoint.pt", stride=args.check_stride)
    kept = dataclasses.replace(fine, init_from=str(args.checkpoint), out_dir=str(args.out / "continued"))
    control = train(kept, progress=False, overwrite=True)
    networks: list[tuple[str, nn.Module]] = [
        ("the run", run.depth_network()),
        ("its reversal (--reverse-depth)", ReversedDepthNetwork(run.depth_network())),
        (f"distilled ({args.distil_steps} steps)", student),
        (f"fine-tuned ({fine.stage1_steps} + {fine.stage2_steps} steps)", result.disp_net),
        ("control: the run trained on as long", control.disp_net),
        ("control, reversed", ReversedDepthNetwork(control.disp_net)),
    ]
    print(f"{machine()}; {args.checkpoint}")
    print(
        f"distillation: {distilled:.0f} s, loss {_mean(losses[:20]):.4f} over the first 20 steps, "
        f"{_mean(losses[-20:]):.4f} over the last 20; pose warm-up {len(pose_losses)} steps, "
        f"photometric {_mean(pose_losses[:20]):.4f} -> {_mean(pose_losses[-20:]):.4f}; "
        f"fine-tuning {result.seconds:.0f} s; "
        f"the fine-tuned run's check: own {check.own:.4f}, reversal {check.reversed:.4f}\n"
    )
    header = ["depth", "training video: Abs Rel", "ρ", "held out: Abs Rel", "ρ"]
    print(markdown_table(header, [[name, *score(net, args.videos, size)] for name, net in networks]))


def _mean(values: list[float]) -> float:
    return sum(values) / max(1, len(values))


if __name__ == "__main__":
    main()
