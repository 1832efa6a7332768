"""The random-number-generator states of a run, as tensors and plain values (what a checkpoint stores).

:func:`capture_rng_state` takes torch's, NumPy's (the legacy global generator) and
Python's global generator states in a form that ``torch.load(weights_only=True)``
reads; :func:`restore_rng_state` puts them back, after checking them.
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import torch


def capture_rng_state() -> dict[str, Any]:
    """The states of torch's, NumPy's and Python's global generators, as tensors and plain values.

    ``{"torch": ByteTensor, "numpy": {"bit_generator", "keys", "pos", "has_gauss",
    "cached_gaussian"}, "python": {"version", "state", "gauss_next"}}``, the key
    arrays as int64 tensors, so that ``torch.load(weights_only=True)`` reads it.

    Example:
        >>> state = capture_rng_state()
        >>> a = torch.rand(2)
        >>> restore_rng_state(state)
        >>> torch.equal(a, torch.rand(2))
        True
        >>> state["numpy"]["keys"].dtype, state["python"]["state"].shape
        (torch.int64, torch.Size([625]))
    """
    # The legacy global NumPy generator is what third-party code may draw from; capture it.
    name, keys, pos, has_gauss, cached = np.random.get_state()  # noqa: NPY002
    version, internal, gauss_next = random.getstate()
    return {
        "torch": torch.get_rng_state(),
        "numpy": {
            "bit_generator": str(name),
            "keys": torch.from_numpy(np.asarray(keys, dtype=np.int64)),
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "cached_gaussian": float(cached),
        },
        "python": {
            "version": int(version),
            "state": torch.tensor(internal, dtype=torch.int64),
            "gauss_next": gauss_next,
        },
    }


def rng_state_tuples(state: Any) -> tuple[torch.Tensor, tuple[Any, ...], tuple[Any, ...]]:
    """The torch, NumPy and Python states of a captured ``state``; ``ValueError`` saying what is wrong."""
    if not isinstance(state, dict) or not {"torch", "numpy", "python"} <= set(state):
        got = sorted(state) if isinstance(state, dict) else type(state).__name__
        raise ValueError(f"the RNG state must hold 'torch', 'numpy' and 'python', got {got}")
    torch_state = state["torch"]
    if isinstance(torch_state, torch.Tensor):  # a checkpoint loaded with map_location="cuda"
        torch_state = torch_state.cpu()
    expected = torch.get_rng_state()
    if not (
        isinstance(torch_state, torch.Tensor)
        and torch_state.dtype == expected.dtype
        and torch_state.shape == expected.shape
    ):
        raise ValueError(f"the torch RNG state must be a uint8 tensor of {expected.numel()} bytes")
    numpy_state, python_state = state["numpy"], state["python"]
    try:
        if isinstance(numpy_state, tuple):  # format 2 (converted by load_checkpoint) or in memory
            numpy_state = {k: numpy_state[i] for i, k in enumerate(_NUMPY_KEYS)}
        keys = numpy_state["keys"]
        keys = keys.cpu().numpy() if isinstance(keys, torch.Tensor) else np.asarray(keys)
        numpy_tuple = (
            str(numpy_state["bit_generator"]),
            keys.astype(np.uint32),
            int(numpy_state["pos"]),
            int(numpy_state["has_gauss"]),
            float(numpy_state["cached_gaussian"]),
        )
        if isinstance(python_state, tuple):
            python_state = dict(zip(("version", "state", "gauss_next"), python_state, strict=True))
        internal = python_state["state"]
        internal = internal.cpu().tolist() if isinstance(internal, torch.Tensor) else list(internal)
        gauss = python_state["gauss_next"]
        python_tuple = (int(python_state["version"]), tuple(int(v) for v in internal), gauss)
    except (KeyError, TypeError, ValueError, IndexError) as err:
        raise ValueError(
            f"the NumPy or Python RNG state is malformed ({type(err).__name__}: {err})"
        ) from None
    if numpy_tuple[0] != "MT19937" or keys.shape != (624,) or len(python_tuple[1]) != 625:
        raise ValueError("the NumPy or Python RNG state has the wrong size")
    return torch_state, numpy_tuple, python_tuple


_NUMPY_KEYS = ("bit_generator", "keys", "pos", "has_gauss", "cached_gaussian")


def restore_rng_state(state: dict[str, Any]) -> None:
    """Restore what :func:`capture_rng_state` captured.

    Raises:
        ValueError: if ``state`` is not such a state (nothing is restored then).

    Example:
        >>> state = capture_rng_state()
        >>> a = random.random()
        >>> restore_rng_state(state)
        >>> random.random() == a
        True
    """
    torch_state, numpy_state, python_state = rng_state_tuples(state)
    torch.set_rng_state(torch_state)
    np.random.set_state(numpy_state)  # noqa: NPY002
    random.setstate(python_state)


def converted_rng_state(rng: dict[str, Any]) -> dict[str, Any]:
    """A format-2 generator state in the current layout (left as it is when malformed: checked later)."""
    try:
        _, (name, keys, pos, has_gauss, cached), (version, internal, gauss) = rng_state_tuples(rng)
    except ValueError:
        return rng
    return {
        "torch": rng["torch"],
        "numpy": {
            "bit_generator": name,
            "keys": torch.from_numpy(keys.astype(np.int64)),
            "pos": pos,
            "has_gauss": has_gauss,
            "cached_gaussian": cached,
        },
        "python": {
            "version": version,
            "state": torch.tensor(internal, dtype=torch.int64),
            "gauss_next": gauss,
        },
    }
