"""The divergence guard of the trainer: loss terms, gradients and weights must stay finite.

Every step's loss terms and both networks' gradient norms (after the backward
pass, before the update) are recorded on the device and read in batches
(:class:`~depthnormal.sfm.pending.PendingSteps`, which names the first step whose
term or gradient is not finite); :func:`check_weights` runs before anything
outside the training step uses the weights (validation, previews, checkpoints),
:class:`FiniteOutputs` on the depth network's predictions during validation, and
:func:`check_outputs` on both networks' predictions for the step's batch before a
checkpoint is written, so that a checkpoint the guard lets through holds a
network that still predicts finite values. The training step runs the objective
with the library's value checks off (:func:`depthnormal.disable_checks`), so these
checks, which name the step and the term, are the ones that fire.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn


class TrainingDivergedError(RuntimeError):
    """A loss term, a gradient or the weights became NaN or infinite; the message names the step and the term.

    The step is counted as ``train.csv`` counts them (the first step is 1); the
    message also says which checkpoint was kept.

    Example:
        >>> raise TrainingDivergedError("step 3 (stage 1): loss term 'smoothness' is nan; stopping")
        Traceback (most recent call last):
        ...
        depthnormal.sfm.guard.TrainingDivergedError: step 3 (stage 1): loss term 'smoothness' is nan; stopping
    """


def _norm(tensors: list[Tensor]) -> Tensor:
    """The 2-norm of all ``tensors`` together (non-finite when any value is), in few kernels."""
    if not tensors:
        return torch.zeros(())
    total_norm = getattr(torch.nn.utils, "get_total_norm", None)  # torch >= 2.6: fused per device
    if total_norm is not None:
        return total_norm([t.detach() for t in tensors], 2.0)
    return torch.linalg.vector_norm(
        torch.stack([torch.linalg.vector_norm(t.detach().float()) for t in tensors])
    )


def gradient_norm(net: nn.Module) -> Tensor:
    """The 2-norm of ``net``'s gradients together, on their device: not finite when any gradient is.

    Example:
        >>> net = nn.Linear(3, 1)
        >>> net(torch.ones(1, 3)).sum().backward()
        >>> float(gradient_norm(net)) == float(torch.cat([net.weight.grad.flatten(), net.bias.grad]).norm())
        True
    """
    return _norm([q.grad for q in net.parameters() if q.grad is not None])


def check_weights(step: int, stage: int, nets: dict[str, nn.Module]) -> None:
    """Raise :class:`TrainingDivergedError` when the update left a network's weights non-finite."""
    for name, net in nets.items():
        finite = [torch.isfinite(q.detach()).all() for q in net.parameters()]
        if finite and not bool(torch.stack(finite).all()):
            raise TrainingDivergedError(
                f"step {step} (stage {stage}): the update made the weights of {name} non-finite "
                "(loss terms and gradients finite)"
            )


def check_outputs(
    step: int, stage: int, disp_net: nn.Module, pose_net: nn.Module, batch: dict[str, Tensor]
) -> None:
    """Raise :class:`TrainingDivergedError` when the updated networks predict non-finite values for ``batch``.

    A forward pass without gradients (the networks have no batch statistics or dropout,
    so it changes nothing).
    """
    with torch.no_grad():
        outputs = {
            "disp_net": disp_net(batch["target"]),
            "pose_net": pose_net(batch["target"], batch["sources"]),
        }
    for name, out in outputs.items():
        flat = [t for t in _flatten(out) if isinstance(t, Tensor)]
        if not all(bool(torch.isfinite(t).all()) for t in flat):
            raise TrainingDivergedError(
                f"step {step} (stage {stage}): after the update {name} predicts non-finite values "
                "(loss terms, gradients and weights finite)"
            )


def _flatten(value: object) -> list[object]:
    if isinstance(value, (list, tuple)):
        return [x for v in value for x in _flatten(v)]
    return [value]


class FiniteOutputs(nn.Module):
    """``net`` whose outputs must be finite: validation of a diverged network stops with the step.

    Example:
        >>> guarded = FiniteOutputs(nn.Identity(), step=4, stage=2)
        >>> guarded(torch.ones(1)).tolist()
        [1.0]
        >>> guarded(torch.tensor([float("nan")]))
        Traceback (most recent call last):
        ...
        depthnormal.sfm.guard.TrainingDivergedError: step 4 (stage 2): the depth network predicts non-finite values on the validation images
    """  # noqa: E501

    def __init__(self, net: nn.Module, step: int, stage: int) -> None:
        super().__init__()
        self.net, self.step, self.stage = net, step, stage

    def forward(self, x: Tensor) -> Tensor | list[Tensor]:
        """``net(x)``, checked."""
        out = self.net(x)
        outputs = out if isinstance(out, (list, tuple)) else [out]
        if not all(bool(torch.isfinite(o).all()) for o in outputs):
            raise TrainingDivergedError(
                f"step {self.step} (stage {self.stage}): the depth network predicts non-finite values "
                "on the validation images"
            )
        return out
