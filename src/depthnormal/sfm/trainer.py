r"""The paper's training: DispNet + PoseExpNet under the two-stage schedule.

Stage 1 (``stage1_steps``) minimizes the photometric objective of Eq. 7, stage 2
(``stage2_steps``) the full objective of Eq. 9 (:meth:`TrainConfig.stage_objective
<depthnormal.sfm.TrainConfig.stage_objective>`). Each step: DispNet predicts
disparity at four scales, depth is its reciprocal (divided by its per-image mean
with ``normalize_depth``), PoseExpNet predicts the pose 6-vectors (read with the
``"euler"`` parametrization) and explainability logits, the objective is
backpropagated through both networks, and Adam updates them at the learning rate
of :func:`learning_rate_at`.

A run directory receives ``config.json``, ``train.csv`` and ``val.csv``
(:mod:`~depthnormal.sfm.runlog`), preview PNGs, and ``checkpoint.pt``
(:mod:`~depthnormal.sfm.checkpoint`: models, optimizer, step, RNG states and
configuration, written atomically).

**Before any work** :func:`train` checks everything it can: the device, the
checkpoint to resume (:mod:`~depthnormal.sfm.restore`) and whether it may continue
as this configuration, the run directory (:mod:`~depthnormal.sfm.rundir`: a folder
that already holds a run is not overwritten without ``overwrite=True``), and the
data. Only then does it write ``config.json``, so a run refused for any of these
reasons leaves the run directory as it was.

**The divergence guard.** Every step checks that each loss term is finite (before
the backward pass) and that the gradients of both networks are (before the
update), and the weights are checked before each validation, preview and
checkpoint; the first failure stops the run with a
:class:`TrainingDivergedError` that names the step (as ``train.csv`` counts them)
and the term or network, and the last checkpoint written, which holds finite
weights, is kept.

**Exact resumption.** The batch of every step is a pure function of the seed and
the step (:class:`~depthnormal.sfm.StepBatchSampler`), the learning rate a
function of the step, and a checkpoint holds every other state, so on the CPU a
run resumed from a checkpoint produces the same losses, step for step, as the run
that was never interrupted.

**Distributed training** under ``torchrun``: see :mod:`~depthnormal.sfm.distributed`.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn
from torch.utils.data import DataLoader, Dataset

from depthnormal.losses.objective import DepthNormalLoss
from depthnormal.sfm.acceleration import (
    compiled_objective,
    grad_scaler,
    make_adam,
    prepare_networks,
    resolve_precision,
)
from depthnormal.sfm.augment import augment_batch, augmentation_generator
from depthnormal.sfm.checkpoint import remove_stale_temporaries, save_checkpoint, save_config
from depthnormal.sfm.config import TrainConfig
from depthnormal.sfm.data.build import build_datasets
from depthnormal.sfm.distributed import barrier, rank_and_world_size, unwrap, wrap
from depthnormal.sfm.evaluate import evaluate_dataset
from depthnormal.sfm.guard import (
    FiniteOutputs,
    TrainingDivergedError,
    check_outputs,
    check_weights,
)
from depthnormal.sfm.models import DispNet, PoseExpNet
from depthnormal.sfm.pending import PendingSteps
from depthnormal.sfm.preflight import (
    check_compilable,
    initial_weights,
    require_pillow,
    resumable_checkpoint,
    run_device,
)
from depthnormal.sfm.preview import training_preview
from depthnormal.sfm.rng import capture_rng_state, restore_rng_state
from depthnormal.sfm.rundir import check_run_dir, clear_run, same_run
from depthnormal.sfm.runlog import RunLogger, progress_bar
from depthnormal.sfm.sampler import StepBatchSampler
from depthnormal.sfm.step import build_models, collate, learning_rate_at, read_pending, training_step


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

    Example:
        >>> nets = DispNet(width=0.125), PoseExpNet(width=0.125)
        >>> result = TrainResult(3, [1.0, 0.9, 0.8], None, {}, False, 1.5, *nets)
        >>> result.steps, result.losses[-1]
        (3, 0.8)
    """

    steps: int
    losses: list[float]
    checkpoint: Path | None
    validation: dict[str, float]
    stopped_early: bool
    seconds: float
    disp_net: DispNet
    pose_net: PoseExpNet


def _validate(
    disp_net: nn.Module, val_set: Dataset, config: TrainConfig, device: torch.device
) -> dict[str, float]:
    disp_net.eval()
    metrics = evaluate_dataset(
        disp_net, val_set, batch_size=config.batch_size, max_batches=config.val_batches or None, device=device
    )
    disp_net.train()
    return metrics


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
            "step": step,
            "disp_net": disp_net.state_dict(),
            "pose_net": pose_net.state_dict(),
            "optimizer": optimizer.state_dict(),
            "rng": capture_rng_state(),
            "config": config.to_dict(),
        },
    )


def train(
    config: TrainConfig,
    *,
    resume: str | os.PathLike[str] | None = None,
    progress: bool = True,
    datasets: tuple[Dataset, Dataset | None] | None = None,
    overwrite: bool = False,
) -> TrainResult:
    """Run (or resume) the two-stage training described by ``config``.

    Args:
        config: the run's configuration; ``out_dir`` receives logs and checkpoints.
        resume: a checkpoint to continue from; its configuration must equal ``config``
            up to logging and budget fields, except that a checkpoint still in stage 1
            may continue under different stage-2 objective options
            (:func:`~depthnormal.sfm.checkpoint.check_resumable`).
        progress: show a tqdm progress bar (when tqdm is installed).
        datasets: ``(train_set, val_set)`` to use instead of
            :func:`~depthnormal.sfm.data.build_datasets` of ``config``: your own data,
            or sets shared by several runs. Training items need the ``target``,
            ``sources`` and ``intrinsics`` keys of
            :class:`~depthnormal.synthetic.SyntheticSnippets` items, validation items
            the keys of :class:`~depthnormal.synthetic.SyntheticEvaluation` items;
            ``val_set`` may be None.
        overwrite: replace the run that ``out_dir`` holds (its run files are deleted
            first). Without it a folder that holds a run is refused, unless ``resume``
            is that run's own checkpoint.

    Returns:
        A :class:`TrainResult`.

    Raises:
        TrainingDivergedError: when a loss term, a gradient or the weights become NaN or infinite.
        ValueError: before any work, naming the problem: a device that is not available,
            an unusable ``out_dir`` or one that holds another run, a checkpoint that is
            damaged or of another format or configuration, an empty dataset.

    Example:
        >>> import dataclasses, tempfile
        >>> from depthnormal.sfm import QUICK
        >>> with tempfile.TemporaryDirectory() as d:
        ...     config = dataclasses.replace(
        ...         QUICK, height=24, width=72, net_width=0.125, train_sequences=1, frames_per_sequence=3,
        ...         val_sequences=0, batch_size=1, stage1_steps=1, stage2_steps=1, out_dir=d)
        ...     result = train(config, progress=False)
        ...     written = sorted(p.name for p in result.checkpoint.parent.iterdir())
        ...     [name for name in written if name.endswith((".pt", ".json", ".csv"))]
        ['checkpoint.pt', 'config.json', 'train.csv']
        >>> result.steps, len(result.losses)
        (2, 2)
    """
    # Everything that can refuse the run is checked first: a refused run writes nothing.
    rank, world = rank_and_world_size()
    device = run_device(config, world)
    check_compilable(config, device)
    if config.data != "synthetic" and datasets is None:
        require_pillow("reading KITTI images" if config.data == "kitti" else "reading the frames")
    restored = resumable_checkpoint(resume, config, device)
    initial = initial_weights(config, device) if restored is None else None
    out = Path(config.out_dir)
    check_run_dir(out, resume=Path(resume) if resume is not None else None, overwrite=overwrite)
    own_run = resume is not None and same_run(out, Path(resume))

    train_set, val_set = build_datasets(config) if datasets is None else datasets
    if len(train_set) == 0:  # type: ignore[arg-type]
        raise ValueError("the training set is empty")
    step = restored.step if restored is not None else 0
    sampler = StepBatchSampler(
        len(train_set),  # type: ignore[arg-type]
        config.batch_size,
        seed=config.seed,
        start_step=step,
        end_step=config.total_steps,
        rank=rank,
        world_size=world,
    )
    disp_net, pose_net = build_models(config)
    disp_net.to(device)
    pose_net.to(device)
    params = [*disp_net.parameters(), *pose_net.parameters()]
    optimizer = make_adam(
        params, config.adam, lr=config.learning_rate, betas=(config.beta1, config.beta2), eps=config.adam_eps
    )
    if initial is not None:  # fine-tuning: the weights only; the optimizer and the schedule start afresh
        disp_net.load_state_dict(initial.disp_net)
        pose_net.load_state_dict(initial.pose_net)  # type: ignore[arg-type]
    if restored is not None:
        disp_net.load_state_dict(restored.disp_net)
        pose_net.load_state_dict(restored.pose_net)  # type: ignore[arg-type]
        try:
            optimizer.load_state_dict(restored.optimizer)  # type: ignore[arg-type]
        except (ValueError, KeyError, TypeError) as err:
            raise ValueError(f"{resume}: its optimizer state does not fit: {err}") from None
        restore_rng_state(restored.rng)  # type: ignore[arg-type]

    # From here on the run directory is written (once every process has passed its checks).
    barrier(world)
    if rank == 0:
        if overwrite and not own_run:
            clear_run(out)
        out.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(out)
        save_config(out / "config.json", config)
    disp_net, pose_net = wrap(disp_net, world), wrap(pose_net, world)
    prepare_networks([disp_net, pose_net], channels_last=config.channels_last, compile=config.compile)
    nets = {"disp_net": disp_net, "pose_net": pose_net}
    compile_objective = config.compile or config.compile_objective
    objectives = {
        s: compiled_objective(DepthNormalLoss(config.stage_objective(s)), compile_objective) for s in (1, 2)
    }
    precision = resolve_precision(config.precision, device)  # "auto" decided once, here
    scaler = grad_scaler(precision, device)
    loader = DataLoader(
        train_set,
        batch_sampler=sampler,
        num_workers=config.num_workers,
        collate_fn=collate,
        pin_memory=device.type == "cuda",  # pinned batches copy to the GPU asynchronously
    )
    logger = RunLogger(
        out, enabled=rank == 0, resume=resume is not None, flush_every=config.log_every, start_step=step
    )
    bar = progress_bar(config.total_steps, step, enabled=progress and rank == 0)
    losses: list[float] = []
    validation: dict[str, float] = {}
    stopped_early = False
    kept = step if own_run else None  # the step of the checkpoint in out_dir
    pending = PendingSteps(list(nets), world)
    started = time.perf_counter()

    def clock() -> float:
        return time.perf_counter() - started

    try:
        for indices_batch in loader:
            batch = {k: v.to(device, non_blocking=True) for k, v in indices_batch.items()}
            if config.flip_augment or config.zoom_augment or config.color_augment:
                draws = augmentation_generator(config.seed, step, rank)  # a function of the step: resumable
                batch = augment_batch(
                    batch,
                    draws,
                    flip=config.flip_augment,
                    zoom=config.zoom_augment,
                    color=config.color_augment,
                )
            if config.channels_last:
                for key in {"target", "network_target"} & set(batch):
                    batch[key] = batch[key].contiguous(memory_format=torch.channels_last)
            stage = 1 if step < config.stage1_steps else 2
            disp_net.train()
            pose_net.train()
            total, terms, predictions = training_step(
                disp_net,
                pose_net,
                objectives[stage],
                batch,
                normalize_depth=config.normalize_depth,
                precision=precision,
            )
            optimizer.zero_grad(set_to_none=True)
            if scaler is None:
                total.backward()
            else:  # float16: scaled so that small gradients do not underflow, unscaled before use
                scaler.scale(total).backward()
                scaler.unscale_(optimizer)
            # Recorded on the device, read every log_every steps: no host sync in the step.
            # float16's scaler skips steps with non-finite gradients itself.
            pending.record(step + 1, stage, total, terms, nets if scaler is None else None, clock())
            if config.max_grad_norm is not None:
                torch.nn.utils.clip_grad_norm_(params, config.max_grad_norm)
            for group in optimizer.param_groups:  # a function of the step alone, so resuming is exact
                group["lr"] = learning_rate_at(config, step)
            if scaler is None:
                optimizer.step()
            else:
                scaler.step(optimizer)
                scaler.update()
            step += 1
            if bar is not None:
                bar.update(1)
            finished = step == config.total_steps
            over_budget = (
                config.max_minutes is not None and (time.perf_counter() - started) > 60 * config.max_minutes
            )
            end = finished or over_budget
            validate = val_set is not None and ((config.val_every and step % config.val_every == 0) or end)
            preview = (config.preview_every and step % config.preview_every == 0) or end
            save = (config.checkpoint_every and step % config.checkpoint_every == 0) or end
            if validate or preview or save or step % config.log_every == 0:  # save covers the end
                read_pending(pending, logger, losses, bar)  # raises for the first non-finite step
            if validate or preview or save:  # nothing may see weights the update made non-finite
                check_weights(step, stage, nets)
            if rank == 0:
                if validate:
                    guarded = FiniteOutputs(unwrap(disp_net), step, stage)
                    validation = _validate(guarded, val_set, config, device)  # type: ignore[arg-type]
                    logger.log_validation(step, validation)
                if preview:
                    training_preview(out / f"preview_{step:06d}.png", batch, predictions)
                if save:
                    check_outputs(step, stage, unwrap(disp_net), unwrap(pose_net), batch)
                    logger.sync()  # every step up to the checkpoint is on disk before it
                    _save(out / "checkpoint.pt", unwrap(disp_net), unwrap(pose_net), optimizer, step, config)
            if save:
                kept = step
            if over_budget and not finished:
                stopped_early = True
                break
    except TrainingDivergedError as err:
        where = out / "checkpoint.pt"
        note = (
            f"the last checkpoint, {where} (step {kept}), is kept"
            if kept is not None
            else "no checkpoint was written"
        )
        raise TrainingDivergedError(f"{err}; stopping: {note}") from None
    finally:
        if bar is not None:
            bar.close()
        logger.close()
    barrier(world)
    return TrainResult(
        steps=step,
        losses=losses,
        checkpoint=(out / "checkpoint.pt") if rank == 0 else None,
        validation=validation,
        stopped_early=stopped_early,
        seconds=time.perf_counter() - started,
        disp_net=unwrap(disp_net),  # type: ignore[arg-type]
        pose_net=unwrap(pose_net),  # type: ignore[arg-type]
    )
