"""The steps whose values the host has not read yet: a training step without host syncs.

Reading a loss on the host (``.item()``, ``bool(...)``) waits for the GPU to finish
the step, so a trainer that checks or logs every step's loss serializes the host
with the device. The trainer therefore records each step's loss terms and its
networks' gradient norms here, as tensors on the device, and reads all the pending
steps with one copy (:meth:`PendingSteps.drain`) every ``log_every`` steps and
before anything outside the step uses the weights (validation, previews,
checkpoints). The divergence guard runs on what is read: it names the first step
whose loss term or gradient was not finite, exactly as a check of every step would,
and because no checkpoint is written before the steps in front of it are read, the
last checkpoint still holds weights from before that step.

Under ``torchrun`` the reads happen at the same steps on every process, and a
non-finite value on any process stops every process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from depthnormal.losses.objective import TERMS
from depthnormal.sfm.distributed import any_rank
from depthnormal.sfm.guard import TrainingDivergedError, gradient_norm

__all__ = ["LoggedStep", "PendingSteps"]


@dataclass(frozen=True)
class LoggedStep:
    """One step as read on the host.

    Attributes:
        step: the step, counted as ``train.csv`` counts them (the first is 1).
        stage: 1 or 2.
        total: the total loss.
        terms: the weighted terms, in the order of :data:`~depthnormal.losses.TERMS`.
        seconds: wall-clock seconds since the loop started, when the step was recorded.
    """

    step: int
    stage: int
    total: float
    terms: tuple[float, ...]
    seconds: float


@dataclass(frozen=True)
class _Recorded:
    step: int
    stage: int
    values: Tensor  # total, then TERMS, then one gradient norm per network
    checked: bool  # whether the gradient norms were recorded (not under a float16 gradient scaler)
    seconds: float


class PendingSteps:
    """Steps recorded on the device, read together; see the module documentation.

    Args:
        networks: the names of the networks whose gradient norms are recorded, in order.
        world_size: processes under ``torchrun`` (1: one process).

    Example:
        >>> pending = PendingSteps(["disp_net"])
        >>> net = nn.Linear(2, 1)
        >>> net(torch.ones(1, 2)).sum().backward()
        >>> terms = {name: torch.tensor(0.25) for name in TERMS}
        >>> pending.record(1, 1, torch.tensor(1.5), terms, {"disp_net": net}, seconds=0.1)
        >>> steps, error = pending.drain()
        >>> steps[0].step, steps[0].total, error is None, len(pending)
        (1, 1.5, True, 0)
        >>> terms["smoothness"] = torch.tensor(float("nan"))
        >>> pending.record(2, 1, torch.tensor(float("nan")), terms, {"disp_net": net}, seconds=0.2)
        >>> steps, error = pending.drain()
        >>> steps, str(error)
        ([], "step 2 (stage 1): loss term 'smoothness' is nan")
    """

    def __init__(self, networks: list[str], world_size: int = 1) -> None:
        self.networks = list(networks)
        self.world_size = world_size
        self._recorded: list[_Recorded] = []

    def __len__(self) -> int:
        return len(self._recorded)

    def record(
        self,
        step: int,
        stage: int,
        total: Tensor,
        terms: dict[str, Tensor],
        nets: dict[str, nn.Module] | None,
        seconds: float,
    ) -> None:
        """Keep a step's loss terms and, with ``nets``, its gradients' norms (after backward).

        Nothing is read on the host: the values stay where they were computed.
        """
        losses = [total, *(terms[name] for name in TERMS)]
        if nets is not None:
            norms = [gradient_norm(nets[name]) for name in self.networks]
        else:
            norms = [total.new_zeros(()) for _ in self.networks]
        values = torch.stack([v.detach().float().reshape(()) for v in (*losses, *norms)])
        self._recorded.append(_Recorded(step, stage, values, nets is not None, seconds))

    def drain(self) -> tuple[list[LoggedStep], TrainingDivergedError | None]:
        """Read every pending step with one copy to the host.

        Returns:
            ``(steps, error)``: the steps up to (not including) the first whose loss term
            or gradient is not finite, and the error that names it (None when every
            step is finite, on every process).
        """
        recorded, self._recorded = self._recorded, []
        if not recorded:
            return [], None
        values = torch.stack([r.values for r in recorded])
        host = values.cpu()  # the one host read of these steps
        steps: list[LoggedStep] = []
        error: TrainingDivergedError | None = None
        for r, row in zip(recorded, host.tolist(), strict=True):
            error = self._non_finite(r, row)
            if error is not None:
                break
            steps.append(LoggedStep(r.step, r.stage, row[0], tuple(row[1 : 1 + len(TERMS)]), r.seconds))
        elsewhere = any_rank(error is not None, self.world_size, values.device)
        if elsewhere and error is None:
            error = TrainingDivergedError("a loss term or a gradient is not finite on another process")
        return steps, error

    def _non_finite(self, r: _Recorded, row: list[float]) -> TrainingDivergedError | None:
        where = f"step {r.step} (stage {r.stage})"
        named = [*zip(TERMS, row[1 : 1 + len(TERMS)], strict=True), ("total", row[0])]
        for name, value in named:
            if not math.isfinite(value):
                return TrainingDivergedError(f"{where}: loss term {name!r} is {value}")
        if r.checked:
            for name, value in zip(self.networks, row[1 + len(TERMS) :], strict=True):
                if not math.isfinite(value):
                    return TrainingDivergedError(
                        f"{where}: the gradient of {name} is {value} (every loss term finite)"
                    )
        return None
