"""The paper's training pipeline: networks, data, configuration, trainer, evaluation.

* :class:`DispNet` / :class:`PoseExpNet` -- SfMLearner's networks, as the paper uses them;
* :class:`TrainConfig` and the recipes :data:`QUICK`, :data:`PAPER` (:data:`RECIPES`);
* :func:`train` -- the two-stage schedule, with exact resumption from a checkpoint
  (:func:`load_checkpoint`, :data:`CHECKPOINT_FORMAT`) and ``torchrun`` support;
* :func:`evaluate_dataset` / :func:`evaluate_predictor` -- the KITTI depth protocol and normal metrics;
* :mod:`depthnormal.sfm.data` -- KITTI in SfMLearner's prepared format, the Eigen test split,
  and the data sets of a run;
* :data:`ABLATIONS`, :func:`summarize_ablations` -- the paper's Table 1 rows and the summary
  of repeated runs; :func:`photometric_contrast` -- how well the loss can see depth;
  :mod:`depthnormal.sfm.reversal` -- whether a run's depth or its reversal explains its frames better.

The ``depthnormal`` command (:mod:`depthnormal.sfm.cli`) runs the same pipeline.

Example:
    >>> import dataclasses
    >>> from depthnormal import sfm
    >>> config = dataclasses.replace(sfm.PAPER, data="kitti", data_dir="prepared")
    >>> config.net_width, config.stage_objective(1).depth_normal
    (1.0, False)
"""

from depthnormal.sfm import data
from depthnormal.sfm.ablation import (
    ABLATIONS,
    BASELINE_ROW,
    FULL_ROW,
    mean_curve,
    results_from_summary,
    steps_to_reach,
    summarize_ablations,
)
from depthnormal.sfm.checkpoint import (
    CHECKPOINT_FORMAT,
    load_checkpoint,
    load_config,
    save_checkpoint,
    save_config,
)
from depthnormal.sfm.config import PAPER, QUICK, RECIPES, TrainConfig
from depthnormal.sfm.evaluate import (
    constant_predictor,
    evaluate_dataset,
    evaluate_predictor,
    metrics_table,
    write_results,
)
from depthnormal.sfm.models import DispNet, PoseExpNet, check_image_size, count_parameters, disparity_to_depth
from depthnormal.sfm.observability import photometric_contrast
from depthnormal.sfm.preview import training_preview
from depthnormal.sfm.rng import capture_rng_state, restore_rng_state
from depthnormal.sfm.sampler import StepBatchSampler
from depthnormal.sfm.trainer import (
    TrainingDivergedError,
    TrainResult,
    build_models,
    learning_rate_at,
    train,
    training_step,
)

__all__ = [
    "ABLATIONS",
    "BASELINE_ROW",
    "CHECKPOINT_FORMAT",
    "FULL_ROW",
    "PAPER",
    "QUICK",
    "RECIPES",
    "DispNet",
    "PoseExpNet",
    "StepBatchSampler",
    "TrainConfig",
    "TrainResult",
    "TrainingDivergedError",
    "build_models",
    "capture_rng_state",
    "check_image_size",
    "constant_predictor",
    "count_parameters",
    "data",
    "disparity_to_depth",
    "evaluate_dataset",
    "evaluate_predictor",
    "learning_rate_at",
    "load_checkpoint",
    "load_config",
    "mean_curve",
    "metrics_table",
    "photometric_contrast",
    "restore_rng_state",
    "results_from_summary",
    "save_checkpoint",
    "save_config",
    "steps_to_reach",
    "summarize_ablations",
    "train",
    "training_preview",
    "training_step",
    "write_results",
]
