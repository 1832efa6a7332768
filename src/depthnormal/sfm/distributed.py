"""Distributed data-parallel training under ``torchrun``.

With ``WORLD_SIZE > 1`` in the environment (as ``torchrun`` sets it) the process
group is initialized (backend ``nccl`` where CUDA is available, ``gloo`` on the
CPU), the networks are wrapped in
:class:`~torch.nn.parallel.DistributedDataParallel`, which averages the gradients
so that the replicas stay identical, and each process takes its own share of each
step's snippets (:class:`~depthnormal.sfm.StepBatchSampler`). With
``--device cuda`` each process takes the GPU of its ``LOCAL_RANK``. Rank 0 writes
the logs, previews and checkpoints, and only rank 0 of the ``depthnormal``
command prints (other ranks print only their errors, prefixed with their rank).
"""

from __future__ import annotations

import os

import torch
import torch.distributed as dist
from torch import nn


def rank_and_world_size() -> tuple[int, int]:
    """This process's rank and the number of processes; initializes the process group when needed.

    Example:
        >>> rank_and_world_size()  # a single process
        (0, 1)
    """
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return 0, 1
    if not dist.is_initialized():
        dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    return dist.get_rank(), dist.get_world_size()


def wrap(module: nn.Module, world_size: int) -> nn.Module:
    """``module`` in :class:`~torch.nn.parallel.DistributedDataParallel` when ``world_size > 1``.

    Example:
        >>> net = nn.Linear(2, 1)
        >>> wrap(net, 1) is net
        True
    """
    return nn.parallel.DistributedDataParallel(module) if world_size > 1 else module


def unwrap(module: nn.Module) -> nn.Module:
    """The network inside a :class:`~torch.nn.parallel.DistributedDataParallel` wrapper (else itself).

    Example:
        >>> net = nn.Linear(2, 1)
        >>> unwrap(net) is net
        True
    """
    return module.module if isinstance(module, nn.parallel.DistributedDataParallel) else module


def any_rank(flag: bool, world_size: int, device: torch.device | str = "cpu") -> bool:
    """Whether ``flag`` is True on any process (a max-reduction; ``flag`` itself in a single process).

    Example:
        >>> any_rank(True, 1), any_rank(False, 1)
        (True, False)
    """
    if world_size <= 1:
        return flag
    value = torch.tensor([1.0 if flag else 0.0], device=device)
    dist.all_reduce(value, op=dist.ReduceOp.MAX)
    return bool(value.item())


def process_rank() -> int:
    """This process's rank under ``torchrun`` (``RANK``), 0 otherwise; initializes nothing.

    Example:
        >>> process_rank()
        0
    """
    return int(os.environ.get("RANK", "0")) if int(os.environ.get("WORLD_SIZE", "1")) > 1 else 0


def barrier(world_size: int) -> None:
    """Wait for every process (nothing to wait for in a single process).

    Example:
        >>> barrier(1)
    """
    if world_size > 1:
        dist.barrier()
