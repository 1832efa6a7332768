"""The precision rule of every op: float32/float64 native, half types widened."""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable
from typing import Any, TypeVar, cast

import torch

__all__: list[str] = []

_HALF = (torch.float16, torch.bfloat16)


def working_dtype(*dtypes: torch.dtype) -> torch.dtype:
    """The dtype an op computes in for inputs of ``dtypes``.

    float16 and bfloat16 are widened to float32: bfloat16 cannot represent pixel
    coordinates beyond 256 exactly, and float16 products of depths and pixel
    offsets overflow or underflow. Mixed inputs promote as in torch.
    """
    out = dtypes[0]
    for d in dtypes[1:]:
        out = torch.promote_types(out, d)
    return torch.float32 if out in _HALF else out


_AUTOCAST_DEVICES = ("cpu", "cuda")
_Op = TypeVar("_Op", bound=Callable[..., Any])


def exact_under_autocast(op: _Op) -> _Op:
    """Run ``op`` with ``torch.autocast`` switched off; its own dtype rule applies instead.

    Inside an autocast region torch runs matrix products (``einsum``, ``matmul``,
    ``conv2d``) in float16/bfloat16 even on float32 inputs: a rotation applied to
    3-D points in bfloat16 moves warped pixels by up to a pixel, and the plane fit's
    scatter matrices lose their smallest eigenvalue. Every op already widens half
    inputs to float32 itself (:func:`working_dtype`) and returns the input dtype, so
    autocast has nothing to add inside it. Outside autocast this costs one flag test.
    """

    @functools.wraps(op)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        active = [d for d in _AUTOCAST_DEVICES if torch.is_autocast_enabled(d)]
        if not active:
            return op(*args, **kwargs)
        with contextlib.ExitStack() as stack:
            for device in active:
                stack.enter_context(torch.autocast(device, enabled=False))
            return op(*args, **kwargs)

    return cast(_Op, wrapper)
