"""The ``depthnormal`` command line.

Subcommands (each registers a parser and the function that runs it):

* ``train`` -- train DispNet and PoseExpNet with the two-stage schedule
  (:func:`depthnormal.sfm.train`); every :class:`~depthnormal.sfm.TrainConfig`
  field and every ablation switch of the objective is an option.
* ``evaluate`` -- depth and normal metrics of a checkpoint on the synthetic
  held-out scenes, the KITTI Eigen split, a prepared KITTI validation set or a
  frames folder with ground-truth depth maps.
* ``predict`` -- depth (``.npy`` and a colour PNG) and normals for every frame of a
  folder (:mod:`depthnormal.sfm.predict`).
* ``prepare-kitti`` -- KITTI raw drives to SfMLearner's prepared format.
* ``extract-frames`` -- a video file as a folder of PNG frames (:mod:`depthnormal.sfm.video`).
* ``render`` -- render a synthetic sequence and write a preview panel and the raw arrays::

      depthnormal render --family street --frames 6 --out DIR

  writes ``DIR/panel.png`` (one row per frame: image, inverse depth, normals) and
  ``DIR/sequence.npz`` with ``images (T, 3, H, W)``, ``depth (T, 1, H, W)``,
  ``normals (T, 3, H, W)``, ``labels (T, 1, H, W)``, ``planar (T, 1, H, W)``,
  ``world_to_camera (T, 4, 4)``, ``intrinsics (3, 3)``, ``family`` and ``seed``.

Every subcommand starts by keeping freed memory in the process for reuse
(:func:`~depthnormal.sfm.allocator.keep_freed_memory`: fewer page faults, the same
values). Bad options exit with status 2 and argparse's message; a bad configuration, a
missing or malformed file, an unusable output folder or a missing optional package
stops with one line naming it (status 2), before any work; a diverging run stops
with one line naming the step and the loss term (status 1). ``depthnormal
--version`` prints the version. Under ``torchrun`` only rank 0 prints, except
errors.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch

from depthnormal.sfm.argtypes import non_negative_int, positive_int


def _add_render(subparsers: argparse._SubParsersAction) -> None:
    from depthnormal.synthetic import FAMILIES

    p = subparsers.add_parser(
        "render",
        help="render a synthetic sequence: preview panel and raw arrays",
        description="Render a synthetic sequence with exact depth, normals and poses.",
    )
    p.add_argument("--family", choices=FAMILIES, default="street", help="scene family (default: street)")
    p.add_argument(
        "--frames", type=positive_int, default=6, metavar="N", help="number of frames (default: 6)"
    )
    p.add_argument("--seed", type=non_negative_int, default=0, metavar="N", help="scene seed (default: 0)")
    p.add_argument(
        "--height", type=positive_int, default=128, metavar="N", help="image height (default: 128)"
    )
    p.add_argument("--width", type=positive_int, default=416, metavar="N", help="image width (default: 416)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder (created)")
    p.set_defaults(run=_run_render)


def _run_render(args: argparse.Namespace) -> int:
    from depthnormal.sfm.rundir import check_writable_folder
    from depthnormal.synthetic import render_sequence
    from depthnormal.viz import depth_to_rgb, make_panel, normals_to_rgb, save_png

    check_writable_folder(args.out, "--out")  # before rendering (the PNG encoder needs no Pillow)
    seq = render_sequence(args.family, args.seed, args.frames, args.height, args.width)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    # One color scale of inverse depth for the whole sequence.
    inverse = 1.0 / seq.depth
    lo, hi = (float(torch.quantile(inverse.flatten().double(), q)) for q in (0.02, 0.98))
    tiles = []
    for t in range(len(seq)):
        tiles += [
            seq.images[t],
            depth_to_rgb(seq.depth[t], vmin=lo, vmax=hi),
            normals_to_rgb(seq.normals[t]),
        ]
    save_png(out / "panel.png", make_panel(tiles, columns=3))
    np.savez_compressed(
        out / "sequence.npz",
        images=seq.images.numpy(),
        depth=seq.depth.numpy(),
        normals=seq.normals.numpy(),
        labels=seq.labels.numpy(),
        planar=seq.planar.numpy(),
        world_to_camera=seq.world_to_camera.numpy(),
        intrinsics=seq.intrinsics.numpy(),
        family=np.array(seq.family),
        seed=np.array(seq.seed),
    )
    size = f"{len(seq)} frames, {args.height}x{args.width}"
    print(f"wrote {out / 'panel.png'} and {out / 'sequence.npz'} ({size})")
    return 0


def _registrars() -> tuple[Callable[[argparse._SubParsersAction], None], ...]:
    from depthnormal.sfm.commands import _SUBCOMMANDS

    return (*_SUBCOMMANDS, _add_render)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand.

    Returns:
        The parser.

    Example:
        >>> build_parser().parse_args(["render", "--out", "x", "--frames", "2"]).frames
        2
    """
    from depthnormal import __version__

    parser = argparse.ArgumentParser(
        prog="depthnormal",
        allow_abbrev=False,
        description="depthnormal: self-supervised depth and normals (Yang et al., AAAI 2018).",
    )
    parser.add_argument("--version", action="version", version=f"depthnormal {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in _registrars():
        add(subparsers)
    return parser


#: Options whose value is a list of numbers that may start with a minus sign.
_NUMBER_LISTS = ("--distortion",)


def _attach_number_lists(argv: list[str]) -> list[str]:
    """``["--distortion", "-0.25,0.08,0,0"]`` as ``["--distortion=-0.25,0.08,0,0"]``.

    argparse takes a value starting with ``-`` for a negative number only when it is one
    number, and otherwise for an option; a barrel lens's coefficients start with one.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        following = argv[i + 1] if i + 1 < len(argv) else ""
        if token in _NUMBER_LISTS and re.match(r"-[\d.]", following):
            out.append(f"{token}={following}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Args:
        argv: arguments without the program name (default ``sys.argv[1:]``).

    Returns:
        0 on success. Bad arguments exit with status 2 and a message naming the option.

    Example:
        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     main(["render", "--frames", "1", "--height", "8", "--width", "26", "--out", d])
        ... # doctest: +ELLIPSIS
        wrote ... (1 frames, 8x26)
        0
    """
    from depthnormal.sfm.allocator import keep_freed_memory
    from depthnormal.sfm.commands import _report_error
    from depthnormal.sfm.guard import TrainingDivergedError
    from depthnormal.sfm.preflight import MissingDependencyError

    keep_freed_memory()  # a step reuses the pages of the step before it (glibc; values unchanged)
    parser = build_parser()
    args = parser.parse_args(_attach_number_lists(sys.argv[1:] if argv is None else list(argv)))
    try:
        return args.run(args)
    except (ValueError, FileNotFoundError, MissingDependencyError) as err:
        # Bad configurations, bad files and missing packages stop with one clear line, before work.
        return _report_error(args.command, err)
    except TrainingDivergedError as err:
        return _report_error(args.command, f"training diverged: {err}", status=1)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
