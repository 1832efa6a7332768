"""The range checks of :class:`~depthnormal.sfm.TrainConfig`, run when one is built.

A value out of range, or a data-specific field set for data it does not apply to
(:data:`DATA_FIELDS`), is a ``ValueError`` naming the field.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from typing import Any, Literal

from depthnormal._checks import check_sequence_length
from depthnormal.losses.objective import ObjectiveConfig
from depthnormal.sfm.calibration import parse_intrinsics
from depthnormal.sfm.lens import parse_distortion
from depthnormal.sfm.models import check_image_size

__all__ = ["DATA_FIELDS", "SYNTHETIC_ONLY", "check_train_config"]


def check_train_config(config: Any) -> None:
    """Raise ``ValueError`` (or ``TypeError`` for the objective) naming the first field out of range."""
    for name, choices in _choices(type(config)).items():
        if getattr(config, name) not in choices:
            raise ValueError(f"{name} must be one of {choices}, got {getattr(config, name)!r}")
    if config.data != "synthetic" and not config.data_dir:
        what = (
            "the root written by depthnormal prepare-kitti" if config.data == "kitti" else "the frames folder"
        )
        raise ValueError(f"data={config.data!r} needs data_dir ({what})")
    for name, sources in DATA_FIELDS.items():
        if config.data not in sources and getattr(config, name) != _field_defaults(type(config))[name]:
            raise ValueError(
                f"{name} applies only to {_data_list(sources)}, not data={config.data!r} (got "
                f"{name}={getattr(config, name)!r}): leave it at the default"
            )
    if config.data == "frames":
        _check_frames_fields(config)
    check_image_size(config.height, config.width)
    check_sequence_length(config.sequence_length)
    for name in ("batch_size", "train_sequences", "frames_per_sequence", "frame_stride"):
        if getattr(config, name) < 1:
            raise ValueError(f"{name} must be >= 1, got {getattr(config, name)}")
    if config.stage1_steps < 0 or config.stage2_steps < 0 or config.stage1_steps + config.stage2_steps == 0:
        raise ValueError(
            f"stage1_steps and stage2_steps must be >= 0 and not both 0, "
            f"got {config.stage1_steps} and {config.stage2_steps}"
        )
    for name in ("net_width", "learning_rate", "translation_scale"):
        if not getattr(config, name) > 0:
            raise ValueError(f"{name} must be positive, got {getattr(config, name)}")
    for name in _NON_NEGATIVE:
        if getattr(config, name) < 0:
            raise ValueError(f"{name} must be >= 0, got {getattr(config, name)}")
    if config.log_every < 1:
        raise ValueError(f"log_every must be >= 1, got {config.log_every}")
    if not 0 <= config.lr_decay_fraction < 1:
        raise ValueError(f"lr_decay_fraction must lie in [0, 1), got {config.lr_decay_fraction}")
    if not 0 < config.lr_decay_factor <= 1:
        raise ValueError(f"lr_decay_factor must lie in (0, 1], got {config.lr_decay_factor}")
    if not 0 <= config.beta1 < 1 or not 0 <= config.beta2 < 1:
        raise ValueError(f"beta1 and beta2 must lie in [0, 1), got {config.beta1} and {config.beta2}")
    if not config.adam_eps > 0:
        raise ValueError(f"adam_eps must be positive, got {config.adam_eps}")
    if config.max_minutes is not None and not config.max_minutes > 0:
        raise ValueError(f"max_minutes must be positive or None, got {config.max_minutes}")
    if not 0 <= config.zoom_augment <= 1:
        raise ValueError(f"zoom_augment must lie in [0, 1], got {config.zoom_augment}")
    if not 0 <= config.color_augment < 1:
        raise ValueError(f"color_augment must lie in [0, 1), got {config.color_augment}")
    if config.max_grad_norm is not None and not config.max_grad_norm > 0:
        raise ValueError(f"max_grad_norm must be positive or None, got {config.max_grad_norm}")
    if not isinstance(config.objective, ObjectiveConfig):
        raise TypeError(
            f"objective must be an ObjectiveConfig, got {type(config.objective).__name__} "
            "(TrainConfig.from_dict builds one from a dict)"
        )


def _check_frames_fields(config: Any) -> None:
    if config.intrinsics is not None and config.calibration is not None:
        raise ValueError("give intrinsics or calibration, not both")
    if config.intrinsics is not None:
        parse_intrinsics(config.intrinsics)
    if config.distortion is not None:
        parse_distortion(config.distortion)
    if config.frame_strides is not None:
        strides = config.frame_strides
        if not strides or any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in strides):
            raise ValueError(f"frame_strides must be positive integers, got {strides}")
        if len(set(strides)) != len(strides):
            raise ValueError(f"frame_strides must be distinct, got {strides}")
        if config.frame_stride != 1:
            raise ValueError("give frame_stride or frame_strides, not both")
    if config.prior_scenes != "street" and config.prior_sequences == 0:
        raise ValueError(
            f"prior_scenes={config.prior_scenes!r} needs prior_sequences (how many sequences of each), got 0"
        )
    if config.static_threshold is not None and not (0 <= config.static_threshold < float("inf")):
        raise ValueError(
            f"static_threshold must be a finite number >= 0 or None, got {config.static_threshold}"
        )


#: The data each data-specific field applies to; with other data it must stay at its default.
DATA_FIELDS: dict[str, tuple[str, ...]] = {
    "family": ("synthetic",),
    "train_sequences": ("synthetic",),
    "val_sequences": ("synthetic",),
    "frames_per_sequence": ("synthetic",),
    "frame_stride": ("synthetic", "frames"),
    "data_dir": ("kitti", "frames"),
    "intrinsics": ("frames",),
    "calibration": ("frames",),
    "distortion": ("frames",),
    "frame_strides": ("frames",),
    "static_threshold": ("frames",),
    "prior_sequences": ("frames",),
    "prior_scenes": ("frames",),
}

#: The fields that only the synthetic scenes use.
SYNTHETIC_ONLY = tuple(name for name, sources in DATA_FIELDS.items() if sources == ("synthetic",))


def _data_list(sources: tuple[str, ...]) -> str:
    """``data='kitti'`` or ``data='kitti' or 'frames'``."""
    return "data=" + " or ".join(repr(s) for s in sources)


# Counts and intervals that may be 0 but not negative.
_NON_NEGATIVE = (
    "val_sequences",
    "prior_sequences",
    "warmup_steps",
    "seed",
    "val_every",
    "val_batches",
    "preview_every",
    "checkpoint_every",
    "num_workers",
)


@functools.cache
def _field_defaults(cls: type) -> dict[str, Any]:
    return {f.name: f.default for f in dataclasses.fields(cls)}


@functools.cache
def _choices(cls: type) -> dict[str, tuple[Any, ...]]:
    """The allowed values of each :data:`typing.Literal` field of ``cls``."""
    hints = typing.get_type_hints(cls)
    return {
        f.name: typing.get_args(hints[f.name])
        for f in dataclasses.fields(cls)
        if typing.get_origin(hints[f.name]) is Literal
    }
