r"""Seeded random draws of the scene families: independent streams, no global state.

Every random draw of a scene comes from a :class:`torch.Generator` seeded from the scene
seed, the family and a stream number (a street segment, the room layout, the room
camera): ``splitmix64`` mixes the three into a 63-bit generator seed, so streams are
independent and adding a stream never changes another. No global random state is used
or changed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeVar

import numpy as np
import torch

T = TypeVar("T")
U64 = TypeVar("U64", int, np.ndarray)

_GOLDEN = 0x9E3779B97F4A7C15
_MASK = 0xFFFFFFFFFFFFFFFF


def _splitmix64(x: U64) -> U64:
    """SplitMix64's output for state ``x``: ``mix(x + golden)`` in wrapping uint64 arithmetic.

    ``x`` is a Python int or a ``uint64`` array (whose arithmetic wraps by itself).
    """
    x = (x + _GOLDEN) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def _stream_seed(seed: int, family: int, stream: int) -> int:
    """Seed of an independent random stream for ``(seed, family, stream)``.

    ``family`` is the family's number, one plus its position in
    :data:`depthnormal.synthetic.FAMILIES`.
    """
    x = _splitmix64(seed)
    x = _splitmix64(x ^ family * 0x632BE59BD9B4E019)
    return _splitmix64(x ^ stream) >> 1  # torch.Generator.manual_seed takes < 2**63 here


class _Draw:
    """Scalar draws from one seeded generator."""

    def __init__(self, seed: int) -> None:
        self.g = torch.Generator().manual_seed(seed)

    def uniform(self, lo: float, hi: float) -> float:
        return lo + (hi - lo) * float(torch.rand((), generator=self.g, dtype=torch.float64))

    def chance(self, p: float) -> bool:
        return self.uniform(0.0, 1.0) < p

    def integer(self, lo: int, hi: int) -> int:
        """Uniform in ``lo .. hi`` inclusive."""
        return int(torch.randint(lo, hi + 1, (), generator=self.g))

    def pick(self, items: Sequence[T]) -> T:
        return items[self.integer(0, len(items) - 1)]

    def angle(self) -> float:
        return self.uniform(0.0, 2 * math.pi)

    def color(self, base: Sequence[float], jitter: float = 0.05) -> tuple[float, float, float]:
        r, g, b = (min(1.0, max(0.0, c + self.uniform(-jitter, jitter))) for c in base)
        return (r, g, b)

    def seed(self) -> int:
        return self.integer(0, 2**31 - 1)
