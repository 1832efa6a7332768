"""The record of a run's reversal check, and which way round ``evaluate`` and ``predict`` use its depth.

``depthnormal check-reversal`` and the end of ``depthnormal train --data frames``
(:mod:`~depthnormal.sfm.reversal_command`) write what the check found to
``reversal.json`` beside the checkpoint, with the checkpoint's SHA-256
(:func:`write_check`). ``depthnormal evaluate`` and ``depthnormal predict`` follow it
(:func:`depth_orientation`): where the reversal won, they use the network's depth
reversed (:class:`~depthnormal.sfm.reversal.ReversedDepthNetwork`) and say so. A record
of another checkpoint (the run trained on after its check) is ignored, with a note.
``--reverse-depth`` reverses whatever was recorded, ``--as-trained`` never does
(:func:`add_orientation_options`).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from torch import nn

    from depthnormal.sfm.restore import RunCheckpoint
    from depthnormal.sfm.reversal import ReversalCheck

#: The name of the check's record, written beside the checkpoint unless ``--out`` says where.
REVERSAL_FILE = "reversal.json"


def write_check(
    check: ReversalCheck,
    checkpoint: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    data_dir: str | os.PathLike[str] | None,
    stride: int,
    snippets: int,
    steps: int,
) -> Path:
    """Write a check of ``checkpoint`` to ``out/reversal.json`` with the checkpoint's SHA-256.

    The digest is what :func:`depth_orientation` matches a record to its checkpoint by:
    a run that trained on after its check has another.

    Returns:
        The path written.
    """
    record = {
        "checkpoint": str(checkpoint),
        "checkpoint_sha256": checkpoint_digest(checkpoint),
        "data_dir": None if data_dir is None else str(data_dir),
        "stride": stride,
        "snippets": snippets,
        "steps": steps,
        "own": check.own,
        "reversed": check.reversed,
        "prefers_reversal": check.prefers_reversal,
    }
    path = Path(out) / REVERSAL_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2) + "\n")
    return path


def checkpoint_digest(checkpoint: str | os.PathLike[str]) -> str:
    """The SHA-256 of a checkpoint file, hexadecimal."""
    digest = hashlib.sha256()
    with open(checkpoint, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@dataclasses.dataclass(frozen=True)
class DepthOrientation:
    """Which way round ``evaluate`` and ``predict`` use a run's depth, and why.

    Attributes:
        reverse: whether the network's depth is reversed
            (:class:`~depthnormal.sfm.reversal.ReversedDepthNetwork`).
        decided_by: the option or the check's record that decided (empty where neither
            did: no record, or one of another checkpoint).
        note: one line for the output (empty where there is nothing to say).
    """

    reverse: bool
    decided_by: str
    note: str

    def describe(self) -> str:
        """What ``metrics.json`` records as ``info.depth`` (empty where nothing decided).

        Example:
            >>> DepthOrientation(True, "--reverse-depth", "").describe()
            "reversed about each image's median inverse depth (--reverse-depth)"
        """
        if not self.decided_by:
            return ""
        how = "reversed about each image's median inverse depth" if self.reverse else "as trained"
        return f"{how} ({self.decided_by})"


def depth_orientation(
    checkpoint: str | os.PathLike[str],
    *,
    reverse_depth: bool = False,
    as_trained: bool = False,
    frames_run: bool = True,
) -> DepthOrientation:
    """Whether to reverse a run's depth: the options given, else the check recorded beside its checkpoint.

    ``reverse_depth`` and ``as_trained`` decide outright. Without either, the
    ``reversal.json`` in the checkpoint's folder decides when its ``checkpoint_sha256``
    is this checkpoint's; a record of another checkpoint, or one without a digest, is
    ignored (the depth is used as trained) and the note says so. With no record, a
    frames run (``frames_run``) is used as trained with a note pointing to the check.

    Args:
        checkpoint: a ``checkpoint.pt`` of ``depthnormal train``.
        reverse_depth: reverse the depth, whatever was recorded.
        as_trained: never reverse it.
        frames_run: whether the run trained on a frames folder (only those are checked).

    Raises:
        ValueError: for both ``reverse_depth`` and ``as_trained``, or a record that is not
            the JSON ``check-reversal`` writes (naming its path).

    Example:
        >>> depth_orientation("run/checkpoint.pt", reverse_depth=True).note
        "the model's depth reversed (--reverse-depth)"
        >>> depth_orientation("run/checkpoint.pt", frames_run=False)
        DepthOrientation(reverse=False, decided_by='', note='')
    """
    if reverse_depth and as_trained:
        raise ValueError("give --reverse-depth or --as-trained, not both")
    if reverse_depth:
        return DepthOrientation(True, "--reverse-depth", "the model's depth reversed (--reverse-depth)")
    if as_trained:
        return DepthOrientation(False, "--as-trained", "")
    path = Path(checkpoint).parent / REVERSAL_FILE
    if not path.is_file():
        hint = f"no reversal check beside the checkpoint: depthnormal check-reversal {checkpoint} runs one"
        return DepthOrientation(False, "", hint if frames_run else "")
    try:
        record = json.loads(path.read_text())
        prefers_reversal = bool(record["prefers_reversal"])
        digest = record.get("checkpoint_sha256")
    except (ValueError, KeyError, TypeError, AttributeError) as error:
        raise ValueError(f"{path} is not a reversal check's record ({error!r})") from None
    if digest != checkpoint_digest(checkpoint):
        note = (
            f"{path} checked another checkpoint: ignored, the depth is used as trained "
            f"(depthnormal check-reversal {checkpoint} checks this one)"
        )
        return DepthOrientation(False, "", note)
    decided_by = f"the run's reversal check, {path}"
    if prefers_reversal:
        note = f"the model's depth reversed: the run's reversal check prefers it ({path}; --as-trained: not)"
        return DepthOrientation(True, decided_by, note)
    kept = "the model's depth as trained: the run's reversal check kept it"
    return DepthOrientation(False, decided_by, kept)


def oriented_depth_network(
    args: argparse.Namespace, run: RunCheckpoint
) -> tuple[nn.Module, DepthOrientation]:
    """The run's depth network the way round :func:`depth_orientation` says, and that orientation.

    Args:
        args: parsed options of a subcommand with :func:`add_orientation_options` and a
            ``checkpoint``.
        run: that checkpoint, restored.

    Returns:
        ``(disp_net, orientation)``: the network, wrapped in
        :class:`~depthnormal.sfm.reversal.ReversedDepthNetwork` where the depth is reversed.
    """
    orientation = depth_orientation(
        args.checkpoint,
        reverse_depth=args.reverse_depth,
        as_trained=args.as_trained,
        frames_run=run.config.data == "frames",
    )
    disp_net: nn.Module = run.depth_network()
    if orientation.reverse:
        from depthnormal.sfm.reversal import ReversedDepthNetwork

        disp_net = ReversedDepthNetwork(disp_net)
    return disp_net, orientation


def add_orientation_options(parser: argparse.ArgumentParser, verb: str) -> None:
    """``--reverse-depth`` and ``--as-trained`` of a subcommand that does ``verb`` to the network's depth."""
    which = parser.add_mutually_exclusive_group()
    which.add_argument(
        "--reverse-depth",
        action="store_true",
        help=f"{verb} the network's depth reversed, near and far swapped about each image's median inverse "
        f"depth (default: as the run's reversal check, {REVERSAL_FILE} beside the checkpoint, says)",
    )
    which.add_argument(
        "--as-trained",
        action="store_true",
        help=f"{verb} the network's depth as trained, whatever the run's reversal check says",
    )
