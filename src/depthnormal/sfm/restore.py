"""Reading a run's checkpoint back, for ``evaluate`` and for ``train --resume``.

:func:`read_run_checkpoint` loads a checkpoint (:func:`~depthnormal.sfm.load_checkpoint`:
``weights_only=True``, format checked) and checks everything a run needs of it
before any work starts, each problem one ``ValueError`` line that names the file:
a missing field, a configuration that is not valid, a step that is negative or
beyond the schedule, weights that do not fit the configuration (another
``net_width``, ``sequence_length`` or ``explainability``), non-finite weights or
optimizer moments, and a malformed random-number-generator state. Weights saved
from a :class:`~torch.nn.parallel.DistributedDataParallel` wrapper (every key
prefixed with ``module.``) are accepted, the prefix removed.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from depthnormal.sfm.checkpoint import load_checkpoint
from depthnormal.sfm.config import TrainConfig
from depthnormal.sfm.models import DispNet, PoseExpNet
from depthnormal.sfm.rng import rng_state_tuples
from depthnormal.sfm.step import _networks

_WHY = {
    "step": "the step it was written at",
    "config": "the run's configuration",
    "disp_net": "the depth network's weights",
    "pose_net": "the pose network's weights",
    "optimizer": "the optimizer's state",
    "rng": "the random-number-generator states",
}


@dataclass
class RunCheckpoint:
    """A checked checkpoint of a run.

    Attributes:
        path: the file.
        step: steps completed when it was written.
        config: the run's configuration.
        disp_net: DispNet's state dict (``module.`` prefixes removed).
        pose_net: PoseExpNet's state dict (None unless read for resuming).
        optimizer: the optimizer's state dict (None unless read for resuming).
        rng: the generator states (None unless read for resuming).
    """

    path: Path
    step: int
    config: TrainConfig
    disp_net: dict[str, Tensor]
    pose_net: dict[str, Tensor] | None = None
    optimizer: dict[str, Any] | None = None
    rng: dict[str, Any] | None = None

    def depth_network(self) -> DispNet:
        """DispNet of the run's width and head with these weights, in evaluation mode.

        Example:
            >>> config = TrainConfig(net_width=0.125, disparity_head="exp")
            >>> weights = DispNet(width=0.125, head="exp").state_dict()
            >>> net = RunCheckpoint(Path("run/checkpoint.pt"), 0, config, weights).depth_network()
            >>> net.head, net.training
            ('exp', False)
        """
        net = DispNet(width=self.config.net_width, head=self.config.disparity_head)
        net.load_state_dict(self.disp_net)
        return net.eval()

    def pose_network(self) -> PoseExpNet:
        """PoseExpNet of the run's configuration with these weights, in evaluation mode.

        Raises:
            ValueError: if the checkpoint was read without the pose network's weights
                (:func:`read_run_checkpoint` with ``pose=False`` and ``resume=False``).

        Example:
            >>> config = TrainConfig(net_width=0.125)
            >>> weights = PoseExpNet(width=0.125).state_dict()
            >>> run = RunCheckpoint(Path("run/checkpoint.pt"), 0, config, {}, pose_net=weights)
            >>> net = run.pose_network()
            >>> net.num_sources, net.training
            (2, False)
        """
        if self.pose_net is None:
            raise ValueError(f"{self.path}: read without the pose network's weights (pass pose=True)")
        _, net = _networks(self.config)
        net.load_state_dict(self.pose_net)
        return net.eval()


def read_run_checkpoint(
    path: str | os.PathLike[str],
    *,
    resume: bool,
    pose: bool = False,
    map_location: str | torch.device = "cpu",
) -> RunCheckpoint:
    """Load and check a run's checkpoint (see the module notes).

    Args:
        path: the checkpoint file.
        resume: also check what resuming needs (pose network, optimizer, RNG states);
            otherwise only what evaluating the depth network needs.
        pose: also read the pose network's weights (what starting a run from the
            checkpoint's weights needs); implied by ``resume``.
        map_location: where to load the tensors.

    Returns:
        A :class:`RunCheckpoint`.

    Raises:
        FileNotFoundError: if ``path`` does not exist.
        ValueError: naming the file and the problem.

    Example:
        >>> import tempfile, pathlib
        >>> from depthnormal.sfm import save_checkpoint
        >>> with tempfile.TemporaryDirectory() as d:
        ...     path = save_checkpoint(pathlib.Path(d) / "ckpt.pt", {"step": -1})
        ...     read_run_checkpoint(path, resume=False)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: .../ckpt.pt is missing 'config' (the run's configuration) and 'disp_net' (...): it
        cannot be evaluated
    """
    p = Path(path)
    state = load_checkpoint(p, map_location=map_location)
    needed = ["step", "config", "disp_net"] + (["pose_net"] if resume or pose else [])
    needed += ["optimizer", "rng"] if resume else []
    missing = [k for k in needed if k not in state]
    if missing:
        names = " and ".join(f"{k!r} ({_WHY[k]})" for k in missing)
        purpose = "resumed" if resume else "trained from" if pose else "evaluated"
        raise ValueError(f"{p} is missing {names}: it cannot be {purpose}")
    if not isinstance(state["config"], dict):
        raise ValueError(f"{p}: its configuration is a {type(state['config']).__name__}, not a dict")
    try:
        config = TrainConfig.from_dict(state["config"])
    except (ValueError, TypeError) as err:
        raise ValueError(f"{p}: its configuration is not valid: {err}") from None
    step = state["step"]
    if type(step) is not int:
        raise ValueError(f"{p}: its step must be an integer, got {step!r}")
    if step < 0:
        raise ValueError(f"{p}: its step is negative ({step})")
    if step > config.total_steps:
        raise ValueError(
            f"{p}: its step {step} is beyond its schedule ({config.stage1_steps} + "
            f"{config.stage2_steps} = {config.total_steps} steps)"
        )
    disp, pose_skeleton = _skeletons(config)
    checked = RunCheckpoint(p, step, config, _weights(p, "disp_net", state["disp_net"], disp, config))
    if resume or pose:
        checked.pose_net = _weights(p, "pose_net", state["pose_net"], pose_skeleton, config)
    if resume:
        checked.optimizer = _optimizer(
            p, state["optimizer"], [*disp.parameters(), *pose_skeleton.parameters()]
        )
        try:
            rng_state_tuples(state["rng"])
        except ValueError as err:
            raise ValueError(f"{p}: {err}") from None
        checked.rng = state["rng"]
    return checked


def _skeletons(config: TrainConfig) -> tuple[nn.Module, nn.Module]:
    """The run's two networks without storage (shapes only; no generator is drawn from)."""
    with torch.random.fork_rng(devices=[]), torch.device("meta"):
        return DispNet(width=config.net_width, head=config.disparity_head), PoseExpNet(
            num_sources=config.sequence_length - 1,
            width=config.net_width,
            explainability=config.explainability,
            translation_scale=config.translation_scale,
        )


def _fit(config: TrainConfig, name: str) -> str:
    if name == "disp_net":
        return f"net_width={config.net_width}"
    return (
        f"net_width={config.net_width}, sequence_length={config.sequence_length}, "
        f"explainability={config.explainability}"
    )


def _weights(p: Path, name: str, weights: Any, model: nn.Module, config: TrainConfig) -> dict[str, Tensor]:
    if not isinstance(weights, dict) or not all(
        isinstance(k, str) and isinstance(v, Tensor) for k, v in weights.items()
    ):
        raise ValueError(f"{p}: {name} is not a state_dict (a dict of named tensors)")
    if weights and all(k.startswith("module.") for k in weights):  # saved from a DDP wrapper
        weights = {k.removeprefix("module."): v for k, v in weights.items()}
    expected = model.state_dict()
    missing = [k for k in expected if k not in weights]
    unexpected = [k for k in weights if k not in expected]
    if missing or unexpected:
        parts = [f"{len(missing)} missing ({missing[0]!r}, ...)"] if missing else []
        parts += [f"{len(unexpected)} unexpected ({unexpected[0]!r}, ...)"] if unexpected else []
        raise ValueError(
            f"{p}: the {name} weights do not fit its configuration ({_fit(config, name)}): "
            f"{' and '.join(parts)} keys"
        )
    for key, tensor in expected.items():
        if weights[key].shape != tensor.shape:
            raise ValueError(
                f"{p}: the {name} weights do not fit its configuration ({_fit(config, name)}): "
                f"{key!r} has shape {tuple(weights[key].shape)} in the file, {tuple(tensor.shape)} "
                "for that configuration"
            )
    for key, tensor in weights.items():
        _check_finite(p, "weights", f"{name} {key!r}", tensor)
    return weights


def _check_finite(p: Path, kind: str, what: str, tensor: Tensor) -> None:
    if tensor.is_floating_point():
        bad = int((~torch.isfinite(tensor)).sum())
        if bad:
            raise ValueError(
                f"{p}: non-finite {kind}: {what} has {bad} NaN or infinite values (of {tensor.numel()})"
            )


def _optimizer(p: Path, state: Any, params: list[nn.Parameter]) -> dict[str, Any]:
    groups = state.get("param_groups") if isinstance(state, dict) else None
    moments = state.get("state") if isinstance(state, dict) else None
    if not isinstance(groups, list) or not isinstance(moments, dict) or len(groups) != 1:
        raise ValueError(f"{p}: its optimizer state is not the state_dict of the trainer's Adam optimizer")
    indices = groups[0].get("params") if isinstance(groups[0], dict) else None
    if not isinstance(indices, list) or len(indices) != len(params):
        count = len(indices) if isinstance(indices, list) else "no"
        raise ValueError(
            f"{p}: its optimizer state has {count} parameters, the networks of its configuration "
            f"{len(params)}"
        )
    for index, param in zip(indices, params, strict=True):
        for key, value in (moments.get(index) or {}).items():
            if not isinstance(value, Tensor):
                continue
            if key in ("exp_avg", "exp_avg_sq") and value.shape != param.shape:
                raise ValueError(
                    f"{p}: its optimizer state does not fit the networks: {key} of parameter {index} "
                    f"has shape {tuple(value.shape)}, the parameter {tuple(param.shape)}"
                )
            _check_finite(p, "optimizer state", f"{key} of parameter {index}", value)
    return state
