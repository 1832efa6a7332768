"""What a run checks before any work: device, compilation, Pillow for images, the checkpoints to read.

The checkpoints are the one to resume from and the one whose weights start a fine-tuning run
(``init_from``).
"""

from __future__ import annotations

import os

import torch

from depthnormal.sfm.checkpoint import check_resumable
from depthnormal.sfm.config import TrainConfig
from depthnormal.sfm.restore import RunCheckpoint, read_run_checkpoint


def run_device(config: TrainConfig, world_size: int) -> torch.device:
    """The run's device; ``ValueError`` before any work when it is not available."""
    if config.device == "cpu":
        return torch.device("cpu")
    if not torch.cuda.is_available():
        why = "this torch is built without CUDA" if torch.version.cuda is None else "no CUDA GPU is visible"
        raise ValueError(
            f"device 'cuda' was asked for, but {why} (torch {torch.__version__}): use --device cpu"
        )
    device = torch.device("cuda")
    if world_size > 1:  # one GPU per process under torchrun
        index = int(os.environ.get("LOCAL_RANK", "0"))
        torch.cuda.set_device(index)
        device = torch.device("cuda", index)
    if config.precision == "bf16" and not torch.cuda.is_bf16_supported():
        raise ValueError(
            f"precision 'bf16' was asked for, but {torch.cuda.get_device_name(device)} has no bfloat16 "
            "support: use --precision fp16 (or fp32)"
        )
    return device


def _probe(x: torch.Tensor) -> torch.Tensor:
    return x * 2.0 + 1.0


def check_compilable(config: TrainConfig, device: torch.device) -> None:
    """With ``compile`` or ``compile_objective``, compile a one-line function on ``device`` first.

    ``torch.compile`` fails only when a compiled function first runs -- in a run, its
    first step, after the data are built and the run folder written -- and with a long
    traceback (on a CPU, typically: no C++ compiler). This probe fails before any work,
    as a ``ValueError`` that names the option; it costs a few seconds, only when asked.
    """
    if not (config.compile or config.compile_objective):
        return
    flag = "--compile" if config.compile else "--compile-objective"
    try:
        torch.compile(_probe, fullgraph=True)(torch.ones(4, device=device))
    except Exception as error:  # whatever inductor raises: reported, with its first line
        why = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ValueError(
            f"{flag} was asked for, but torch.compile does not work here ({why}); "
            f"on a CPU it needs a C++ compiler (set CXX to one), or run without {flag}"
        ) from error


class MissingDependencyError(ImportError):
    """An optional package that a command needs is not installed; the message says what to install.

    Example:
        >>> str(MissingDependencyError("x needs Pillow"))
        'x needs Pillow'
    """


def require_pillow(purpose: str) -> None:
    """Raise :class:`MissingDependencyError` saying what to install when Pillow is missing.

    Example:
        >>> require_pillow("reading KITTI images")  # Pillow is installed here
    """
    try:
        import PIL.Image  # noqa: F401
    except ImportError:
        raise MissingDependencyError(
            f"{purpose} needs Pillow, which is not installed: pip install 'depthnormal[sfm]'"
        ) from None


def resumable_checkpoint(
    resume: str | os.PathLike[str] | None, config: TrainConfig, device: torch.device
) -> RunCheckpoint | None:
    """The checked checkpoint to resume from, or None; ``ValueError`` unless it can continue as ``config``."""
    if resume is None:
        return None
    restored = read_run_checkpoint(resume, resume=True, map_location=device)
    check_resumable(restored.config, config, restored.step)
    if restored.step >= config.total_steps:
        raise ValueError(
            f"{resume} is at step {restored.step}, which this schedule ({config.stage1_steps} + "
            f"{config.stage2_steps} steps) has already reached: raise --stage2-steps to train further"
        )
    return restored


#: The fields that decide the networks' shapes: weights fit a run only where these agree.
_ARCHITECTURE = ("net_width", "sequence_length", "explainability")


def initial_weights(config: TrainConfig, device: torch.device) -> RunCheckpoint | None:
    """The checked checkpoint of ``config.init_from`` (None without one).

    Raises:
        ValueError: naming ``init_from`` and the file, when it is missing, damaged, or
            its networks do not fit ``config`` (another ``net_width``, ``sequence_length``
            or ``explainability``).

    Example:
        >>> import dataclasses
        >>> from depthnormal.sfm import QUICK
        >>> config = dataclasses.replace(QUICK, init_from="no/such/checkpoint.pt")
        >>> initial_weights(config, torch.device("cpu"))
        Traceback (most recent call last):
        ...
        ValueError: init_from: no/such/checkpoint.pt does not exist
    """
    if config.init_from is None:
        return None
    path = config.init_from
    if not os.path.isfile(path):
        raise ValueError(
            f"init_from: {path} does not exist"
            if not os.path.exists(path)
            else f"init_from: {path} is not a file"
        )
    try:
        initial = read_run_checkpoint(path, resume=False, pose=True, map_location=device)
    except ValueError as err:
        raise ValueError(f"init_from: {err}") from None
    different = [
        f"{name}={getattr(initial.config, name)!r} there, {getattr(config, name)!r} here"
        for name in _ARCHITECTURE
        if getattr(initial.config, name) != getattr(config, name)
    ]
    if different:
        raise ValueError(f"init_from: the networks of {path} do not fit this run: {'; '.join(different)}")
    return initial
