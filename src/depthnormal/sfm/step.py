r"""One training step, its learning rate, and reading the steps the host has not seen.

:func:`training_step` is what :func:`~depthnormal.sfm.train` runs per batch
before the backward pass, :func:`learning_rate_at` its schedule, and
:func:`read_pending` logs the recorded steps and raises for the first one that
diverged (:mod:`~depthnormal.sfm.pending`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor, nn

from depthnormal._checks import disable_checks
from depthnormal.geometry.pose import pose_vec_to_matrix
from depthnormal.losses.objective import DepthNormalLoss
from depthnormal.sfm.acceleration import Precision, precision_context, resolve_precision
from depthnormal.sfm.config import TrainConfig
from depthnormal.sfm.models import DispNet, PoseExpNet, disparity_to_depth
from depthnormal.sfm.pending import PendingSteps
from depthnormal.sfm.runlog import RunLogger

__all__ = ["build_models", "collate", "learning_rate_at", "read_pending", "training_step"]


def build_models(config: TrainConfig) -> tuple[DispNet, PoseExpNet]:
    """The two networks of a run, initialized from ``config.seed``.

    Example:
        >>> disp_net, pose_net = build_models(TrainConfig(net_width=0.125))
        >>> disp_net.width, pose_net.num_sources, pose_net.explainability
        (0.125, 2, True)
    """
    torch.manual_seed(config.seed)
    return _networks(config)


def _networks(config: TrainConfig) -> tuple[DispNet, PoseExpNet]:
    """The two networks of ``config``'s shape, initialized from the global generator as it stands."""
    disp = DispNet(width=config.net_width, head=config.disparity_head)
    pose = PoseExpNet(
        num_sources=config.sequence_length - 1,
        width=config.net_width,
        explainability=config.explainability,
        translation_scale=config.translation_scale,
    )
    return disp, pose


def training_step(
    disp_net: nn.Module,
    pose_net: nn.Module,
    objective: DepthNormalLoss,
    batch: dict[str, Tensor],
    *,
    normalize_depth: bool = False,
    precision: Precision = "fp32",
) -> tuple[Tensor, dict[str, Tensor], dict[str, Any]]:
    """One forward pass of both networks and the objective (no backward pass, no update).

    Args:
        disp_net: the depth network.
        pose_net: the pose and explainability network.
        objective: the stage's objective.
        batch: ``target`` ``(B, 3, H, W)``, ``sources`` ``(B, S, 3, H, W)`` and
            ``intrinsics`` ``(B, 3, 3)``; optionally ``network_target`` and
            ``network_sources`` of the same shapes, which the networks see instead
            while the objective compares ``target`` and ``sources`` (colour jitter,
            :func:`~depthnormal.sfm.augment.augment_batch`).
        normalize_depth: divide each depth map by its per-image mean first (see
            :class:`~depthnormal.sfm.TrainConfig`).
        precision: ``"fp32"``, or ``"bf16"`` / ``"fp16"`` to run the networks under
            autocast; their outputs are cast to float32 before the objective
            (:mod:`depthnormal.sfm.acceleration`); ``"auto"``: ``"bf16"`` where the
            device computes it natively, else ``"fp32"``.

    The pose conversion and the objective run with the value checks off
    (:func:`depthnormal.disable_checks`): non-finite predictions show up in the returned
    terms, which :func:`train` checks at every step.

    Returns:
        ``(total, terms, predictions)``: the total loss, its named terms, and the
        predictions (``depths``, finest first; ``logits``; ``pose_vec``) for previews.

    Example:
        >>> disp_net, pose_net = build_models(TrainConfig(net_width=0.125))
        >>> K = torch.tensor([[30.0, 0.0, 35.5], [0.0, 30.0, 11.5], [0.0, 0.0, 1.0]])
        >>> batch = {"target": torch.rand(1, 3, 24, 72), "sources": torch.rand(1, 2, 3, 24, 72),
        ...          "intrinsics": K[None]}
        >>> total, terms, predictions = training_step(disp_net, pose_net, DepthNormalLoss(), batch)
        >>> total.dim(), len(predictions["depths"])
        (0, 4)
    """
    target, sources, intrinsics = batch["target"], batch["sources"], batch["intrinsics"]
    precision = resolve_precision(precision, target.device)
    network_target = batch.get("network_target", target)
    with precision_context(precision, target.device):
        disparities = disp_net(network_target)
        pose_vec, logits = pose_net(network_target, batch.get("network_sources", sources))
    if precision != "fp32":  # the objective computes in float32 whatever the networks did
        disparities = [d.float() for d in disparities]
        pose_vec = pose_vec.float()
        logits = None if logits is None else [x.float() for x in logits]
    depths = [disparity_to_depth(d) for d in disparities]
    if normalize_depth:
        depths = [d / d.mean(dim=(-2, -1), keepdim=True) for d in depths]
    # The networks' outputs are not validated value by value: a diverging step must reach
    # the trainer's guard, which names the step and the term, and no check may stall a GPU.
    with disable_checks():
        poses = pose_vec_to_matrix(pose_vec, "euler")
        total, terms = objective(target, sources, depths, poses, intrinsics, logits)
    return total, terms, {"depths": depths, "logits": logits, "pose_vec": pose_vec}


def learning_rate_at(config: TrainConfig, step: int) -> float:
    """The learning rate of the step after ``step`` completed ones.

    A linear warm-up over ``warmup_steps``, then ``learning_rate``; the steps from
    ``stage1_steps * (1 - lr_decay_fraction)`` on (stage 2 included) use
    ``learning_rate * lr_decay_factor``. A function of the step and stage 1's length
    only, so resuming is exact and a stage-1 run shares its steps with any stage 2.

    Example:
        >>> config = TrainConfig(learning_rate=1e-3, warmup_steps=4, lr_decay_fraction=0.0)
        >>> [learning_rate_at(config, s) for s in (0, 1, 3, 4, 100)]
        [0.00025, 0.0005, 0.001, 0.001, 0.001]
        >>> config = TrainConfig(learning_rate=1e-3, stage1_steps=8, stage2_steps=2, lr_decay_fraction=0.25)
        >>> [learning_rate_at(config, s) for s in (5, 6, 8, 9)]
        [0.001, 0.0001, 0.0001, 0.0001]
    """
    rate = config.learning_rate
    if step < config.warmup_steps:
        rate = rate * (step + 1) / config.warmup_steps
    if config.lr_decay_fraction > 0 and step >= config.stage1_steps * (1.0 - config.lr_decay_fraction):
        rate = rate * config.lr_decay_factor
    return rate


def collate(items: Sequence[dict[str, Tensor]]) -> dict[str, Tensor]:
    """Stack the tensors of dataset items into a batch (other values are dropped).

    Example:
        >>> batch = collate([{"target": torch.zeros(3, 2, 2), "name": "a"}] * 4)
        >>> list(batch), tuple(batch["target"].shape)
        (['target'], (4, 3, 2, 2))
    """
    return {
        key: torch.stack([item[key] for item in items])
        for key in items[0]
        if isinstance(items[0][key], Tensor)
    }


def read_pending(pending: PendingSteps, logger: RunLogger, losses: list[float], bar: Any) -> None:
    """Read the pending steps: log them, keep their totals, and raise for the first non-finite one."""
    steps, error = pending.drain()
    for logged in steps:
        logger.log_step(logged.step, logged.stage, logged.total, logged.terms, logged.seconds)
        losses.append(logged.total)
    if bar is not None and steps:
        bar.set_postfix(stage=steps[-1].stage, loss=f"{steps[-1].total:.4f}")
    if error is not None:
        raise error
