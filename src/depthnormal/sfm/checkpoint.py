"""Checkpoints that hold a run's whole state, written atomically.

A checkpoint is a dict saved with :func:`torch.save`: the models' and the
optimizer's state dicts, the step, the random-number-generator states (torch,
NumPy, Python) and the run's configuration. :func:`save_checkpoint` writes to a
temporary file in the same directory, flushes it to disk and renames it over the
target (:func:`os.replace` is atomic on POSIX and Windows), so an interrupted
write leaves either the previous checkpoint or the new one, never a torn file.
"""

from __future__ import annotations

import os
import random
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

__all__ = ["capture_rng_state", "load_checkpoint", "restore_rng_state", "save_checkpoint"]


def capture_rng_state() -> dict[str, Any]:
    """The states of torch's, NumPy's and Python's global generators.

    Example:
        >>> state = capture_rng_state()
        >>> a = torch.rand(2)
        >>> restore_rng_state(state)
        >>> torch.equal(a, torch.rand(2))
        True
    """
    # The legacy global NumPy generator is what third-party code may draw from; capture it.
    return {
        "torch": torch.get_rng_state(),
        "numpy": np.random.get_state(),  # noqa: NPY002
        "python": random.getstate(),
    }


def restore_rng_state(state: dict[str, Any]) -> None:
    """Restore what :func:`capture_rng_state` captured."""
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])  # noqa: NPY002
    random.setstate(state["python"])


def save_checkpoint(path: str | os.PathLike[str], state: dict[str, Any]) -> Path:
    """Write ``state`` to ``path`` atomically (temporary file, fsync, rename).

    Args:
        path: destination file; its directory is created if needed.
        state: anything :func:`torch.save` accepts.

    Returns:
        The destination path.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     p = save_checkpoint(pathlib.Path(d) / "ckpt.pt", {"step": 3})
        ...     load_checkpoint(p)["step"]
        3
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(state, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def load_checkpoint(path: str | os.PathLike[str], map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Load a checkpoint written by :func:`save_checkpoint`.

    Raises:
        FileNotFoundError: if ``path`` does not exist.
        ValueError: if the file is not a readable checkpoint.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"checkpoint not found: {p}")
    try:
        # Our checkpoints hold NumPy RNG state and plain containers, not only tensors.
        state = torch.load(p, map_location=map_location, weights_only=False)
    except Exception as err:
        raise ValueError(f"{p} is not a readable checkpoint: {err}") from err
    if not isinstance(state, dict):
        raise ValueError(f"{p} is not a depthnormal checkpoint (got {type(state).__name__})")
    return state
