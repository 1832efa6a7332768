"""The batch order of a run: a pure function of the seed and the step.

Epoch ``e`` visits the dataset in the order ``randperm(n)`` drawn from a
generator seeded with ``seed * 1000003 + e``; step ``t`` of the run takes the next
``batch_size * world_size`` indices of that order (an incomplete tail is
dropped), and process ``rank`` takes its ``batch_size`` of them. Since the batch
of a step depends on nothing else, a run resumed at step ``t`` needs no sampler
state to see the batches an uninterrupted run would have seen.
"""

from __future__ import annotations

from collections.abc import Iterator

import torch
from torch.utils.data import Sampler


class StepBatchSampler(Sampler[list[int]]):
    """Batches of dataset indices as a pure function of ``(seed, step)`` (see the module notes).

    A distributed sampler whose position is the step, so resuming needs no sampler state.

    Args:
        dataset_size: number of snippets ``n``.
        batch_size: snippets per step and process.
        seed: seed of the order.
        start_step: first step to yield.
        end_step: one past the last step.
        rank: this process's rank.
        world_size: number of processes.

    Raises:
        ValueError: if the dataset holds fewer snippets than one step needs.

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
        """The indices of ``step`` for this process.

        Example:
            >>> StepBatchSampler(4, 2, seed=0, start_step=0, end_step=1).indices(5) == (
            ...     StepBatchSampler(4, 2, seed=0, start_step=5, end_step=6).indices(5)
            ... )
            True
        """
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
