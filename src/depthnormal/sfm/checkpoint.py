"""What a run keeps on disk: ``checkpoint.pt`` and ``config.json``, their format version, and resuming.

A checkpoint is a dict saved with :func:`torch.save`: the models' and the
optimizer's state dicts, the step, the random-number-generator states (torch,
NumPy, Python) and the run's configuration (:meth:`TrainConfig.to_dict
<depthnormal.sfm.TrainConfig.to_dict>`). :func:`save_checkpoint` writes to a
temporary file in the same directory, flushes it to disk and renames it over the
target (:func:`os.replace` is atomic on POSIX and Windows), so an interrupted
write leaves either the previous checkpoint or the new one, never a torn file.

**Format version.** Every checkpoint and every ``config.json`` carries
``"format"`` (:data:`CHECKPOINT_FORMAT`) and ``"depthnormal_version"`` (the
``depthnormal.__version__`` that wrote it). A file of another format, or one
without a format, is refused with a one-line ``ValueError`` that names the
version that wrote it; there is no conversion of older formats.

**Resuming** (:func:`check_resumable`): a run may continue from a checkpoint
whose configuration equals its own up to the fields that cannot change the
results (output folder, logging, validation and checkpoint intervals, budget,
workers, device, stage lengths), with one exception: a checkpoint still in
stage 1 may continue under any objective whose stage-1 form is the same,
because options that only stage 2 uses cannot have influenced it (so ablations
can share their stage 1).

Example:
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = save_checkpoint(pathlib.Path(d) / "ckpt.pt", {"step": 3})
    ...     state = load_checkpoint(path)
    >>> state["step"], state["format"] == CHECKPOINT_FORMAT
    (3, True)
"""

from __future__ import annotations

import json
import os
import random
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from depthnormal import __version__
from depthnormal.sfm.config import TrainConfig

#: Version of the layout of ``checkpoint.pt`` and ``config.json``; raised whenever a field
#: is added, removed or changes meaning. (Checkpoints before it carried the string
#: ``"depthnormal-train-1"``.)
CHECKPOINT_FORMAT = 2

_HEADER = ("format", "depthnormal_version")

# Fields that may differ between a run and its resumption: they cannot change its results.
_RESUME_FREE = frozenset(
    {
        "out_dir",
        "log_every",
        "val_every",
        "val_batches",
        "preview_every",
        "checkpoint_every",
        "max_minutes",
        "num_workers",
        "device",
        "stage1_steps",
        "stage2_steps",
    }
)


def _header() -> dict[str, Any]:
    return {"format": CHECKPOINT_FORMAT, "depthnormal_version": __version__}


def _check_format(path: Path, record: dict[str, Any]) -> None:
    written, version = record.get("format"), record.get("depthnormal_version")
    if type(written) is int and written == CHECKPOINT_FORMAT:
        return
    by = f"depthnormal {version}" if version else "an earlier depthnormal"
    what = f"checkpoint format {written}" if written is not None else "no checkpoint format"
    use = f"depthnormal {version}" if version else "the depthnormal that wrote it"
    raise ValueError(
        f"{path} was written by {by} ({what}); this is depthnormal {__version__} "
        f"(format {CHECKPOINT_FORMAT}): retrain, or use {use} to evaluate it"
    )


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
    """Restore what :func:`capture_rng_state` captured.

    Example:
        >>> state = capture_rng_state()
        >>> a = random.random()
        >>> restore_rng_state(state)
        >>> random.random() == a
        True
    """
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])  # noqa: NPY002
    random.setstate(state["python"])


def save_checkpoint(path: str | os.PathLike[str], state: dict[str, Any]) -> Path:
    """Write ``state`` and the format header to ``path`` atomically (temporary file, fsync, rename).

    Args:
        path: destination file; its directory is created if needed.
        state: anything :func:`torch.save` accepts, as a dict; ``"format"`` and
            ``"depthnormal_version"`` are added.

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
            torch.save({**state, **_header()}, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def load_checkpoint(path: str | os.PathLike[str], map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Load a checkpoint written by :func:`save_checkpoint` of this :data:`CHECKPOINT_FORMAT`.

    Args:
        path: the checkpoint file.
        map_location: where to load its tensors.

    Returns:
        The saved dict, with its ``"format"`` and ``"depthnormal_version"``.

    Raises:
        FileNotFoundError: if ``path`` does not exist.
        ValueError: if the file is not a readable checkpoint, or of another format.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     old = pathlib.Path(d) / "old.pt"
        ...     torch.save({"format": 1, "depthnormal_version": "0.1.0", "step": 3}, old)
        ...     load_checkpoint(old)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: .../old.pt was written by depthnormal 0.1.0 (checkpoint format 1); this is
        depthnormal ... (format ...): retrain, or use depthnormal 0.1.0 to evaluate it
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
    _check_format(p, state)
    return state


def save_config(path: str | os.PathLike[str], config: TrainConfig) -> Path:
    """Write ``config`` as JSON with the format header (a run's ``config.json``).

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     path = save_config(pathlib.Path(d) / "config.json", TrainConfig(seed=3))
        ...     load_config(path).seed
        3
    """
    target = Path(path)
    target.write_text(json.dumps({**_header(), **config.to_dict()}, indent=2, sort_keys=True) + "\n")
    return target


def load_config(path: str | os.PathLike[str]) -> TrainConfig:
    """Read a ``config.json`` written by :func:`save_config` of this :data:`CHECKPOINT_FORMAT`.

    Raises:
        FileNotFoundError: if ``path`` does not exist.
        ValueError: if it is not JSON, of another format, or not a complete configuration.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     path = pathlib.Path(d) / "config.json"
        ...     _ = path.write_text('{"height": 64}')
        ...     load_config(path)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: .../config.json was written by an earlier depthnormal (no checkpoint format); ...
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"config not found: {p}")
    try:
        record = json.loads(p.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{p} is not JSON: {err}") from err
    if not isinstance(record, dict):
        raise ValueError(f"{p} is not a depthnormal config.json (got {type(record).__name__})")
    _check_format(p, record)
    try:
        return TrainConfig.from_dict({k: v for k, v in record.items() if k not in _HEADER})
    except ValueError as err:
        raise ValueError(f"{p}: {err}") from err


def check_resumable(saved: TrainConfig, config: TrainConfig, step: int) -> None:
    """Raise ``ValueError`` unless a checkpoint of ``saved`` at ``step`` may continue as ``config``.

    See the module notes for the rule.

    Example:
        >>> import dataclasses
        >>> saved = TrainConfig(stage2_steps=0)
        >>> ablation = dataclasses.replace(saved.objective, layer_alpha=0.0)
        >>> check_resumable(saved, TrainConfig(objective=ablation), step=1800)  # still stage 1
        >>> check_resumable(saved, TrainConfig(net_width=0.5), step=1800)
        Traceback (most recent call last):
        ...
        ValueError: the checkpoint was written with a different configuration: ['net_width']
    """
    old, new = saved.to_dict(), config.to_dict()
    different = sorted(k for k in new if k not in _RESUME_FREE and k != "objective" and old[k] != new[k])
    stages = (1,) if step <= config.stage1_steps else (1, 2)
    for stage in stages:
        if saved.stage_objective(stage).effective() != config.stage_objective(stage).effective():
            different.append("objective")
            break
    if different:
        raise ValueError(f"the checkpoint was written with a different configuration: {different}")
