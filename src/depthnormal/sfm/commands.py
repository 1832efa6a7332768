"""The ``train``, ``evaluate``, ``predict`` and ``prepare-kitti`` subcommands of ``depthnormal``.

``train`` exposes every :class:`~depthnormal.sfm.TrainConfig` field as an option
(``--stage1-steps``, ``--net-width``, ...) and every
:class:`~depthnormal.losses.ObjectiveConfig` field as an objective option, so each
ablation row of the paper's Table 1 is one flag: ``--no-depth-normal``,
``--smoothness-alpha 0``, ``--layer-alpha 0``, ``--no-normal-smoothness``. The
options, their help (the dataclasses' attribute documentation) and the choices of
the :data:`typing.Literal` fields come from the dataclasses themselves; the values
are checked once, by the dataclasses. An option that does not apply to the chosen
data (``--frame-stride`` with ``--data kitti``, ``--data-dir`` without it,
``--scenes`` when evaluating on KITTI, ...) is an error, never silently ignored.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
import typing
from pathlib import Path
from typing import Any, Literal

from depthnormal.sfm.argtypes import positive_int
from depthnormal.sfm.checkpoint import load_config
from depthnormal.sfm.config import QUICK, RECIPES, TrainConfig
from depthnormal.sfm.config_checks import DATA_FIELDS
from depthnormal.sfm.data.prepare import ImageFormat
from depthnormal.sfm.distributed import process_rank
from depthnormal.sfm.evaluate_command import add_evaluate
from depthnormal.sfm.predict import add_predict
from depthnormal.sfm.preflight import require_pillow
from depthnormal.sfm.reversal_command import add_check_reversal
from depthnormal.sfm.video import add_extract_frames

_RUN, _OBJECTIVE = "train_", "objective_"


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def field_help(cls: type) -> dict[str, str]:
    """The one-paragraph documentation of each field in ``cls``'s ``Attributes:`` section, as plain text.

    Example:
        >>> field_help(TrainConfig)["seed"]
        'seed of the weights and of the batch order.'
    """
    doc = inspect.getdoc(cls) or ""
    section = doc.split("Attributes:", 1)[1] if "Attributes:" in doc else ""
    texts: dict[str, str] = {}
    name = None
    for line in section.splitlines():
        if line and not line.startswith(" "):
            break  # the next section
        found = re.match(r"^    (\w+): (.*)$", line)
        if found:
            name = found.group(1)
            texts[name] = found.group(2)
        elif name is not None and line.strip():
            texts[name] += " " + line.strip()
    return {k: _plain(v) for k, v in texts.items()}


def _plain(text: str) -> str:
    text = re.sub(r":math:`([^`]*)`", r"\1", text)
    text = re.sub(r":\w+:`~?(?:[\w.]*\.)?([^`<]+?)(?: <[^>]*>)?`", r"\1", text)
    text = text.replace("``", "").replace("\\mathcal{L}", "L").replace("\\lambda", "λ").replace("\\", "")
    return text.replace("%", "%%")


_NAMED_METAVARS = {
    "intrinsics": "INTRINSICS",
    "calibration": "FILE",
    "distortion": "COEFFICIENTS",
    "init_from": "CHECKPOINT",
}


def _metavar(name: str, kind: type) -> str:
    if name.endswith("_dir"):
        return "DIR"
    if name in _NAMED_METAVARS:
        return _NAMED_METAVARS[name]
    return {int: "N", float: "X"}.get(kind, "TEXT")


def _add_dataclass_options(parser: argparse._ActionsContainer, defaults: Any, prefix: str) -> None:
    """One option per field of the dataclass instance ``defaults`` (its values shown as defaults)."""
    hints = typing.get_type_hints(type(defaults))
    docs = field_help(type(defaults))
    for f in dataclasses.fields(defaults):
        kind = hints[f.name]
        text = f"{docs.get(f.name, f.name.replace('_', ' '))} (default: {getattr(defaults, f.name)})"
        dest = prefix + f.name
        if kind is bool:
            parser.add_argument(
                _flag(f.name), dest=dest, action=argparse.BooleanOptionalAction, default=None, help=text
            )
        elif typing.get_origin(kind) is Literal:
            parser.add_argument(
                _flag(f.name), dest=dest, choices=typing.get_args(kind), default=None, help=text
            )
        else:
            args = typing.get_args(kind)
            base = next((a for a in args if a is not type(None)), kind) if args else kind
            if base in (int, float, str):
                parser.add_argument(
                    _flag(f.name),
                    dest=dest,
                    type=base,
                    default=None,
                    metavar=_metavar(f.name, base),
                    help=text,
                )


def _add_train(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "train",
        allow_abbrev=False,
        help="train the depth and pose networks (two-stage schedule)",
        description=(
            "Train DispNet and PoseExpNet: the Eq. 7 objective for --stage1-steps, then the full Eq. 9 "
            "objective for --stage2-steps. Defaults run on the built-in synthetic street scenes. "
            "Everything is checked before any work; a run directory that already holds a run is "
            "not overwritten without --overwrite."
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
    start.add_argument(
        "--config", type=Path, metavar="CONFIG_JSON", help="a run's config.json to start from instead"
    )
    p.add_argument(
        "--resume",
        type=Path,
        metavar="CHECKPOINT",
        help="a checkpoint.pt to continue from (same configuration up to logging, budget and stage lengths)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the run that --out-dir already holds (its run files are deleted first)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--no-check-reversal",
        action="store_true",
        help="--data frames: skip the reversal check that ends the run (depthnormal check-reversal on its "
        "frames, whose verdict evaluate and predict follow)",
    )
    run = p.add_argument_group("run options (TrainConfig; defaults of the quick recipe)")
    _add_dataclass_options(run, QUICK, _RUN)
    run.add_argument(
        "--frame-strides",
        dest=_RUN + "frame_strides",
        type=positive_int,
        nargs="+",
        default=None,
        metavar="N",
        help=f"{field_help(TrainConfig)['frame_strides']} (default: None)",
    )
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
    if "frame_strides" in run:
        run["frame_strides"] = tuple(run["frame_strides"])
    data = run.get("data", base.data)
    _check_data_options(run, data)
    if data != base.data:  # what the recipe or config.json set for the other data does not carry over
        defaults = {f.name: f.default for f in dataclasses.fields(TrainConfig)}
        other = [name for name, sources in DATA_FIELDS.items() if data not in sources]
        run = {**{name: defaults[name] for name in other}, **run}
    return dataclasses.replace(base, **run, objective=dataclasses.replace(base.objective, **objective))


def _check_data_options(run: dict[str, Any], data: str) -> None:
    """``ValueError`` naming the options given that do not apply to ``--data data``, grouped."""
    wrong: dict[tuple[str, ...], list[str]] = {}
    for name, sources in DATA_FIELDS.items():
        if name in run and data not in sources:
            wrong.setdefault(sources, []).append(_flag(name))
    if not wrong:
        return
    parts = []
    for sources, flags in wrong.items():
        verb = "applies" if len(flags) == 1 else "apply"
        parts.append(f"{', '.join(flags)} {verb} only to --data {' and '.join(sources)}")
    raise ValueError(f"{'; '.join(parts)}, not --data {data}")


def _run_train(args: argparse.Namespace) -> int:
    from depthnormal.sfm.evaluate import metrics_table
    from depthnormal.sfm.trainer import train

    config = _config_from_args(args)
    if config.data != "synthetic":
        require_pillow("training on KITTI" if config.data == "kitti" else "training on frames")
    result = train(config, resume=args.resume, progress=not args.no_progress, overwrite=args.overwrite)
    if process_rank() != 0:  # rank 0 reports for every process
        return 0
    print(f"trained {result.steps} steps in {result.seconds / 60:.1f} min; checkpoint: {result.checkpoint}")
    if result.stopped_early:
        print(f"stopped early: the {config.max_minutes}-minute budget was used up")
    if result.validation:
        print(metrics_table({"validation": result.validation}))
    if config.data == "frames" and not args.no_check_reversal and result.checkpoint is not None:
        from depthnormal.sfm.reversal_command import check_trained_run

        check_trained_run(result.checkpoint)
    return 0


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
    p.add_argument(
        "raw_dir", type=Path, metavar="RAW_DIR", help="the KITTI raw root (<date>/<drive>_sync/...)"
    )
    p.add_argument("out", type=Path, metavar="OUT_DIR", help="where to write the prepared data")
    p.add_argument("--height", type=int, default=128, metavar="N", help="output frame height (default: 128)")
    p.add_argument("--width", type=int, default=416, metavar="N", help="output frame width (default: 416)")
    p.add_argument(
        "--sequence-length", type=int, default=3, metavar="N", help="frames per snippet, odd (default: 3)"
    )
    p.add_argument(
        "--cameras",
        type=int,
        nargs="+",
        default=[2, 3],
        metavar="CAMERA",
        help="color cameras to use: 2 (left), 3 (right) (default: 2 3)",
    )
    p.add_argument(
        "--min-speed", type=float, default=1.0, metavar="M_PER_S", help="static below this speed (default: 1)"
    )
    p.add_argument(
        "--val-fraction",
        type=float,
        default=0.1,
        metavar="X",
        help="share of snippets for val.txt, with Velodyne ground truth (default: 0.1)",
    )
    p.add_argument(
        "--image-format",
        choices=typing.get_args(ImageFormat),
        default="jpg",
        help="strip image format (default: jpg, SfMLearner's)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an OUT_DIR that exists and is not empty")
    p.set_defaults(run=_run_prepare_kitti)


def _run_prepare_kitti(args: argparse.Namespace) -> int:
    from depthnormal.sfm.data import prepare_kitti

    require_pillow("prepare-kitti")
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
        overwrite=args.overwrite,
    )
    print(
        f"wrote {summary.train} training and {summary.val} validation snippets in "
        f"{len(summary.folders)} folders; left out {len(summary.skipped_test_drives)} Eigen test drives "
        f"and {summary.skipped_static} static frames"
    )
    return 0


# The registrars of the subcommands above, in help order.
_SUBCOMMANDS = (
    _add_train,
    add_evaluate,
    add_predict,
    add_check_reversal,
    _add_prepare_kitti,
    add_extract_frames,
)


def _report_error(command: str, err: BaseException | str, status: int = 2) -> int:
    """Print a one-line error for ``command`` (prefixed with the rank but on rank 0); return ``status``."""
    import sys

    rank = process_rank()
    prefix = f"[rank {rank}] " if rank else ""
    print(f"{prefix}depthnormal {command}: error: {err}", file=sys.stderr)
    return status
