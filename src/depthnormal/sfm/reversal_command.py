"""The ``check-reversal`` subcommand of ``depthnormal``: is a run's depth the right way round?

Slow hand-held footage through a narrow lens barely tells a depth from its reversal
(near and far swapped; :mod:`depthnormal.sfm.reversal`), and a run can learn either.
``depthnormal check-reversal CHECKPOINT`` asks the frames, without ground truth: it
reads the run's frames folder (its configuration's, or ``--data-dir``) at the run's
size, with its intrinsics and lens, drops the frames at rest, takes ``--snippets``
snippets at ``--stride`` spread over the rest, and compares the photometric term of the
run's depth with that of its reversal, each with the poses refitted
(:func:`~depthnormal.sfm.reversal.check_run_reversal`). It prints both and its verdict
and writes them to ``reversal.json`` with the checkpoint's SHA-256.
``depthnormal train --data frames`` runs the same check when it ends
(:func:`check_trained_run`), and ``depthnormal evaluate`` and ``predict`` follow the
verdict recorded beside the checkpoint (:mod:`~depthnormal.sfm.reversal_record`).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

import torch
from torch import Tensor
from torch.utils.data import default_collate

from depthnormal.sfm.argtypes import positive_int
from depthnormal.sfm.reversal import ReversalCheck, check_run_reversal
from depthnormal.sfm.reversal_record import REVERSAL_FILE, write_check

__all__ = [
    "CHECK_DEFAULTS",
    "REVERSAL_FILE",
    "add_check_reversal",
    "check_report",
    "check_run_frames",
    "check_run_snippets",
    "check_snippets",
    "check_trained_run",
]

if TYPE_CHECKING:
    from depthnormal.sfm.restore import RunCheckpoint

#: The check's settings that ``depthnormal train`` uses, and ``check-reversal``'s defaults.
CHECK_DEFAULTS = {"stride": 16, "snippets": 8, "steps": 150}


def check_run_frames(
    checkpoint: str | os.PathLike[str],
    *,
    data_dir: str | os.PathLike[str] | None = None,
    stride: int = CHECK_DEFAULTS["stride"],
    snippets: int = CHECK_DEFAULTS["snippets"],
    steps: int = CHECK_DEFAULTS["steps"],
) -> ReversalCheck:
    """The reversal check of a run on snippets of the frames it trained on.

    Args:
        checkpoint: a ``checkpoint.pt`` of ``depthnormal train``.
        data_dir: the frames folder, for a run whose own folder moved or that trained
            from memory (None: the run's ``data_dir``). Read with the run's intrinsics,
            calibration and lens, or ``calibration.txt`` beside the frames where the run
            has none.
        stride: frames between a snippet's frames (at least 1).
        snippets: snippets scored, spread evenly over the frames kept (at least 1).
        steps: Adam steps of each pose fit (at least 1).

    Returns:
        The :class:`~depthnormal.sfm.reversal.ReversalCheck`; its ``reversed_depth``
        is that of the scored snippets' targets.

    Raises:
        FileNotFoundError: if the checkpoint does not exist.
        ValueError: naming the checkpoint, for a run that did not train on a frames
            folder (without ``data_dir``) or frames too few for ``stride``.

    Example:
        >>> check_run_frames("no/such/checkpoint.pt")
        Traceback (most recent call last):
        ...
        FileNotFoundError: checkpoint not found: no/such/checkpoint.pt
    """
    if steps < 1:
        raise ValueError(f"steps must be at least 1, got {steps}")
    run, batch = check_snippets(checkpoint, data_dir=data_dir, stride=stride, snippets=snippets)
    _, check = check_run_snippets(run, batch, steps=steps)
    return check


def check_snippets(
    checkpoint: str | os.PathLike[str],
    *,
    data_dir: str | os.PathLike[str] | None = None,
    stride: int = CHECK_DEFAULTS["stride"],
    snippets: int = CHECK_DEFAULTS["snippets"],
) -> tuple[RunCheckpoint, dict[str, Tensor]]:
    """The run (with its pose network) and the collated snippets that :func:`check_run_frames` scores.

    The run's frames folder (or ``data_dir``) at the run's size, the frames at rest
    dropped (:data:`~depthnormal.sfm.data.frames.STATIC_THRESHOLD`: they tell no depth
    from another), and ``snippets`` snippets at ``stride`` spread evenly over the rest.
    Arguments and errors as :func:`check_run_frames`'s.

    Example:
        >>> check_snippets("no/such/checkpoint.pt", stride=0)
        Traceback (most recent call last):
        ...
        ValueError: stride must be at least 1, got 0
    """
    from depthnormal.sfm.data.build import run_frame_folder
    from depthnormal.sfm.data.frames import STATIC_THRESHOLD
    from depthnormal.sfm.restore import read_run_checkpoint

    for value, name in ((stride, "stride"), (snippets, "snippets")):
        if value < 1:
            raise ValueError(f"{name} must be at least 1, got {value}")
    run = read_run_checkpoint(checkpoint, resume=False, pose=True)
    config = run.config
    if data_dir is not None:
        config = dataclasses.replace(config, data="frames", data_dir=str(data_dir))
    try:
        frames = run_frame_folder(config, strides=stride, static_threshold=STATIC_THRESHOLD)
    except ValueError as error:
        raise ValueError(f"{checkpoint}: {error}") from None
    picks = torch.linspace(0, len(frames) - 1, min(snippets, len(frames))).round().long().unique()
    return run, default_collate([frames[int(i)] for i in picks])


def check_trained_run(checkpoint: Path) -> Path | None:
    """The check that ends ``depthnormal train --data frames``: run, recorded beside the checkpoint, printed.

    It uses :data:`CHECK_DEFAULTS`. A video too short for their stride is not an error
    of the training, which is done: the run is kept, the check is skipped with a line
    saying so, and is left to ``check-reversal --stride``.

    Returns:
        The record written, or None where the check was skipped.
    """
    started = time.perf_counter()
    try:
        check = check_run_frames(
            checkpoint,
            stride=CHECK_DEFAULTS["stride"],
            snippets=CHECK_DEFAULTS["snippets"],
            steps=CHECK_DEFAULTS["steps"],
        )
    except ValueError as error:
        print(f"reversal check skipped: {error}; depthnormal check-reversal {checkpoint} --stride N runs it")
        return None
    path = write_check(check, checkpoint, checkpoint.parent, data_dir=None, **CHECK_DEFAULTS)
    print(f"reversal check ({time.perf_counter() - started:.0f} s; wrote {path}):")
    print("\n".join(check_report(check)))
    return path


def check_report(check: ReversalCheck) -> list[str]:
    r"""The lines that say what a check found, as ``check-reversal`` and ``train`` print them.

    Example:
        >>> from depthnormal.sfm.reversal import ReversalCheck
        >>> print("\n".join(check_report(ReversalCheck(0.12, 0.1, torch.ones(1, 1, 2, 2)))))
        photometric term, poses refitted: the run's depth 0.1200, its reversal 0.1000
        the reversal explains the frames better: the depth is likely inverted (near and far swapped)
        depthnormal evaluate and predict use it reversed (--as-trained: as trained)
    """
    found = f"the run's depth {check.own:.4f}, its reversal {check.reversed:.4f}"
    lines = [f"photometric term, poses refitted: {found}"]
    if check.prefers_reversal:
        lines += [
            "the reversal explains the frames better: the depth is likely inverted (near and far swapped)",
            "depthnormal evaluate and predict use it reversed (--as-trained: as trained)",
        ]
    else:
        lines.append("the depth explains the frames better than its reversal")
    return lines


def check_run_snippets(
    run: RunCheckpoint, batch: dict[str, Tensor], *, steps: int = 150
) -> tuple[Tensor, ReversalCheck]:
    """:func:`~depthnormal.sfm.reversal.check_run_reversal` of a restored run's networks on a batch.

    Args:
        run: a run read with its pose network (``read_run_checkpoint(..., pose=True)``).
        batch: collated snippets at the run's size: ``"target"`` ``(B, 3, H, W)``,
            ``"sources"`` ``(B, S, 3, H, W)`` and ``"intrinsics"`` ``(B, 3, 3)``, as
            :class:`~depthnormal.sfm.data.frames.FrameFolder` items give them.
        steps: Adam steps of each pose fit (at least 1).

    Returns:
        ``(depth, check)`` as :func:`~depthnormal.sfm.reversal.check_run_reversal` returns them.

    Example:
        >>> import tempfile, pathlib
        >>> from depthnormal.sfm import TrainConfig, build_models, save_checkpoint
        >>> from depthnormal.sfm.restore import read_run_checkpoint
        >>> config = TrainConfig(net_width=0.125)
        >>> disp_net, pose_net = build_models(config)
        >>> state = {"step": 1, "config": config.to_dict(), "disp_net": disp_net.state_dict(),
        ...          "pose_net": pose_net.state_dict()}
        >>> frames = torch.rand(1, 3, 3, 32, 32, generator=torch.Generator().manual_seed(0))
        >>> batch = {"target": frames[:, 1], "sources": frames[:, ::2], "intrinsics": torch.tensor(
        ...     [[[30.0, 0.0, 15.5], [0.0, 30.0, 15.5], [0.0, 0.0, 1.0]]])}
        >>> with tempfile.TemporaryDirectory() as d:
        ...     run = read_run_checkpoint(save_checkpoint(pathlib.Path(d) / "c.pt", state),
        ...                               resume=False, pose=True)
        ...     depth, check = check_run_snippets(run, batch, steps=1)
        >>> depth.shape
        torch.Size([1, 1, 32, 32])
    """
    return check_run_reversal(
        run.depth_network(),
        run.pose_network(),
        batch["target"],
        batch["sources"],
        batch["intrinsics"],
        steps=steps,
    )


def add_check_reversal(subparsers: argparse._SubParsersAction) -> None:
    """Register ``check-reversal`` with the subparsers of ``depthnormal``."""
    p = subparsers.add_parser(
        "check-reversal",
        allow_abbrev=False,
        help="is a run's depth the right way round? (its frames, no ground truth)",
        description=(
            "Compare the photometric term of a frames run's depth with that of its reversal (near and "
            "far swapped), each with the poses refitted, on snippets of the run's frames; print both and "
            f"the verdict and write {REVERSAL_FILE} (beside the checkpoint: depthnormal evaluate and "
            "predict follow it). depthnormal train --data frames runs the same check when it ends."
        ),
    )
    p.add_argument(
        "checkpoint",
        type=Path,
        metavar="CHECKPOINT",
        help="a checkpoint.pt of depthnormal train --data frames",
    )
    p.add_argument(
        "--data-dir",
        type=Path,
        metavar="DIR",
        help="the frames folder (default: the run's); calibration.txt beside it where the run has no "
        "intrinsics",
    )
    for name, text in (
        ("stride", "frames between a snippet's frames"),
        ("snippets", "snippets scored, spread over the video"),
        ("steps", "Adam steps of each pose fit"),
    ):
        default = CHECK_DEFAULTS[name]
        text = f"{text} ({default})"
        p.add_argument(f"--{name}", type=positive_int, default=default, metavar="N", help=text)
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help=f"where {REVERSAL_FILE} goes (default: the checkpoint's folder)",
    )
    p.set_defaults(run=_run_check_reversal)


def _run_check_reversal(args: argparse.Namespace) -> int:
    from depthnormal.sfm.rundir import check_writable_folder

    out: Path = args.out or args.checkpoint.parent
    check_writable_folder(out, "--out")
    settings = {"stride": args.stride, "snippets": args.snippets, "steps": args.steps}
    check = check_run_frames(args.checkpoint, data_dir=args.data_dir, **settings)
    path = write_check(check, args.checkpoint, out, data_dir=args.data_dir, **settings)
    print("\n".join(check_report(check)))
    print(f"wrote {path}")
    return 0
