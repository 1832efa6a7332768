"""Speed options of a training step: mixed precision, channels-last, compiled networks and objective, Adam.

Each option leaves what a step computes unchanged up to floating-point rounding:

* ``precision``: ``"bf16"`` or ``"fp16"`` run the two networks under
  :func:`torch.autocast` (convolutions in the half type, on CPUs with AMX/AVX-512
  bfloat16 and on GPUs with tensor cores much faster than float32; on a CPU without
  bfloat16 instructions much slower). ``"auto"`` is ``"bf16"`` where the device computes
  bfloat16 natively (:func:`native_bfloat16`) and ``"fp32"`` elsewhere
  (:func:`resolve_precision`). Their outputs --
  disparities, pose vectors, explainability logits -- are cast back to float32 before
  the objective, so the losses, the d-n layers and the warp compute in float32 as in
  a float32 step (they switch autocast off for themselves anyway). ``"fp16"`` scales
  the loss with a :class:`torch.amp.GradScaler` (its gradients would underflow
  otherwise); bfloat16 has float32's range and needs none. Weights and Adam's moments
  stay float32.
* ``channels_last``: the networks' weights and inputs in NHWC memory order, which
  oneDNN (CPU) and cuDNN convolutions prefer.
* ``compile``: :meth:`torch.nn.Module.compile` of both networks (in place, so their
  ``state_dict`` keys do not change) and :func:`torch.compile` of the objective. The
  first steps of each stage pay the compilation.
* ``compile_objective``: :func:`torch.compile` of the objective only. The networks'
  convolutions gain little from compilation (they are library kernels already), while
  the objective's many small passes -- the d-n layers, gradient matching, smoothness --
  fuse into a few.
* ``adam``: ``"fused"`` (one kernel per parameter group; the default of
  :class:`~depthnormal.sfm.TrainConfig`), ``"foreach"`` (multi-tensor) or ``"for-loop"``
  (torch's own default on the CPU) implementation of the same update.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable
from typing import Any, Literal

import torch
from torch import nn

from depthnormal.losses import DepthNormalLoss

__all__ = [
    "PRECISIONS",
    "AdamImplementation",
    "Precision",
    "make_adam",
    "native_bfloat16",
    "precision_context",
    "resolve_precision",
]

Precision = Literal["fp32", "bf16", "fp16", "auto"]
AdamImplementation = Literal["for-loop", "foreach", "fused"]

#: The concrete ``precision`` choices and the autocast dtype of each (None: no autocast).
PRECISIONS: dict[str, torch.dtype | None] = {"fp32": None, "bf16": torch.bfloat16, "fp16": torch.float16}


def native_bfloat16(device: torch.device) -> bool:
    """Whether ``device`` computes bfloat16 convolutions natively, so that autocast to it pays.

    CUDA: :func:`torch.cuda.is_bf16_supported`. CPU: AMX tiles or AVX-512 BF16
    instructions; without them oneDNN emulates bfloat16 and a step is many times
    slower than in float32.

    Example:
        >>> native_bfloat16(torch.device("meta"))
        False
    """
    if device.type == "cuda":
        return bool(torch.cuda.is_bf16_supported())
    if device.type == "cpu":
        # torch has no public query for these; its private ones are absent from older builds.
        checks = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
        return any(bool(getattr(torch.cpu, name, lambda: False)()) for name in checks)
    return False


def resolve_precision(precision: Precision, device: torch.device) -> Precision:
    """The concrete precision of a step: ``"auto"`` is ``"bf16"`` where native, else ``"fp32"``.

    Example:
        >>> resolve_precision("fp16", torch.device("cpu"))
        'fp16'
        >>> resolve_precision("auto", torch.device("meta"))
        'fp32'
    """
    if precision != "auto":
        return precision
    return "bf16" if native_bfloat16(device) else "fp32"


def precision_context(precision: Precision, device: torch.device) -> contextlib.AbstractContextManager[Any]:
    """The autocast region the networks run in (a no-op for ``"fp32"``).

    Example:
        >>> with precision_context("bf16", torch.device("cpu")):
        ...     torch.nn.Linear(4, 4)(torch.rand(2, 4)).dtype
        torch.bfloat16
    """
    dtype = PRECISIONS[resolve_precision(precision, device)]
    if dtype is None:
        return contextlib.nullcontext()
    return torch.autocast(device.type, dtype=dtype)


def grad_scaler(precision: Precision, device: torch.device) -> torch.amp.GradScaler | None:
    """A gradient scaler for ``"fp16"`` (whose small gradients underflow), else None."""
    if resolve_precision(precision, device) != "fp16":
        return None
    return torch.amp.GradScaler(device.type)


def prepare_networks(networks: Iterable[nn.Module], *, channels_last: bool, compile: bool) -> None:
    """Apply the memory-format and compile options to the networks, in place."""
    for net in networks:
        if channels_last:
            net.to(memory_format=torch.channels_last)
        if compile:
            net.compile()


def compiled_objective(objective: DepthNormalLoss, compile: bool) -> Any:
    """The objective, compiled when asked (its signature is unchanged)."""
    return torch.compile(objective) if compile else objective


def make_adam(
    params: list[nn.Parameter],
    implementation: AdamImplementation,
    *,
    lr: float,
    betas: tuple[float, float],
    eps: float,
) -> torch.optim.Adam:
    """Adam over ``params`` with the chosen implementation of its update.

    Example:
        >>> w = torch.nn.Parameter(torch.ones(3))
        >>> make_adam([w], "foreach", lr=1e-3, betas=(0.9, 0.999), eps=1e-8).defaults["foreach"]
        True
    """
    options: dict[str, Any] = {"lr": lr, "betas": betas, "eps": eps}
    if implementation == "foreach":
        options["foreach"] = True
    elif implementation == "fused":
        options["fused"] = True
    else:
        options["foreach"] = False
    return torch.optim.Adam(params, **options)
