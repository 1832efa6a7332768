"""The ``train``, ``evaluate`` and ``prepare-kitti`` subcommands of ``depthnormal``.

``train`` exposes every :class:`~depthnormal.sfm.TrainConfig` field as an option
(``--stage1-steps``, ``--net-width``, ...) and every
:class:`~depthnormal.losses.ObjectiveConfig` field as an objective option, so each
ablation row of the paper's Table 1 is one flag: ``--no-depth-normal``,
``--smoothness-alpha 0``, ``--layer-alpha 0``, ``--no-normal-smoothness``. The
options and the choices of the :data:`typing.Literal` fields come from the
dataclasses themselves; the values are checked once, by the dataclasses.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import typing
from pathlib import Path
from typing import Any, Literal

from depthnormal.sfm.checkpoint import load_checkpoint, load_config
from depthnormal.sfm.config import QUICK, RECIPES, TrainConfig
from depthnormal.sfm.data.prepare import ImageFormat

#: The evaluation sets of ``depthnormal evaluate``.
EvaluationData = Literal["synthetic", "kitti-eigen", "kitti-val"]

_RUN, _OBJECTIVE = "train_", "objective_"


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _add_dataclass_options(parser: argparse._ActionsContainer, defaults: Any, prefix: str) -> None:
    """One option per field of the dataclass instance ``defaults`` (its values shown as defaults)."""
    hints = typing.get_type_hints(type(defaults))
    for f in dataclasses.fields(defaults):
        kind = hints[f.name]
        shown = f"(default: {getattr(defaults, f.name)})"
        dest = prefix + f.name
        if kind is bool:
            parser.add_argument(
                _flag(f.name), dest=dest, action=argparse.BooleanOptionalAction, default=None, help=shown
            )
        elif typing.get_origin(kind) is Literal:
            parser.add_argument(
                _flag(f.name), dest=dest, choices=typing.get_args(kind), default=None, help=shown
            )
        else:
            args = typing.get_args(kind)
            base = next((a for a in args if a is not type(None)), kind) if args else kind
            if base in (int, float, str):
                parser.add_argument(_flag(f.name), dest=dest, type=base, default=None, help=shown)


def _add_train(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "train",
        allow_abbrev=False,
        help="train the depth and pose networks (two-stage schedule)",
        description=(
            "Train DispNet and PoseExpNet: the Eq. 7 objective for --stage1-steps, then the full Eq. 9 "
            "objective for --stage2-steps. Defaults run on the built-in synthetic street scenes."
        ),
    )
    start = p.add_mutually_exclusive_group()
    start.add_argument(
        "--recipe",
        choices=sorted(RECIPES),
        default="quick",
        help="the settings to start from: 'quick' (default: width-0.25 networks at 64x208) "
        "or 'paper' (full-width networks at 128x416, the paper's objective and learning rate)",
    )
    start.add_argument("--config", type=Path, help="a run's config.json to start from instead")
    p.add_argument("--resume", type=Path, help="a checkpoint to continue from")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    run = p.add_argument_group("run options (TrainConfig; defaults of the quick recipe)")
    _add_dataclass_options(run, QUICK, _RUN)
    objective = p.add_argument_group(
        "objective options (ObjectiveConfig; the Table 1 switches)",
        "Defaults of the quick recipe; --recipe paper uses ObjectiveConfig's own, the paper's.",
    )
    _add_dataclass_options(objective, QUICK.objective, _OBJECTIVE)
    p.set_defaults(run=_run_train)


def _config_from_args(args: argparse.Namespace) -> TrainConfig:
    """The configuration of parsed ``train`` arguments: a recipe or a config.json, then the options."""
    base = load_config(args.config) if args.config is not None else RECIPES[args.recipe]
    given = {k: v for k, v in vars(args).items() if v is not None}
    run = {k.removeprefix(_RUN): v for k, v in given.items() if k.startswith(_RUN)}
    objective = {k.removeprefix(_OBJECTIVE): v for k, v in given.items() if k.startswith(_OBJECTIVE)}
    return dataclasses.replace(base, **run, objective=dataclasses.replace(base.objective, **objective))


def _run_train(args: argparse.Namespace) -> int:
    from depthnormal.sfm.evaluate import metrics_table
    from depthnormal.sfm.trainer import train

    config = _config_from_args(args)
    result = train(config, resume=args.resume, progress=not args.no_progress)
    print(f"trained {result.steps} steps in {result.seconds / 60:.1f} min; checkpoint: {result.checkpoint}")
    if result.stopped_early:
        print(f"stopped early: the {config.max_minutes}-minute budget was used up")
    if result.validation:
        print(metrics_table({"validation": result.validation}))
    return 0


def _add_evaluate(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "evaluate",
        allow_abbrev=False,
        help="depth and normal metrics of a checkpoint",
        description=(
            "Evaluate a checkpoint's depth network: KITTI-protocol depth metrics (median scaling, "
            "80 m cap, Eigen crop on KITTI) and normal metrics. Writes metrics.json and metrics.md."
        ),
    )
    p.add_argument("checkpoint", type=Path)
    p.add_argument("--data", choices=typing.get_args(EvaluationData), default="synthetic")
    p.add_argument("--data-dir", type=Path, help="KITTI raw root (kitti-eigen) or prepared root (kitti-val)")
    p.add_argument("--file-list", type=Path, help="Eigen test file list (kitti-eigen)")
    p.add_argument("--scenes", type=int, default=16, help="held-out synthetic scenes (default: 16)")
    p.add_argument("--no-baseline", action="store_true", help="skip the constant train-set-mean baseline")
    p.add_argument("--batch-size", type=int, default=4)
    p.add_argument("--out", type=Path, help="output folder (default: the checkpoint's folder)")
    p.set_defaults(run=_run_evaluate)


def _run_evaluate(args: argparse.Namespace) -> int:
    from depthnormal.sfm.data import KittiEigenTest, KittiPreparedEvaluation
    from depthnormal.sfm.evaluate import (
        constant_predictor,
        evaluate_dataset,
        evaluate_predictor,
        metrics_table,
        write_results,
    )
    from depthnormal.sfm.models import DispNet

    state = load_checkpoint(args.checkpoint)
    config = TrainConfig.from_dict(state["config"])
    disp_net = DispNet(width=config.net_width)
    disp_net.load_state_dict(state["disp_net"])
    disp_net.eval()
    size = (config.height, config.width)
    options: dict[str, Any] = {"batch_size": args.batch_size}
    info: dict[str, Any] = {"checkpoint": str(args.checkpoint), "step": state["step"], "data": args.data}
    if args.data == "synthetic":
        from depthnormal.synthetic import SyntheticEvaluation

        dataset = SyntheticEvaluation(args.scenes, 1, *size, families=config.families, base_seed=config.seed)
        info.update(scenes=args.scenes, family=config.family, size=f"{size[0]}x{size[1]}")
    elif args.data == "kitti-eigen":
        if args.data_dir is None or args.file_list is None:
            raise ValueError("--data kitti-eigen needs --data-dir (KITTI raw root) and --file-list")
        dataset = KittiEigenTest(args.data_dir, args.file_list)
        options.update(crop="eigen", max_depth=80.0, input_size=size)
        info.update(crop="eigen", max_depth=80.0)
    else:
        if args.data_dir is None:
            raise ValueError("--data kitti-val needs --data-dir (the prepared root)")
        dataset = KittiPreparedEvaluation(args.data_dir, "val", config.sequence_length)
        options.update(max_depth=80.0, input_size=size)
    rows = {"model": evaluate_dataset(disp_net, dataset, **options)}
    if not args.no_baseline:
        mean = _train_mean_depth(config) if args.data == "synthetic" else 10.0
        options.pop("input_size", None)
        rows["constant (train-set mean)"] = evaluate_predictor(constant_predictor(mean), dataset, **options)
        info["train_mean_depth"] = round(mean, 4)
    out = args.out or args.checkpoint.parent
    json_path, md_path = write_results(out / f"eval_{args.data}", rows, info)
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


def _add_prepare_kitti(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "prepare-kitti",
        allow_abbrev=False,
        help="convert KITTI raw drives into SfMLearner's prepared format",
        description=(
            "Write 3-frame strips, cam.txt intrinsics rescaled to the output size, train.txt and "
            "val.txt (with Velodyne ground truth for validation), leaving out the Eigen test scenes "
            "and static frames."
        ),
    )
    p.add_argument("raw_dir", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--height", type=int, default=128)
    p.add_argument("--width", type=int, default=416)
    p.add_argument("--sequence-length", type=int, default=3)
    p.add_argument("--cameras", type=int, nargs="+", default=[2, 3])
    p.add_argument("--min-speed", type=float, default=1.0, help="static below this speed in m/s (default 1)")
    p.add_argument("--val-fraction", type=float, default=0.1)
    p.add_argument("--image-format", choices=typing.get_args(ImageFormat), default="jpg")
    p.set_defaults(run=_run_prepare_kitti)


def _run_prepare_kitti(args: argparse.Namespace) -> int:
    from depthnormal.sfm.data import prepare_kitti

    summary = prepare_kitti(
        args.raw_dir,
        args.out,
        height=args.height,
        width=args.width,
        sequence_length=args.sequence_length,
        cameras=tuple(args.cameras),
        min_speed=args.min_speed,
        val_fraction=args.val_fraction,
        image_format=args.image_format,
    )
    print(
        f"wrote {summary.train} training and {summary.val} validation snippets in "
        f"{len(summary.folders)} folders; left out {len(summary.skipped_test_drives)} Eigen test drives "
        f"and {summary.skipped_static} static frames"
    )
    return 0


# The registrars of the subcommands above, in help order.
_SUBCOMMANDS = (_add_train, _add_evaluate, _add_prepare_kitti)


def _report_error(command: str, err: Exception) -> int:
    """Print a one-line error for ``command`` and return the exit status 2."""
    print(f"depthnormal {command}: error: {err}", file=sys.stderr)
    return 2
