r"""The configuration of a training run, and the named recipes.

A :class:`TrainConfig` holds everything a run depends on; its objective is an
:class:`~depthnormal.losses.ObjectiveConfig` (the paper's Table 1 switches and
weights). A config is frozen: derive another with :func:`dataclasses.replace`.
Each field is checked once, when the config is built; choice fields are
:data:`typing.Literal` types, from which the command line takes its choices.

The schedule is the paper's: stage 1 trains with the photometric objective of
Eq. 7 (no depth-normal layers), stage 2 with the full objective of Eq. 9.
Adam with :math:`\beta = (0.9, 0.999)`.

:data:`RECIPES` names two complete settings, :data:`QUICK` (the defaults) and
:data:`PAPER` (the paper's configuration); the *Training pipeline* docs page
compares them.

Example:
    >>> import dataclasses
    >>> sorted(RECIPES)
    ['paper', 'quick']
    >>> PAPER.height, PAPER.width, PAPER.net_width, PAPER.learning_rate
    (128, 416, 1.0, 0.0002)
    >>> config = dataclasses.replace(PAPER, stage1_steps=100, stage2_steps=20)
    >>> TrainConfig.from_dict(config.to_dict()) == config
    True
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

from depthnormal.losses.objective import ObjectiveConfig
from depthnormal.sfm.acceleration import AdamImplementation, Precision
from depthnormal.sfm.config_checks import check_train_config
from depthnormal.sfm.models import DisparityHead

#: Where the training snippets come from: the built-in synthetic scenes, KITTI prepared data or a
#: folder of your own video's frames.
DataSource = Literal["synthetic", "kitti", "frames"]
#: Synthetic scene family of a run; ``"mixed"`` alternates street and room over the sequences.
Family = Literal["street", "room", "mixed"]
#: The synthetic scenes of a frames run's prior: street sequences, rooms walked through, or both.
PriorScenes = Literal["street", "rooms", "street+rooms"]
#: Device of a run.
Device = Literal["cpu", "cuda"]

#: The objective of :data:`QUICK`: SSIM + L1 photometric term and the paper's regularizers / 50.
QUICK_OBJECTIVE = ObjectiveConfig(ssim_weight=0.85, smoothness_weight=0.01, normal_weight=0.02)


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on (saved as ``config.json`` in the run directory).

    The defaults are the :data:`QUICK` recipe. Build others with
    :func:`dataclasses.replace`; :meth:`to_dict` and :meth:`from_dict` convert to and
    from plain (JSON) values, the objective nested.

    Attributes:
        data: ``"synthetic"`` (the built-in scenes), ``"kitti"`` (SfMLearner's
            prepared format, see ``depthnormal prepare-kitti``) or ``"frames"`` (a
            folder of a video's frames, or a folder of such folders; see
            :class:`~depthnormal.sfm.data.frames.FrameFolder`).
        data_dir: root of the prepared KITTI data, or the frames folder
            (``data="kitti"`` and ``"frames"`` only).
        intrinsics: the camera as ``"fx,fy,cx,cy"`` in pixels of the frames as stored
            (frames only); without it or ``calibration``, the ``calibration.txt``
            beside the frames is read.
        calibration: a calibration file instead: ``fx fy cx cy`` or the 9 entries of
            K, at the frames' resolution (frames only).
        distortion: the lens's distortion as ``"k1,k2,p1,p2[,k3]"`` (OpenCV's order,
            as ``cv2.calibrateCamera`` gives it): frames are undistorted on reading
            into a pinhole view (:mod:`~depthnormal.sfm.lens`). None: pinhole frames.
            Frames only.
        family: synthetic scene family: ``"street"``, ``"room"`` or ``"mixed"``
            (both, alternating over the sequences). Synthetic data only.
        train_sequences: synthetic sequences rendered for training.
        val_sequences: held-out synthetic sequences used for validation (0: none).
        frames_per_sequence: frames per synthetic sequence.
        sequence_length: frames per snippet (odd, at least 3; the middle one is the target).
        frame_stride: frames between neighboring frames of a synthetic snippet (see
            :class:`~depthnormal.synthetic.SyntheticSnippets`) or of a snippet of video
            frames. Synthetic data and frames.
        frame_strides: several strides for frames: the snippets of each (e.g.
            ``(1, 2, 4)``); None: ``frame_stride`` alone. Frames only.
        static_threshold: drop static frames first: keep a frame when its mean
            absolute difference to the last kept frame (images in [0, 1], at 64
            pixels wide) exceeds this; 0.003 is measured to drop frames at rest only
            (:data:`~depthnormal.sfm.data.frames.STATIC_THRESHOLD`). None: keep every
            frame. Frames only.
        prior_sequences: also train on the snippets of this many synthetic
            sequences of each of the ``prior_scenes`` (10 frames each, rendered at the
            run's size, seeds from ``seed``), shuffled in with the video's: a prior
            from other scenes. Slow hand-held video otherwise admits a depth with near
            and far swapped, which its frames cannot tell from the true one. 0: the
            video alone. Frames only.
        prior_scenes: the synthetic scenes of the prior: ``"street"`` (a car
            driving), ``"rooms"`` (rooms walked through, seen through the video's
            camera) or ``"street+rooms"`` (``prior_sequences`` of each). Frames only;
            needs ``prior_sequences``.
        height: image height (a multiple of 8).
        width: image width (a multiple of 8).
        net_width: channel multiplier of both networks (1.0 = the paper's).
        disparity_head: how DispNet maps its outputs to disparity: ``"sigmoid"``
            (SfMLearner's, bounded; it saturates under strong smoothness) or ``"exp"``
            (log disparity; see :class:`~depthnormal.sfm.DispNet`).
        explainability: predict explainability masks.
        normalize_depth: divide each predicted depth map by its mean before the
            objective (Wang et al., CVPR 2018). Monocular depth and translation share
            one unknown scale; normalized, the global scale is a direction the loss
            cannot see, and the translation carries it. Evaluation median-scales, so it
            is unaffected.
        translation_scale: factor on PoseExpNet's translation outputs.
        batch_size: snippets per step and process.
        learning_rate: Adam learning rate.
        beta1: Adam beta 1.
        beta2: Adam beta 2.
        adam_eps: Adam epsilon.
        warmup_steps: steps over which the learning rate rises linearly from
            ``learning_rate / warmup_steps`` to ``learning_rate`` (0: none; Goyal et
            al., 2017); see :func:`~depthnormal.sfm.learning_rate_at`.
        lr_decay_fraction: from the last this fraction of stage 1 (in ``[0, 1)``) to
            the end of the run -- stage 2 included -- the learning rate is
            ``learning_rate * lr_decay_factor``: a step decay (as in Godard et al.,
            2019); 0: none. It depends on ``stage1_steps`` only, so a stage-1 run
            shares its steps exactly with runs of any stage 2. See
            :func:`~depthnormal.sfm.learning_rate_at`.
        lr_decay_factor: the factor of those steps, in ``(0, 1]``.
        flip_augment: mirror each training snippet left-right with probability 1/2,
            its intrinsics with it (monodepth2's augmentation). The three
            augmentations are :func:`~depthnormal.sfm.augment.augment_batch`'s.
        zoom_augment: zoom each training snippet in by a factor drawn from
            ``[1, 1 + zoom_augment]`` and keep a random window of the training size,
            the intrinsics following (SfMLearner's scale-crop: 0.15); in ``[0, 1]``,
            0: none.
        color_augment: with probability 1/2 per snippet, jitter the brightness,
            contrast and saturation of the networks' inputs by factors from
            ``[1 - color_augment, 1 + color_augment]`` and their hue by up to
            ``color_augment / 2`` turns, while the objective compares the frames as
            recorded (monodepth2: 0.2); in ``[0, 1)``, 0: none.
        max_grad_norm: clip the global gradient norm of both networks to this
            value before each step (None: no clipping).
        stage1_steps: steps with the Eq. 7 objective.
        stage2_steps: steps with the full Eq. 9 objective.
        max_minutes: optional wall-clock budget; the run checkpoints and stops when
            it is exceeded (such a run is not resumable step-for-step).
        seed: seed of the weights and of the batch order.
        init_from: a run's ``checkpoint.pt`` whose network weights start this run
            (fine-tuning, e.g. on your own video from a network trained on the
            synthetic scenes); the optimizer, the step and the schedule start afresh.
            Its networks must have this run's ``net_width``, ``sequence_length`` and
            ``explainability``. Checked before any work; ignored when resuming (the
            weights then come from the resumed checkpoint). None: random weights.
        objective: the objective of stage 2; stage 1 uses it with
            ``depth_normal=False`` (:meth:`stage_objective`).
        out_dir: run directory.
        log_every: progress-bar refresh and log flush interval (steps, at least 1).
        val_every: validation interval (steps; 0 = only at the end).
        val_batches: batches per validation (0 = the whole validation set).
        preview_every: preview PNG interval (steps; 0 = only at the end).
        checkpoint_every: checkpoint interval (steps; always at the end).
        num_workers: data-loading worker processes.
        device: ``"cpu"`` or ``"cuda"``.
        precision: ``"fp32"``, or ``"bf16"`` / ``"fp16"``: the networks under autocast,
            the objective in float32 (fp16 with a gradient scaler); ``"auto"``:
            ``"bf16"`` where the device computes bfloat16 natively, else ``"fp32"``;
            see :mod:`depthnormal.sfm.acceleration`.
        channels_last: the networks' weights and inputs in channels-last memory order.
        compile: compile the networks (:meth:`torch.nn.Module.compile`) and the
            objective (:func:`torch.compile`); the first steps of each stage compile.
        compile_objective: compile the objective only (:func:`torch.compile`), the
            networks stay eager: the d-n layers and losses fuse into a few passes,
            for a compilation of each stage's objective in its first step (implied
            by ``compile``).
        adam: Adam's implementation: ``"fused"`` (the default: one kernel per
            parameter group), ``"foreach"`` or ``"for-loop"``; the same update up to
            rounding.

    :data:`~depthnormal.sfm.config_checks.DATA_FIELDS` names the data each data-specific field applies to
    (``family``, ``train_sequences``, ``val_sequences`` and ``frames_per_sequence``
    to the synthetic scenes, ``frame_stride`` to them and to frames, ``data_dir`` to
    KITTI and frames, ``intrinsics``, ``calibration``, ``distortion``, ``frame_strides``,
    ``static_threshold`` and ``prior_sequences`` to frames): a configuration that sets one for other data is
    an error rather than an option silently ignored.

    Raises:
        ValueError: naming the field, when a value is out of range or does not apply
            to the chosen data.
        TypeError: when ``objective`` is not an :class:`~depthnormal.losses.ObjectiveConfig`.

    Example:
        >>> import dataclasses
        >>> config = dataclasses.replace(TrainConfig(), family="room", stage1_steps=10)
        >>> config.stage1_steps, config.objective.ssim_weight
        (10, 0.85)
        >>> TrainConfig(family="desert")
        Traceback (most recent call last):
        ...
        ValueError: family must be one of ('street', 'room', 'mixed'), got 'desert'
    """

    data: DataSource = "synthetic"
    data_dir: str | None = None
    intrinsics: str | None = None
    calibration: str | None = None
    distortion: str | None = None
    family: Family = "street"
    train_sequences: int = 48
    val_sequences: int = 4
    frames_per_sequence: int = 10
    sequence_length: int = 3
    frame_stride: int = 1
    frame_strides: tuple[int, ...] | None = None
    static_threshold: float | None = None
    prior_sequences: int = 0
    prior_scenes: PriorScenes = "street"
    height: int = 64
    width: int = 208
    net_width: float = 0.25
    disparity_head: DisparityHead = "sigmoid"
    explainability: bool = True
    normalize_depth: bool = True
    translation_scale: float = 0.01
    batch_size: int = 4
    learning_rate: float = 1e-3
    beta1: float = 0.9
    beta2: float = 0.999
    adam_eps: float = 1e-8
    warmup_steps: int = 0
    lr_decay_fraction: float = 0.15
    lr_decay_factor: float = 0.1
    flip_augment: bool = False
    zoom_augment: float = 0.0
    color_augment: float = 0.0
    max_grad_norm: float | None = None
    stage1_steps: int = 1500
    stage2_steps: int = 300
    max_minutes: float | None = None
    seed: int = 0
    init_from: str | None = None
    objective: ObjectiveConfig = QUICK_OBJECTIVE
    out_dir: str = "runs/main"
    log_every: int = 25
    val_every: int = 500
    val_batches: int = 0
    preview_every: int = 500
    checkpoint_every: int = 500
    num_workers: int = 0
    device: Device = "cpu"
    precision: Precision = "fp32"
    channels_last: bool = False
    compile: bool = False
    compile_objective: bool = False
    adam: AdamImplementation = "fused"

    def __post_init__(self) -> None:
        if self.frame_strides is not None:  # JSON gives a list; a tuple keeps the configuration comparable
            object.__setattr__(self, "frame_strides", tuple(self.frame_strides))
        check_train_config(self)

    @property
    def snippet_strides(self) -> tuple[int, ...]:
        """The strides of the snippets: ``frame_strides``, else ``(frame_stride,)``.

        Example:
            >>> TrainConfig(frame_stride=5).snippet_strides
            (5,)
            >>> TrainConfig(data="frames", data_dir="video", frame_strides=(1, 2, 4)).snippet_strides
            (1, 2, 4)
        """
        return self.frame_strides if self.frame_strides is not None else (self.frame_stride,)

    @property
    def families(self) -> tuple[str, ...]:
        """The synthetic scene families of ``family`` (``"mixed"``: street and room).

        Example:
            >>> TrainConfig(family="mixed").families
            ('street', 'room')
        """
        return ("street", "room") if self.family == "mixed" else (self.family,)

    @property
    def total_steps(self) -> int:
        """Steps of both stages.

        Example:
            >>> TrainConfig(stage1_steps=5, stage2_steps=2).total_steps
            7
        """
        return self.stage1_steps + self.stage2_steps

    def stage_objective(self, stage: Literal[1, 2]) -> ObjectiveConfig:
        """The objective of a stage: Eq. 7 (``depth_normal=False``) in stage 1, :attr:`objective` in 2.

        Example:
            >>> TrainConfig().stage_objective(1).depth_normal, TrainConfig().stage_objective(2).depth_normal
            (False, True)
        """
        if stage not in (1, 2):
            raise ValueError(f"stage must be 1 or 2, got {stage!r}")
        return dataclasses.replace(self.objective, depth_normal=False) if stage == 1 else self.objective

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain values, the objective as a nested dict (the inverse of :meth:`from_dict`).

        Example:
            >>> values = TrainConfig().to_dict()
            >>> values["height"], values["objective"]["ssim_weight"]
            (64, 0.85)
        """
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TrainConfig:
        """Build from the output of :meth:`to_dict` (e.g. a checkpoint's configuration).

        Every field must be given, the objective as a dict of every
        :class:`~depthnormal.losses.ObjectiveConfig` field; missing or unknown keys are an error.

        Raises:
            ValueError: on missing or unknown keys, or values out of range.

        Example:
            >>> values = TrainConfig().to_dict()
            >>> del values["seed"]
            >>> TrainConfig.from_dict(values)
            Traceback (most recent call last):
            ...
            ValueError: TrainConfig options missing: ['seed']
        """
        values = dict(values)
        _check_keys("TrainConfig", values, cls)
        objective = values["objective"]
        if not isinstance(objective, dict):
            raise ValueError(f"objective must be a dict of ObjectiveConfig fields, got {objective!r}")
        _check_keys("objective", objective, ObjectiveConfig)
        values["objective"] = ObjectiveConfig(**objective)
        return cls(**values)


def _check_keys(what: str, values: dict[str, Any], cls: type) -> None:
    known = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown {what} options {unknown}; known: {known}")
    missing = [name for name in known if name not in values]
    if missing:
        raise ValueError(f"{what} options missing: {missing}")


#: The defaults: width-0.25 networks at 64 x 208 on the synthetic street scenes, learning
#: rate 1e-3 (1e-4 from the last 15 % of stage 1 on), :data:`QUICK_OBJECTIVE`, normalized
#: depth, 1500 + 300 steps.
QUICK = TrainConfig()

#: The paper's configuration: full-width networks at 128 x 416, learning rate 2e-4,
#: the paper's objective (:class:`~depthnormal.losses.ObjectiveConfig`'s defaults), depth as
#: predicted, and 50 000 + 10 000 steps (5 + 1 KITTI epochs at batch 4); the networks in
#: channels-last order and, where the device computes bfloat16 natively, in bfloat16
#: autocast (``precision="auto"``; the objective in float32).
PAPER = dataclasses.replace(
    QUICK,
    height=128,
    width=416,
    net_width=1.0,
    learning_rate=2e-4,
    lr_decay_fraction=0.0,
    normalize_depth=False,
    stage1_steps=50_000,
    stage2_steps=10_000,
    objective=ObjectiveConfig(),
    val_every=5000,
    preview_every=5000,
    checkpoint_every=5000,
    log_every=100,
    precision="auto",
    channels_last=True,
)

#: The named recipes (``depthnormal train --recipe NAME``).
RECIPES: dict[str, TrainConfig] = {"quick": QUICK, "paper": PAPER}
