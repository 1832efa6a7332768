"""What a run keeps on disk: ``checkpoint.pt`` and ``config.json``, their format version, and resuming.

A checkpoint is a dict saved with :func:`torch.save`: the step, the models' and
the optimizer's state dicts, the random-number-generator states (torch, NumPy,
Python) and the run's configuration (:meth:`TrainConfig.to_dict
<depthnormal.sfm.TrainConfig.to_dict>`), all of them **tensors and plain values**
(``int``, ``float``, ``str``, ``bool``, ``None`` and lists, tuples and dicts of
them). :func:`load_checkpoint` reads it with ``torch.load(weights_only=True)``, so
loading never runs code: a file that holds any other Python object is refused, not
unpickled. :func:`save_checkpoint` writes to a temporary file in the same
directory, flushes it to disk and renames it over the target (:func:`os.replace`
is atomic on POSIX and Windows), so an interrupted write leaves either the
previous checkpoint or the new one, never a torn file; a temporary file that a
killed process left behind is removed at the next start of a run in that folder
(:func:`remove_stale_temporaries`).

**Format version.** Every checkpoint and every ``config.json`` carries
``"format"`` (:data:`CHECKPOINT_FORMAT`) and ``"depthnormal_version"`` (the
``depthnormal.__version__`` that wrote it). Format 3 stores the NumPy and Python
generator states as tensors; format 2 stored the NumPy state as an array, which
is still read -- with ``weights_only=True`` and only NumPy's array
reconstruction allowed besides, which runs no code -- and converted on loading
(torch 2.5 or later; with an older torch a format-2 checkpoint is refused: retrain
it). A file of any other format, or without one, is refused with a one-line
``ValueError`` that names the version that wrote it; there is no conversion of
older formats. Configurations written before the frames data (without the fields
``intrinsics``, ``calibration``, ``frame_strides`` and ``static_threshold``, which only
``data="frames"`` uses) are read with those fields at their defaults, which is what
they trained with.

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
import pickle
import re
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from depthnormal import __version__
from depthnormal.sfm.config import TrainConfig
from depthnormal.sfm.rng import converted_rng_state

#: Version of the layout of ``checkpoint.pt`` and ``config.json``; raised whenever a field
#: is added, removed or changes meaning. (Checkpoints before it carried the string
#: ``"depthnormal-train-1"``.) 3: the generator states are tensors and plain values.
CHECKPOINT_FORMAT = 3

# Formats this version reads: format 2 differs only in the generator states (converted on loading),
# and its config.json is the same.
_READABLE_FORMATS = (2, 3)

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
        "channels_last",
        "compile",
        "compile_objective",
        "adam",
        "stage1_steps",
        "stage2_steps",
    }
)


def _header() -> dict[str, Any]:
    return {"format": CHECKPOINT_FORMAT, "depthnormal_version": __version__}


def _check_format(path: Path, record: dict[str, Any]) -> None:
    written, version = record.get("format"), record.get("depthnormal_version")
    if type(written) is int and written in _READABLE_FORMATS:
        return
    by = f"depthnormal {version}" if version else "an earlier depthnormal"
    what = f"checkpoint format {written}" if written is not None else "no checkpoint format"
    use = f"depthnormal {version}" if version else "the depthnormal that wrote it"
    raise ValueError(
        f"{path} was written by {by} ({what}); this is depthnormal {__version__} "
        f"(format {CHECKPOINT_FORMAT}): retrain, or use {use} to evaluate it"
    )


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
    """Load a checkpoint written by :func:`save_checkpoint`, with ``torch.load(weights_only=True)``.

    Loading runs no code: a file holding Python objects other than tensors and plain
    values is refused. A format-2 checkpoint is returned in the current layout (its
    ``"format"`` stays 2). Every problem is a one-line ``ValueError`` naming the file:
    truncated, not a checkpoint, a bare ``state_dict``, another format.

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
        with _numpy_arrays_allowed():
            state = torch.load(p, map_location=map_location, weights_only=True)
    except Exception as err:
        raise ValueError(_unreadable(p, err)) from None
    if not isinstance(state, dict):
        raise ValueError(
            f"{p} is not a depthnormal checkpoint (it holds a {type(state).__name__}, not a dict)"
        )
    if "format" not in state and state and all(isinstance(v, torch.Tensor) for v in state.values()):
        first = next(iter(state))
        raise ValueError(
            f"{p} is a bare state_dict ({len(state)} tensors, {first!r} first), not a depthnormal "
            "checkpoint: depthnormal train writes the step, both networks, the optimizer, the RNG "
            "states and the configuration"
        )
    _check_format(p, state)
    if state["format"] == 2 and isinstance(state.get("rng"), dict):
        state["rng"] = converted_rng_state(state["rng"])
    if isinstance(state.get("config"), dict):
        state["config"] = _with_added_fields(state["config"])
    return state


#: The fields added to TrainConfig since format 2 -- the frames data, the speed options, the schedule,
#: the initial weights, the synthetic prior and the disparity head --
#: and their defaults (what runs written before them used).
_ADDED_FIELDS = {
    "intrinsics": None,
    "calibration": None,
    "frame_strides": None,
    "static_threshold": None,
    "precision": "fp32",
    "channels_last": False,
    "compile": False,
    "compile_objective": False,
    "adam": "for-loop",
    "lr_decay_fraction": 0.0,
    "lr_decay_factor": 0.1,
    "init_from": None,
    "prior_sequences": 0,
    "disparity_head": "sigmoid",
    "prior_scenes": "street",
    "flip_augment": False,
    "zoom_augment": 0.0,
    "color_augment": 0.0,
}


#: The same for ObjectiveConfig: runs before ``smoothness_mixed`` smoothed without the mixed terms,
#: and runs before ``min_reprojection``, ``automask`` and ``match_exposure`` used none of them.
_ADDED_OBJECTIVE_FIELDS = {
    "smoothness_mixed": False,
    "min_reprojection": False,
    "automask": False,
    "match_exposure": False,
}


def _with_added_fields(values: dict[str, Any]) -> dict[str, Any]:
    """A configuration written before the newer fields, with those at the values its run used."""
    if "data" not in values:
        return values
    values = {**_ADDED_FIELDS, **values}
    if isinstance(values.get("objective"), dict):
        values["objective"] = {**_ADDED_OBJECTIVE_FIELDS, **values["objective"]}
    return values


def _numpy_arrays_allowed() -> Any:
    """Allow NumPy's array reconstruction during a ``weights_only`` load (a format-2 RNG state).

    ``_reconstruct`` builds an empty array of an allowed class (only ``ndarray``), and
    ``ndarray.__setstate__`` fills it from bytes (or, for object arrays, from values the
    restricted unpickler already vetted): neither runs code.
    """
    import contextlib

    safe_globals = getattr(torch.serialization, "safe_globals", None)
    if safe_globals is None:  # torch < 2.5: format-2 files are refused (see _unreadable)
        return contextlib.nullcontext()
    core = getattr(np, "_core", None) or np.core
    reconstruct = core.multiarray._reconstruct
    allowed: list[Any] = [np.ndarray, np.dtype, type(np.dtype(np.uint32))]
    for module in ("numpy.core.multiarray", "numpy._core.multiarray"):
        allowed.append((reconstruct, f"{module}._reconstruct"))
    return safe_globals(allowed)


def _unreadable(p: Path, err: Exception) -> str:
    """One line saying why ``torch.load(p, weights_only=True)`` failed."""
    text = str(err)
    found = re.search(r"GLOBAL ([\w.]+)", text)
    if isinstance(err, pickle.UnpicklingError) and found:
        name = found.group(1)
        if name.startswith("numpy"):
            return (
                f"{p} holds NumPy arrays ({name}), as format-2 checkpoints do, which torch "
                f"{torch.__version__} cannot read without allowing arbitrary code: retrain, or read it "
                "with torch 2.5 or later"
            )
        return (
            f"{p} holds Python objects other than tensors and plain values ({name}): not loaded, "
            "since unpickling them could run code (a depthnormal checkpoint holds only tensors and "
            "plain values)"
        )
    with open(p, "rb") as f:
        head = f.read(4)
    if not head:
        return f"{p} is empty: not a checkpoint"
    if head == b"PK\x03\x04":  # torch.save's zip archive, cut short or damaged
        reason = text.splitlines()[0].split(". ")[0] if text else type(err).__name__
        return f"{p} is truncated or damaged: {reason}"
    return f"{p} is not a PyTorch checkpoint file ({type(err).__name__} while unpickling it)"


def remove_stale_temporaries(folder: str | os.PathLike[str], name: str = "checkpoint.pt") -> list[Path]:
    """Delete the temporary files that a killed :func:`save_checkpoint` of ``folder/name`` left behind.

    Call it only where no other process is saving that checkpoint (the trainer does, at
    the start of a run).

    Returns:
        The removed files.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     _ = (pathlib.Path(d) / ".checkpoint.pt.abc123.tmp").write_bytes(b"partial")
        ...     [p.name for p in remove_stale_temporaries(d)]
        ['.checkpoint.pt.abc123.tmp']
    """
    removed = []
    for stale in sorted(Path(folder).glob(f".{name}.*.tmp")):
        stale.unlink(missing_ok=True)
        removed.append(stale)
    return removed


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
    """Read a ``config.json`` written by :func:`save_config` (this :data:`CHECKPOINT_FORMAT` or 2).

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
        raise ValueError(
            f"{p} is not a depthnormal config.json (it holds a JSON {type(record).__name__}, not an object)"
        )
    _check_format(p, record)
    record = _with_added_fields(record)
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
        >>> check_resumable(saved, TrainConfig(objective=ablation), step=1500)  # still stage 1
        >>> check_resumable(saved, TrainConfig(net_width=0.5), step=1500)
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
