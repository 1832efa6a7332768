r"""The paper's training: DispNet + PoseExpNet under the two-stage schedule.

Stage 1 trains with the photometric objective of Eq. 7 (no depth-normal layers),
stage 2 fine-tunes with the full objective of Eq. 9 -- the paper's "5 epochs of
:math:`\mathcal{L}_o`, then 1 epoch of the full loss", here in steps. Adam with
the paper's :math:`\beta_1 = 0.9` and :math:`\beta_2 = 0.999` (the paper prints
0.000, a typo), batch 4, learning rate :math:`2 \times 10^{-4}` as in the authors'
code (the paper's :math:`2 \times 10^{-3}` is likely another typo).

**Two recipes.** :data:`RECIPES` names two complete settings. ``"quick"`` (the
:class:`TrainConfig` defaults and the main job's) trains width-0.25 networks at
64×208 on the synthetic street scenes in about ten minutes on a 2-core CPU; to
learn anything in so few steps it uses learning rate :math:`10^{-3}`, an SSIM +
L1 photometric term (SSIM share 0.85), the paper's regularizers scaled by
1/50 with their ratios kept (:math:`\lambda_s = 0.01`, :math:`\lambda_n = 0.02`,
:math:`\lambda_g = \lambda_s`), and depth normalized by its mean
(``normalize_depth``). With the paper's weights the disparity
smoothness saturates the disparity sigmoid within a few hundred steps (depth
pinned at its floor, no better than a constant), and :math:`\lambda_n = 1`
flattens the normals at the start of stage 2 at the cost of the depth (measured;
see the *Training on the synthetic scenes* tutorial). ``"paper"`` is the paper's
configuration: full-width networks at 128×416, learning rate
:math:`2 \times 10^{-4}`, the paper's objective, and stage lengths of 5 + 1
KITTI epochs (about 40 000 snippets at batch 4).

Everything a run needs is in :class:`TrainConfig`, saved as ``config.json`` in the
run directory. The run writes ``train.csv`` (every step's loss terms),
``val.csv`` (validation depth and normal metrics), preview PNGs, TensorBoard
events when ``tensorboard`` is installed, and ``checkpoint.pt`` (models,
optimizer, step, RNG states, configuration; written atomically).

**Exact resumption.** The batch of every step is a pure function of the seed and
the step (:class:`StepBatchSampler`), and a checkpoint holds every other state,
so on the CPU a run resumed from a checkpoint produces the same losses, step for
step, as the run that was never interrupted.

**Distributed training.** Under ``torchrun`` (``WORLD_SIZE > 1``) the models are
wrapped in :class:`~torch.nn.parallel.DistributedDataParallel` (backend ``gloo``
on the CPU, ``nccl`` on GPUs) and each process takes its own share of each step's
batches; rank 0 writes the logs, previews and checkpoints.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch import Tensor, nn
from torch.utils.data import DataLoader, Dataset, Sampler

from depthnormal.geometry.pose import pose_vec_to_matrix
from depthnormal.losses.objective import TERMS, DepthNormalLoss, ObjectiveConfig
from depthnormal.sfm.checkpoint import capture_rng_state, load_checkpoint, restore_rng_state, save_checkpoint
from depthnormal.sfm.models import DispNet, PoseExpNet, check_image_size, disparity_to_depth

__all__ = [
    "RECIPES",
    "StepBatchSampler",
    "TrainConfig",
    "TrainResult",
    "TrainingDivergedError",
    "build_datasets",
    "build_models",
    "learning_rate_at",
    "train",
    "training_step",
]


class TrainingDivergedError(RuntimeError):
    """A loss term became NaN or infinite; the message names the step and the term."""


def _quick_objective() -> dict[str, Any]:
    return {"ssim_weight": 0.85, "smoothness_weight": 0.01, "normal_weight": 0.02}


RECIPES: dict[str, dict[str, Any]] = {
    "quick": {},
    "paper": {
        "height": 128,
        "width": 416,
        "net_width": 1.0,
        "learning_rate": 2e-4,
        "normalize_depth": False,
        "stage1_steps": 50_000,
        "stage2_steps": 10_000,
        "objective": {},
        "val_every": 5000,
        "preview_every": 5000,
        "checkpoint_every": 5000,
        "log_every": 100,
    },
}
"""Named complete settings: :class:`TrainConfig` fields that differ from its defaults.

``"quick"`` is the defaults themselves (the main job); ``"paper"`` the paper's
configuration. ``TrainConfig.from_recipe(name, **overrides)`` builds one.
"""


@dataclass
class TrainConfig:
    """Everything a training run depends on (saved as ``config.json``).

    The defaults are the ``"quick"`` recipe of :data:`RECIPES` (the main job);
    :meth:`from_recipe` gives the paper's.

    Attributes:
        data: ``"synthetic"`` (the built-in scenes) or ``"kitti"`` (SfMLearner's
            prepared format, see ``depthnormal prepare-kitti``).
        data_dir: root of the prepared KITTI data (``data="kitti"``).
        family: synthetic scene family: ``"street"``, ``"room"`` or ``"mixed"``
            (both, alternating over the sequences).
        train_sequences: synthetic sequences rendered for training.
        val_sequences: held-out synthetic sequences used for validation.
        frames_per_sequence: frames per synthetic sequence.
        sequence_length: frames per snippet (odd; the middle one is the target).
        frame_stride: frames between neighboring frames of a synthetic snippet
            (see :class:`~depthnormal.synthetic.SyntheticSnippets`).
        height: image height (a multiple of 8).
        width: image width (a multiple of 8).
        net_width: channel multiplier of both networks (1.0 = the paper's).
        explainability: predict explainability masks.
        normalize_depth: divide each predicted depth map by its mean before the
            objective (Wang et al., CVPR 2018). Monocular depth and translation share
            one unknown scale; without this, the photometric loss can shrink every
            depth faster than the translation grows, until DispNet's sigmoid
            saturates at the 0.1 floor and learning stops (measured in the *Training
            on the synthetic scenes* tutorial).
            Normalized, the global scale is a direction the loss cannot see, and the
            translation carries it. Evaluation median-scales, so it is unaffected.
            On in the ``"quick"`` recipe; off in ``"paper"`` (SfMLearner has none).
        translation_scale: factor on PoseExpNet's translation outputs (the paper's
            0.01 in the ``"paper"`` recipe).
        batch_size: snippets per step and process.
        learning_rate: Adam learning rate.
        beta1: Adam beta 1.
        beta2: Adam beta 2.
        adam_eps: Adam epsilon.
        warmup_steps: steps over which the learning rate rises linearly from
            ``learning_rate / warmup_steps`` to ``learning_rate`` (0: none; Goyal et
            al., 2017). It does not prevent the depth collapse that
            ``normalize_depth`` prevents (measured in the *Training on the synthetic
            scenes* tutorial).
        max_grad_norm: clip the global gradient norm of both networks to this
            value before each step (None: no clipping).
        stage1_steps: steps with the Eq. 7 objective.
        stage2_steps: steps with the full Eq. 9 objective.
        max_minutes: optional wall-clock budget; the run checkpoints and stops when
            it is exceeded (such a run is not resumable step-for-step).
        seed: seed of the weights and of the batch order.
        objective: overrides of :class:`~depthnormal.losses.ObjectiveConfig` fields
            (the ablation switches), applied in both stages (stage 1 always has
            ``depth_normal=False``).
        out_dir: run directory.
        log_every: progress-bar refresh and console summary interval (steps).
        val_every: validation interval (steps; 0 = only at the end).
        val_batches: batches per validation (0 = the whole validation set).
        preview_every: preview PNG interval (steps; 0 = only at the end).
        checkpoint_every: checkpoint interval (steps; always at the end).
        num_workers: data-loading worker processes.
        device: ``"cpu"`` or ``"cuda"``.
    """

    data: str = "synthetic"
    data_dir: str | None = None
    family: str = "street"
    train_sequences: int = 48
    val_sequences: int = 4
    frames_per_sequence: int = 10
    sequence_length: int = 3
    frame_stride: int = 1
    height: int = 64
    width: int = 208
    net_width: float = 0.25
    explainability: bool = True
    normalize_depth: bool = True
    translation_scale: float = 0.01
    batch_size: int = 4
    learning_rate: float = 1e-3
    beta1: float = 0.9
    beta2: float = 0.999
    adam_eps: float = 1e-8
    warmup_steps: int = 0
    max_grad_norm: float | None = None
    stage1_steps: int = 1800
    stage2_steps: int = 600
    max_minutes: float | None = None
    seed: int = 0
    objective: dict[str, Any] = field(default_factory=_quick_objective)
    out_dir: str = "runs/main"
    log_every: int = 25
    val_every: int = 500
    val_batches: int = 0
    preview_every: int = 500
    checkpoint_every: int = 500
    num_workers: int = 0
    device: str = "cpu"

    def __post_init__(self) -> None:
        if self.data not in ("synthetic", "kitti"):
            raise ValueError(f"data must be 'synthetic' or 'kitti', got {self.data!r}")
        if self.family not in ("street", "room", "mixed"):
            raise ValueError(f"family must be 'street', 'room' or 'mixed', got {self.family!r}")
        if self.data == "kitti" and not self.data_dir:
            raise ValueError("data='kitti' needs data_dir (the root written by depthnormal prepare-kitti)")
        check_image_size(self.height, self.width)
        if self.sequence_length < 2 or self.sequence_length % 2 == 0:
            raise ValueError(f"sequence_length must be odd and >= 3, got {self.sequence_length}")
        for name in ("batch_size", "train_sequences", "frames_per_sequence", "frame_stride"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.stage1_steps < 0 or self.stage2_steps < 0 or self.stage1_steps + self.stage2_steps == 0:
            raise ValueError(
                f"stage1_steps and stage2_steps must be >= 0 and not both 0, "
                f"got {self.stage1_steps} and {self.stage2_steps}"
            )
        if not self.learning_rate > 0:
            raise ValueError(f"learning_rate must be positive, got {self.learning_rate}")
        if self.warmup_steps < 0:
            raise ValueError(f"warmup_steps must be >= 0, got {self.warmup_steps}")
        if self.max_grad_norm is not None and not self.max_grad_norm > 0:
            raise ValueError(f"max_grad_norm must be positive or None, got {self.max_grad_norm}")
        known = {f.name for f in dataclasses.fields(ObjectiveConfig)}
        unknown = sorted(set(self.objective) - known)
        if unknown:
            raise ValueError(f"unknown objective options {unknown}; known: {sorted(known)}")
        self.objective_config(stage=2)  # validates the values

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
        """Steps of both stages."""
        return self.stage1_steps + self.stage2_steps

    def objective_config(self, stage: int) -> ObjectiveConfig:
        """The objective of a stage: Eq. 7 in stage 1, the configured Eq. 9 in stage 2."""
        overrides = dict(self.objective)
        if stage == 1:
            overrides["depth_normal"] = False
        return ObjectiveConfig(**overrides)

    def to_json(self) -> str:
        """The configuration as JSON."""
        return json.dumps(dataclasses.asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_recipe(cls, name: str, **overrides: Any) -> TrainConfig:
        """The configuration of a named recipe of :data:`RECIPES`, with overrides.

        An ``objective`` override is merged into the recipe's objective options.

        Example:
            >>> TrainConfig.from_recipe("paper").net_width
            1.0
            >>> TrainConfig.from_recipe("paper", objective={"ssim_weight": 0.85}).objective
            {'ssim_weight': 0.85}
        """
        if name not in RECIPES:
            raise ValueError(f"recipe must be one of {sorted(RECIPES)}, got {name!r}")
        values = {k: (dict(v) if isinstance(v, dict) else v) for k, v in RECIPES[name].items()}
        objective = {**values.get("objective", _quick_objective()), **overrides.pop("objective", {})}
        values.update(overrides)
        values["objective"] = objective
        return cls.from_dict(values)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TrainConfig:
        """Build from a dict such as a saved ``config.json``; unknown keys are an error."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown TrainConfig options {unknown}")
        return cls(**values)


class StepBatchSampler(Sampler[list[int]]):
    """Batches of dataset indices as a pure function of ``(seed, step)``.

    Epoch ``e`` visits the dataset in the order ``randperm(n)`` drawn from a
    generator seeded with ``(seed, e)``; each step takes the next
    ``batch_size * world_size`` indices of that order (dropping an incomplete tail),
    and process ``rank`` takes its ``batch_size`` of them -- a distributed sampler
    whose position is the step, so resuming needs no sampler state.

    Args:
        dataset_size: number of snippets ``n``.
        batch_size: snippets per step and process.
        seed: seed of the order.
        start_step: first step to yield.
        end_step: one past the last step.
        rank: this process's rank.
        world_size: number of processes.

    Example:
        >>> s = StepBatchSampler(10, 2, seed=0, start_step=0, end_step=3)
        >>> batches = list(s)
        >>> len(batches), all(len(b) == 2 for b in batches)
        (3, True)
        >>> list(StepBatchSampler(10, 2, seed=0, start_step=2, end_step=3)) == batches[2:]
        True
    """

    def __init__(
        self,
        dataset_size: int,
        batch_size: int,
        *,
        seed: int,
        start_step: int,
        end_step: int,
        rank: int = 0,
        world_size: int = 1,
    ) -> None:
        self.per_step = batch_size * world_size
        if dataset_size < self.per_step:
            raise ValueError(
                f"the dataset has {dataset_size} snippets, fewer than one step needs "
                f"({batch_size} x {world_size} processes)"
            )
        self.n, self.batch_size, self.seed = dataset_size, batch_size, seed
        self.start, self.end, self.rank = start_step, end_step, rank
        self.steps_per_epoch = dataset_size // self.per_step

    def indices(self, step: int) -> list[int]:
        """The indices of ``step`` for this process."""
        epoch, within = divmod(step, self.steps_per_epoch)
        g = torch.Generator().manual_seed(self.seed * 1_000_003 + epoch)
        order = torch.randperm(self.n, generator=g)
        first = within * self.per_step + self.rank * self.batch_size
        return order[first : first + self.batch_size].tolist()

    def __iter__(self) -> Iterator[list[int]]:
        for step in range(self.start, self.end):
            yield self.indices(step)

    def __len__(self) -> int:
        return max(0, self.end - self.start)


@dataclass
class TrainResult:
    """What :func:`train` returns.

    Attributes:
        steps: steps completed.
        losses: the total loss of every step run by this call (rank 0's batch).
        checkpoint: path of the final checkpoint (None on ranks other than 0).
        validation: the last validation metrics (rank 0), or an empty dict.
        stopped_early: True when ``max_minutes`` ended the run.
        seconds: wall-clock time of the training loop.
        disp_net: the trained depth network (unwrapped from DDP).
        pose_net: the trained pose/explainability network.
    """

    steps: int
    losses: list[float]
    checkpoint: Path | None
    validation: dict[str, float]
    stopped_early: bool
    seconds: float
    disp_net: DispNet
    pose_net: PoseExpNet


def _distributed() -> tuple[int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    return (dist.get_rank(), dist.get_world_size()) if world > 1 else (0, 1)


def build_models(config: TrainConfig) -> tuple[DispNet, PoseExpNet]:
    """The two networks of a run, initialized from ``config.seed``."""
    torch.manual_seed(config.seed)
    disp = DispNet(width=config.net_width)
    pose = PoseExpNet(
        num_sources=config.sequence_length - 1,
        width=config.net_width,
        explainability=config.explainability,
        translation_scale=config.translation_scale,
    )
    return disp, pose


def build_datasets(config: TrainConfig) -> tuple[Dataset, Dataset | None]:
    """Training snippets and validation set (with ground truth) of a run."""
    if config.data == "synthetic":
        from depthnormal.synthetic.datasets import SyntheticEvaluation, SyntheticSnippets

        families = config.families
        train_set = SyntheticSnippets(
            config.train_sequences,
            config.frames_per_sequence,
            config.sequence_length,
            config.height,
            config.width,
            families=families,
            base_seed=config.seed,
            frame_stride=config.frame_stride,
        )
        val_set = None
        if config.val_sequences > 0:
            val_set = SyntheticEvaluation(
                config.val_sequences, 1, config.height, config.width, families=families, base_seed=config.seed
            )
        return train_set, val_set
    from depthnormal.sfm.data.kitti import KittiPrepared, KittiPreparedEvaluation

    assert config.data_dir is not None
    train_set = KittiPrepared(config.data_dir, "train", config.sequence_length, (config.height, config.width))
    try:
        val_set: Dataset | None = KittiPreparedEvaluation(config.data_dir, "val", config.sequence_length)
    except (FileNotFoundError, ValueError):
        val_set = None
    return train_set, val_set


def _collate(items: Sequence[dict[str, Tensor]]) -> dict[str, Tensor]:
    return {
        key: torch.stack([item[key] for item in items])
        for key in items[0]
        if isinstance(items[0][key], Tensor)
    }


def training_step(
    disp_net: nn.Module,
    pose_net: nn.Module,
    objective: DepthNormalLoss,
    batch: dict[str, Tensor],
    *,
    normalize_depth: bool = False,
) -> tuple[Tensor, dict[str, Tensor], dict[str, Any]]:
    """One forward pass of both networks and the objective.

    ``normalize_depth`` divides each depth map by its per-image mean first (see
    :class:`TrainConfig`). Returns the total loss, its named terms, and the
    predictions (for previews).
    """
    target, sources, intrinsics = batch["target"], batch["sources"], batch["intrinsics"]
    disparities = disp_net(target)
    depths = [disparity_to_depth(d) for d in disparities]
    if normalize_depth:
        depths = [d / d.mean(dim=(-2, -1), keepdim=True) for d in depths]
    pose_vec, logits = pose_net(target, sources)
    poses = pose_vec_to_matrix(pose_vec, "euler")
    total, terms = objective(target, sources, depths, poses, intrinsics, logits)
    return total, terms, {"depths": depths, "logits": logits, "pose_vec": pose_vec}


def _check_finite(step: int, total: Tensor, terms: dict[str, Tensor]) -> None:
    for name, value in (*terms.items(), ("total", total)):
        if not bool(torch.isfinite(value)):
            raise TrainingDivergedError(f"step {step}: loss term {name!r} is {value.item()}; stopping")


def learning_rate_at(config: TrainConfig, step: int) -> float:
    """The learning rate of the step after ``step`` completed ones (linear warm-up, then constant).

    Example:
        >>> config = TrainConfig(learning_rate=1e-3, warmup_steps=4)
        >>> [learning_rate_at(config, s) for s in (0, 1, 3, 4, 100)]
        [0.00025, 0.0005, 0.001, 0.001, 0.001]
    """
    if step >= config.warmup_steps:
        return config.learning_rate
    return config.learning_rate * (step + 1) / config.warmup_steps


def _unwrap(module: nn.Module) -> nn.Module:
    return module.module if isinstance(module, nn.parallel.DistributedDataParallel) else module


def train(
    config: TrainConfig,
    *,
    resume: str | os.PathLike[str] | None = None,
    progress: bool = True,
    datasets: tuple[Dataset, Dataset | None] | None = None,
) -> TrainResult:
    """Run (or resume) the two-stage training described by ``config``.

    Args:
        config: the run's configuration; ``out_dir`` receives logs and checkpoints.
        resume: a checkpoint to continue from; its configuration must equal ``config``
            up to logging and budget fields, except that a checkpoint still in stage 1
            may continue under different stage-2 objective options.
        progress: show a tqdm progress bar (when tqdm is installed).
        datasets: ``(train_set, val_set)`` to use instead of :func:`build_datasets`
            of ``config``: your own data, or sets shared by several runs. Training
            items need the ``target``, ``sources`` and ``intrinsics`` keys of
            :class:`~depthnormal.synthetic.SyntheticSnippets` items, validation items
            the keys of :class:`~depthnormal.synthetic.SyntheticEvaluation` items;
            ``val_set`` may be None.

    Returns:
        A :class:`TrainResult`.

    Raises:
        TrainingDivergedError: when a loss term becomes NaN or infinite.
        ValueError: on an empty dataset or a checkpoint from another configuration.
    """
    rank, world = _distributed()
    device = torch.device(config.device)
    out = Path(config.out_dir)
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(config.to_json())

    train_set, val_set = build_datasets(config) if datasets is None else datasets
    if len(train_set) == 0:  # type: ignore[arg-type]
        raise ValueError("the training set is empty")
    disp_net, pose_net = build_models(config)
    disp_net.to(device)
    pose_net.to(device)
    params = [*disp_net.parameters(), *pose_net.parameters()]
    optimizer = torch.optim.Adam(
        params, lr=config.learning_rate, betas=(config.beta1, config.beta2), eps=config.adam_eps
    )
    step = 0
    if resume is not None:
        state = load_checkpoint(resume, map_location=device)
        _check_resumable(state.get("config", {}), config, int(state["step"]))
        disp_net.load_state_dict(state["disp_net"])
        pose_net.load_state_dict(state["pose_net"])
        optimizer.load_state_dict(state["optimizer"])
        restore_rng_state(state["rng"])
        step = int(state["step"])
    if world > 1:
        disp_net = nn.parallel.DistributedDataParallel(disp_net)
        pose_net = nn.parallel.DistributedDataParallel(pose_net)
    objectives = {s: DepthNormalLoss(config.objective_config(s)) for s in (1, 2)}

    sampler = StepBatchSampler(
        len(train_set),  # type: ignore[arg-type]
        config.batch_size,
        seed=config.seed,
        start_step=step,
        end_step=config.total_steps,
        rank=rank,
        world_size=world,
    )
    loader = DataLoader(train_set, batch_sampler=sampler, num_workers=config.num_workers, collate_fn=_collate)
    logger = _RunLogger(out, enabled=rank == 0, resume=resume is not None, flush_every=config.log_every)
    bar = _progress(config.total_steps, step, enabled=progress and rank == 0)
    losses: list[float] = []
    validation: dict[str, float] = {}
    stopped_early = False
    started = time.perf_counter()
    last_preview = None
    for indices_batch in loader:
        batch = {k: v.to(device) for k, v in indices_batch.items()}
        stage = 1 if step < config.stage1_steps else 2
        disp_net.train()
        pose_net.train()
        total, terms, predictions = training_step(
            disp_net, pose_net, objectives[stage], batch, normalize_depth=config.normalize_depth
        )
        _check_finite(step, total, terms)
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        if config.max_grad_norm is not None:
            torch.nn.utils.clip_grad_norm_(params, config.max_grad_norm)
        for group in optimizer.param_groups:  # a function of the step alone, so resuming is exact
            group["lr"] = learning_rate_at(config, step)
        optimizer.step()
        step += 1
        losses.append(total.item())
        last_preview = (batch, predictions)
        logger.log_step(step, stage, total, terms, time.perf_counter() - started)
        if bar is not None:
            bar.update(1)
            if step % config.log_every == 0:
                bar.set_postfix(stage=stage, loss=f"{total.item():.4f}")
        finished = step == config.total_steps
        over_budget = (
            config.max_minutes is not None and (time.perf_counter() - started) > 60 * config.max_minutes
        )
        if rank == 0:
            if val_set is not None and (
                (config.val_every and step % config.val_every == 0) or finished or over_budget
            ):
                validation = _validate(_unwrap(disp_net), val_set, config, device)
                logger.log_validation(step, validation)
            if (config.preview_every and step % config.preview_every == 0) or finished or over_budget:
                _write_preview(out / f"preview_{step:06d}.png", *last_preview)
            if (config.checkpoint_every and step % config.checkpoint_every == 0) or finished or over_budget:
                _save(out / "checkpoint.pt", _unwrap(disp_net), _unwrap(pose_net), optimizer, step, config)
        if over_budget and not finished:
            stopped_early = True
            break
    if bar is not None:
        bar.close()
    logger.close()
    if world > 1:
        dist.barrier()
    return TrainResult(
        steps=step,
        losses=losses,
        checkpoint=(out / "checkpoint.pt") if rank == 0 else None,
        validation=validation,
        stopped_early=stopped_early,
        seconds=time.perf_counter() - started,
        disp_net=_unwrap(disp_net),  # type: ignore[arg-type]
        pose_net=_unwrap(pose_net),  # type: ignore[arg-type]
    )


# Fields that may differ between a run and its resumption.
_RESUME_FREE = {
    "out_dir",
    "log_every",
    "val_every",
    "val_batches",
    "preview_every",
    "checkpoint_every",
    "max_minutes",
    "num_workers",
    "device",
    "stage2_steps",
    "stage1_steps",
}


# Fields added after checkpoints were first written, with the behavior runs had before
# them: a checkpoint's config.json without one of these keys was trained with this value.
_BEFORE_FIELD: dict[str, Any] = {
    "frame_stride": 1,
    "normalize_depth": False,
    "translation_scale": 0.01,
    "warmup_steps": 0,
    "max_grad_norm": None,
}


def _check_resumable(saved: dict[str, Any], config: TrainConfig, step: int) -> None:
    saved = {**_BEFORE_FIELD, **saved}
    current = dataclasses.asdict(config)
    different = sorted(
        k for k in current if k not in _RESUME_FREE and k != "objective" and saved.get(k) != current[k]
    )
    # A checkpoint still in stage 1 may continue under any stage-2 objective: the
    # options that only stage 2 uses cannot have influenced it, so the continued run
    # equals one that had the new options from the start (Table 1 ablations share
    # their stage 1 this way).
    stages = (1,) if step <= config.stage1_steps else (1, 2)
    saved_config = dataclasses.replace(config, objective=dict(saved.get("objective", {})))
    for stage in stages:
        if saved_config.objective_config(stage).effective() != config.objective_config(stage).effective():
            different.append("objective")
            break
    if different:
        raise ValueError(f"the checkpoint was written with a different configuration: {different}")


def _save(
    path: Path,
    disp_net: nn.Module,
    pose_net: nn.Module,
    optimizer: torch.optim.Optimizer,
    step: int,
    config: TrainConfig,
) -> None:
    save_checkpoint(
        path,
        {
            "format": "depthnormal-train-1",
            "step": step,
            "disp_net": disp_net.state_dict(),
            "pose_net": pose_net.state_dict(),
            "optimizer": optimizer.state_dict(),
            "rng": capture_rng_state(),
            "config": dataclasses.asdict(config),
        },
    )


def _validate(
    disp_net: nn.Module, val_set: Dataset, config: TrainConfig, device: torch.device
) -> dict[str, float]:
    from depthnormal.sfm.evaluate import evaluate_dataset

    disp_net.eval()
    metrics = evaluate_dataset(
        disp_net, val_set, batch_size=config.batch_size, max_batches=config.val_batches or None, device=device
    )
    disp_net.train()
    return metrics


def _write_preview(path: Path, batch: dict[str, Tensor], predictions: dict[str, Any]) -> None:
    try:
        from depthnormal.sfm.preview import training_preview
    except ImportError:  # pragma: no cover - Pillow missing
        return
    training_preview(path, batch, predictions)


def _progress(total: int, start: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm missing
        return None
    return tqdm(total=total, initial=start, unit="step", dynamic_ncols=True)


class _RunLogger:
    """CSV logs (and TensorBoard events when available) of rank 0."""

    def __init__(self, out: Path, enabled: bool, resume: bool, flush_every: int = 25) -> None:
        self.enabled = enabled
        self.flush_every = max(1, flush_every)
        self._train = self._val = None
        self._tb = None
        if not enabled:
            return
        mode = "a" if resume else "w"
        self._train_file = open(out / "train.csv", mode, newline="")  # noqa: SIM115
        self._train = csv.writer(self._train_file)
        if not resume or self._train_file.tell() == 0:
            self._train.writerow(["step", "stage", "total", *TERMS, "seconds"])
        self._val_path = out / "val.csv"
        self._val_mode = mode
        try:
            from torch.utils.tensorboard import SummaryWriter

            self._tb = SummaryWriter(str(out / "tensorboard"))
        except ImportError:
            self._tb = None

    def log_step(
        self, step: int, stage: int, total: Tensor, terms: dict[str, Tensor], seconds: float
    ) -> None:
        if not self.enabled:
            return
        values = [total.item(), *(terms[name].item() for name in TERMS)]
        self._train.writerow([step, stage, *(f"{v:.9g}" for v in values), f"{seconds:.3f}"])
        if step % self.flush_every == 0:
            self._train_file.flush()  # so that a running job's log can be watched
        if self._tb is not None:
            self._tb.add_scalar("loss/total", values[0], step)
            for name, value in zip(TERMS, values[1:], strict=True):
                self._tb.add_scalar(f"loss/{name}", value, step)

    def log_validation(self, step: int, metrics: dict[str, float]) -> None:
        if not self.enabled or not metrics:
            return
        new = not self._val_path.exists() or self._val_mode == "w"
        with open(self._val_path, "w" if new else "a", newline="") as f:
            writer = csv.writer(f)
            if new:
                writer.writerow(["step", *metrics])
            writer.writerow([step, *(f"{v:.6g}" for v in metrics.values())])
        self._val_mode = "a"
        if self._tb is not None:
            for name, value in metrics.items():
                self._tb.add_scalar(f"val/{name}", value, step)

    def close(self) -> None:
        if self.enabled:
            self._train_file.close()
            if self._tb is not None:
                self._tb.close()
