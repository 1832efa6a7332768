"""The run directory: checked before any work, never overwritten by accident.

:func:`check_run_dir` says, before a run does anything, whether it may write into
its ``out_dir``: not when the path is a file, lies under a file or cannot be
written, and not when the folder already holds a run (any of :data:`RUN_FILES`)
unless this run resumes that same run (its checkpoint lies there) or
``overwrite`` is given. :func:`clear_run` removes an old run's files (only
those) for ``overwrite``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

#: What a run writes into its directory (besides ``preview_*.png`` and interrupted checkpoint writes).
RUN_FILES = ("config.json", "checkpoint.pt", "train.csv", "val.csv", "tensorboard", "reversal.json")
_RUN_PATTERNS = ("preview_*.png", ".checkpoint.pt.*.tmp")


def check_writable_folder(path: Path, what: str) -> None:
    """Raise ``ValueError`` unless ``path`` is, or can be created as, a writable folder.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.NamedTemporaryFile() as f:
        ...     check_writable_folder(pathlib.Path(f.name) / "run", "out_dir")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: out_dir .../run cannot be created: ... is a file, not a folder
    """
    if path.exists():
        if not path.is_dir():
            raise ValueError(f"{what} {path} is a file, not a folder")
        existing = path
    else:  # the nearest ancestor that exists (Path.exists() is False below a file)
        existing = next(a for a in path.absolute().parents if a.exists())
        if not existing.is_dir():
            raise ValueError(f"{what} {path} cannot be created: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        where = "" if existing == path else f" ({existing} is not writable)"
        raise ValueError(f"{what} {path} is not writable{where}")


def run_files(out: Path) -> list[str]:
    r"""The names of the run files in ``out`` (empty when it holds no run).

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     _ = (pathlib.Path(d) / "train.csv").write_text("step\n")
        ...     _ = (pathlib.Path(d) / "notes.txt").write_text("mine")
        ...     run_files(pathlib.Path(d))
        ['train.csv']
    """
    if not out.is_dir():
        return []
    found = [name for name in RUN_FILES if (out / name).exists()]
    for pattern in _RUN_PATTERNS:
        found += sorted(p.name for p in out.glob(pattern))
    return found


def same_run(out: Path, checkpoint: Path) -> bool:
    """Whether ``checkpoint`` is the checkpoint of the run in ``out``."""
    own = out / "checkpoint.pt"
    try:
        return checkpoint.resolve().parent == out.resolve() or (own.exists() and own.samefile(checkpoint))
    except OSError:
        return False


def check_run_dir(out: Path, *, resume: Path | None, overwrite: bool) -> None:
    """Raise ``ValueError`` unless a run may write into ``out`` (see the module notes); writes nothing.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     _ = (pathlib.Path(d) / "config.json").write_text("{}")
        ...     check_run_dir(pathlib.Path(d), resume=None, overwrite=False)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: ... already holds a run (config.json): pick another --out-dir, or pass --overwrite ...
    """
    check_writable_folder(out, "out_dir")
    used = run_files(out)
    if not used or overwrite or (resume is not None and same_run(out, resume)):
        return
    listed = ", ".join(used[:6]) + (", ..." if len(used) > 6 else "")
    if resume is not None:
        raise ValueError(
            f"{out} holds another run ({listed}) than the checkpoint {resume}: pick an empty --out-dir, "
            "or pass --overwrite to replace that run"
        )
    hint = f"continue it with --resume {out / 'checkpoint.pt'}, " if (out / "checkpoint.pt").is_file() else ""
    raise ValueError(
        f"{out} already holds a run ({listed}): {hint}pick another --out-dir, or pass --overwrite "
        "to replace it"
    )


def clear_run(out: Path) -> None:
    r"""Delete the run files of ``out`` (:func:`run_files`), leaving anything else in it.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     _ = (pathlib.Path(d) / "train.csv").write_text("step\n")
        ...     clear_run(pathlib.Path(d))
        ...     run_files(pathlib.Path(d))
        []
    """
    for name in run_files(out):
        path = out / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)
