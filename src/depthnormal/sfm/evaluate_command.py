"""The ``evaluate`` subcommand of ``depthnormal``: depth and normal metrics of a checkpoint.

Options that do not apply to ``--data`` are errors (``--scenes`` on KITTI, ``--crop``
or ``--data-dir`` on the synthetic scenes, ``--file-list`` off the Eigen split,
``--depth-dir`` off frames). ``--data frames`` evaluates on your own video: a frames
folder and a folder of ground-truth depth maps matched by file stem
(:class:`~depthnormal.sfm.data.frames_eval.FrameFolderEvaluation`), at the frames'
resolution, median-scaled, without a crop. On
KITTI the crop is named unambiguously (:data:`~depthnormal.sfm.evaluate.KITTI_CROPS`):
``garg`` by default on ``kitti-eigen``, as published Eigen-split tables use it.
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from pathlib import Path
from typing import Any, Literal

from torch.utils.data import Dataset

from depthnormal.sfm.argtypes import depth_meters, positive_int
from depthnormal.sfm.config import TrainConfig
from depthnormal.sfm.evaluate import KITTI_CROP_HELP, KITTI_CROPS
from depthnormal.sfm.lens import parse_distortion
from depthnormal.sfm.preflight import require_pillow
from depthnormal.sfm.reversal_record import add_orientation_options, oriented_depth_network

#: The evaluation sets of ``depthnormal evaluate``.
EvaluationData = Literal["synthetic", "kitti-eigen", "kitti-val", "frames"]

_SCENES = 16


def _positive_float(text: str) -> float:
    """A finite number > 0 (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite positive number, got {text}")
    return value


def add_evaluate(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evaluate`` with the subparsers of ``depthnormal``."""
    crops = "; ".join(f"{name}: {text}" for name, text in KITTI_CROP_HELP.items())
    p = subparsers.add_parser(
        "evaluate",
        allow_abbrev=False,
        help="depth and normal metrics of a checkpoint",
        description=(
            "Evaluate a checkpoint's depth network: KITTI-protocol depth metrics (median scaling, "
            "depth cap, and on KITTI Eigen the Garg crop) and normal metrics, with a constant-depth "
            "baseline. Writes metrics.json and metrics.md."
        ),
    )
    p.add_argument("checkpoint", type=Path, metavar="CHECKPOINT", help="a checkpoint.pt of depthnormal train")
    p.add_argument(
        "--data",
        choices=typing.get_args(EvaluationData),
        default="synthetic",
        help="held-out synthetic scenes, the KITTI Eigen test split (kitti-eigen: --data-dir, --file-list), "
        "the validation snippets of a prepared KITTI root (kitti-val: --data-dir) or a folder of video "
        "frames with ground-truth depth maps (frames: --data-dir, --depth-dir) (default: synthetic)",
    )
    p.add_argument(
        "--data-dir",
        type=Path,
        metavar="DIR",
        help="KITTI raw root (kitti-eigen), prepared root (kitti-val) or frames folder (frames)",
    )
    p.add_argument(
        "--depth-dir",
        type=Path,
        metavar="DIR",
        help="ground-truth depth maps matched to the frames by file stem: .npy in meters or 16-bit PNG "
        "(--depth-scale); 0 marks no depth (frames)",
    )
    p.add_argument(
        "--depth-scale",
        type=_positive_float,
        metavar="S",
        help="16-bit PNG depth maps hold depth * S (1000: millimeters) (frames)",
    )
    p.add_argument(
        "--intrinsics",
        metavar="INTRINSICS",
        help="the camera as fx,fy,cx,cy at the frames' resolution (frames; default: calibration.txt beside "
        "the frames)",
    )
    p.add_argument(
        "--calibration",
        type=Path,
        metavar="FILE",
        help="a calibration file instead: fx fy cx cy, or the 9 entries of K (frames)",
    )
    p.add_argument(
        "--distortion",
        metavar="COEFFICIENTS",
        help="the lens's distortion (OpenCV's order): frames and depth maps are undistorted alike and "
        "scored in the undistorted view (frames)",
    )
    p.add_argument(
        "--file-list",
        type=Path,
        metavar="FILE",
        help="the Eigen test file list, test_files_eigen.txt (kitti-eigen)",
    )
    p.add_argument(
        "--crop",
        choices=tuple(KITTI_CROPS),
        help=f"the evaluation crop on KITTI (default: garg on kitti-eigen, none on kitti-val). {crops}. "
        "monodepth2 calls the garg crop its 'eigen' split",
    )
    p.add_argument(
        "--min-depth",
        type=depth_meters,
        default=1e-3,
        metavar="M",
        help="ignore ground truth at or below (default: 0.001)",
    )
    p.add_argument(
        "--max-depth",
        type=depth_meters,
        default=80.0,
        metavar="M",
        help="the depth cap in meters (default: 80)",
    )
    p.add_argument(
        "--scenes",
        type=positive_int,
        metavar="N",
        help=f"held-out synthetic scenes (synthetic; default: {_SCENES})",
    )
    p.add_argument("--no-baseline", action="store_true", help="skip the constant-depth baseline row")
    add_orientation_options(p, "score")
    p.add_argument(
        "--batch-size", type=positive_int, default=4, metavar="N", help="images per batch (default: 4)"
    )
    p.add_argument(
        "--out", type=Path, metavar="DIR", help="where eval_<data>/ goes (default: the checkpoint's folder)"
    )
    p.set_defaults(run=_run_evaluate)


def _check_evaluate_options(args: argparse.Namespace) -> None:
    """``ValueError`` for an option that does not apply to ``--data``, or a missing one."""
    data = args.data
    wrong = []
    if args.scenes is not None and data != "synthetic":
        wrong.append(("--scenes", "--data synthetic"))
    if args.crop is not None and data == "synthetic":
        wrong.append(("--crop", "--data kitti-eigen and kitti-val"))
    if args.data_dir is not None and data == "synthetic":
        wrong.append(("--data-dir", "--data kitti-eigen and kitti-val, and to --data frames"))
    for option in ("depth_dir", "depth_scale", "intrinsics", "calibration", "distortion"):
        if getattr(args, option) is not None and data != "frames":
            wrong.append(("--" + option.replace("_", "-"), "--data frames"))
    if args.file_list is not None and data != "kitti-eigen":
        wrong.append(("--file-list", "--data kitti-eigen"))
    if wrong:
        option, applies = wrong[0]
        raise ValueError(f"{option} applies only to {applies}, not --data {data}")
    if data == "kitti-eigen" and (args.data_dir is None or args.file_list is None):
        raise ValueError("--data kitti-eigen needs --data-dir (KITTI raw root) and --file-list")
    if data == "kitti-val" and args.data_dir is None:
        raise ValueError("--data kitti-val needs --data-dir (the prepared root)")
    if data == "frames" and (args.data_dir is None or args.depth_dir is None):
        raise ValueError(
            "--data frames needs --data-dir (the frames) and --depth-dir (their ground-truth depth)"
        )
    if args.intrinsics is not None and args.calibration is not None:
        raise ValueError("give --intrinsics or --calibration, not both")
    if args.distortion is not None:
        parse_distortion(args.distortion)
    if not args.min_depth < args.max_depth:
        raise ValueError(f"--min-depth must be below --max-depth, got {args.min_depth} and {args.max_depth}")


def _run_evaluate(args: argparse.Namespace) -> int:
    from depthnormal.sfm.data import KittiEigenTest, KittiPreparedEvaluation
    from depthnormal.sfm.evaluate import (
        constant_predictor,
        evaluate_dataset,
        evaluate_predictor,
        metrics_table,
        write_results,
    )
    from depthnormal.sfm.restore import read_run_checkpoint
    from depthnormal.sfm.rundir import check_writable_folder

    _check_evaluate_options(args)
    if args.data != "synthetic":
        require_pillow(f"evaluating on --data {args.data}")
    restored = read_run_checkpoint(args.checkpoint, resume=False)
    out = (args.out or args.checkpoint.parent) / f"eval_{args.data}"
    check_writable_folder(out, "--out")
    config = restored.config
    disp_net, orientation = oriented_depth_network(args, restored)
    size = (config.height, config.width)
    options: dict[str, Any] = {
        "batch_size": args.batch_size,
        "min_depth": args.min_depth,
        "max_depth": args.max_depth,
    }
    info: dict[str, Any] = {"checkpoint": str(args.checkpoint), "step": restored.step, "data": args.data}
    info.update(min_depth=args.min_depth, max_depth=args.max_depth)
    if orientation.describe():
        info["depth"] = orientation.describe()
    dataset: Dataset
    if args.data == "synthetic":
        from depthnormal.synthetic import SyntheticEvaluation

        scenes = args.scenes or _SCENES
        dataset = SyntheticEvaluation(scenes, 1, *size, families=config.families, base_seed=config.seed)
        info.update(scenes=scenes, family=config.family, size=f"{size[0]}x{size[1]}")
    elif args.data == "frames":
        from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation

        dataset = FrameFolderEvaluation(
            args.data_dir,
            args.depth_dir,
            args.intrinsics,
            calibration=args.calibration,
            distortion=args.distortion,
            depth_scale=args.depth_scale,
        )
        options.update(input_size=size)
        info.update(data_dir=str(args.data_dir), depth_dir=str(args.depth_dir), images=len(dataset))
        if args.depth_scale is not None:
            info["depth_scale"] = args.depth_scale
        if args.distortion is not None:
            info["distortion"] = args.distortion
    else:
        crop = args.crop or ("garg" if args.data == "kitti-eigen" else "none")
        if args.data == "kitti-eigen":
            dataset = KittiEigenTest(args.data_dir, args.file_list)
        else:
            dataset = KittiPreparedEvaluation(args.data_dir, "val", config.sequence_length)
        options.update(crop=KITTI_CROPS[crop], input_size=size)
        info.update(crop=f"{crop}: {KITTI_CROP_HELP[crop]}")
    rows = {"model": evaluate_dataset(disp_net, dataset, **options)}
    if not args.no_baseline:
        options.pop("input_size", None)
        if args.data == "synthetic" and config.data == "synthetic":
            mean = _train_mean_depth(config)
            info["train_mean_depth"] = round(mean, 4)
            rows["constant (train-set mean)"] = evaluate_predictor(
                constant_predictor(mean), dataset, **options
            )
        else:  # no training-set ground truth to average; under median scaling any constant scores the same
            info["baseline"] = "one constant depth, median-scaled (every constant scores the same)"
            rows["constant (median-scaled)"] = evaluate_predictor(constant_predictor(1.0), dataset, **options)
    json_path, md_path = write_results(out, rows, info)
    if orientation.note:
        print(orientation.note)
    print(metrics_table(rows))
    print(f"wrote {json_path} and {md_path}")
    return 0


def _train_mean_depth(config: TrainConfig) -> float:
    """Mean ground-truth depth of the run's synthetic training frames."""
    from depthnormal.sfm.data import build_datasets

    train_set, _ = build_datasets(dataclasses.replace(config, val_sequences=0))
    total, count = 0.0, 0
    for seq in train_set.sequences:  # type: ignore[attr-defined]
        total += float(seq.depth.double().sum())
        count += seq.depth.numel()
    return total / count
