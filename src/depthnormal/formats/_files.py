"""The error of a malformed data file, and the checks the readers share."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

# The last line of a traceback that torch's DataLoader puts into the message of an
# error re-raised from a worker process: "<module>.DataFileError: <our message>".
_WORKER_MARK = "\nOriginal Traceback"


class DataFileError(ValueError):
    """A data file that cannot be used: the message names the file (and line) and what is wrong.

    ``str(err)`` is ``"<path>: <problem>"`` or ``"<path>, line <n>: <problem>"``, one line.
    It is a :class:`ValueError`, so the command line reports it in one line (exit status 2).
    An error raised in a :class:`~torch.utils.data.DataLoader` worker process arrives with
    torch's traceback text as its message; this class keeps only the original line.

    Args:
        path: the file.
        problem: what is wrong with it.
        line: the 1-based line of a text file, where it applies.

    Attributes:
        path: the file (None for an error rebuilt from a worker's message).
        problem: what is wrong.
        line: the line, or None.

    Example:
        >>> err = DataFileError("prepared/train.txt", "must hold 'folder frame', got 'a b c'", line=3)
        >>> str(err)
        "prepared/train.txt, line 3: must hold 'folder frame', got 'a b c'"
        >>> isinstance(err, ValueError), err.line
        (True, 3)
    """

    def __init__(self, path: str | os.PathLike[str], problem: str | None = None, *, line: int | None = None):
        if problem is None:
            # Rebuilt from a single message: unpickled, or re-raised by a DataLoader worker.
            message = _original_message(str(path))
            self.path: str | None = None
            self.problem = message
            self.line = None
        else:
            self.path, self.problem, self.line = os.fspath(path), problem, line
            where = self.path if line is None else f"{self.path}, line {line}"
            message = f"{where}: {problem}"
        super().__init__(message)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (self.path, self.problem, self.line, str(self)))


def _rebuild(path: str | None, problem: str, line: int | None, message: str) -> DataFileError:
    if path is None:
        return DataFileError(message)
    return DataFileError(path, problem, line=line)


def _original_message(text: str) -> str:
    """The message of the original error inside a DataLoader worker's traceback text."""
    if _WORKER_MARK not in text:
        return text
    last = next((line for line in reversed(text.splitlines()) if line.strip()), text)
    _, found, message = last.partition(f"{DataFileError.__name__}: ")
    return message if found else last


def read_text(path: str | os.PathLike[str]) -> str:
    """The text of a data file; :class:`DataFileError` if it is not text.

    Raises:
        FileNotFoundError: if it does not exist.
    """
    try:
        return Path(path).read_text()
    except UnicodeDecodeError:
        raise DataFileError(path, "is not a text file (not UTF-8)") from None
    except IsADirectoryError:
        raise DataFileError(path, "is a folder, not a file") from None


def pinhole_problem(K: np.ndarray) -> str | None:
    """What keeps a ``(3, 3)`` matrix from being pinhole intrinsics, or None.

    The rule of the geometry layers: finite, positive focal lengths, zero skew and a last
    row ``(0, 0, 1)``, each to ``1e-6`` relative to the focal length.
    """
    K = np.asarray(K, dtype=np.float64)
    if not np.isfinite(K).all():
        return "has NaN or inf entries"
    fx, fy = float(K[0, 0]), float(K[1, 1])
    if not (fx > 0 and fy > 0):
        return f"is singular or mis-oriented: focal lengths fx, fy must be positive, got fx={fx:g}, fy={fy:g}"
    off = np.array([K[0, 1], K[1, 0], K[2, 0], K[2, 1], K[2, 2] - 1.0])
    if np.abs(off).max() > 1e-6 * max(fx, fy):
        return (
            "is not a pinhole matrix: K[0,1], K[1,0], K[2,0], K[2,1] must be 0 and K[2,2] 1, "
            f"got {K[0, 1]:g}, {K[1, 0]:g}, {K[2, 0]:g}, {K[2, 1]:g}, {K[2, 2]:g}"
        )
    return None


def read_numbers(path: str | os.PathLike[str], text: str, line: int, count: int, rule: str) -> np.ndarray:
    """The ``count`` float64 numbers of one line of a text file, else a :class:`DataFileError`.

    ``rule`` says what the line must hold (e.g. ``"P_rect_02 must hold 12 numbers"``); the
    error is ``"<rule>, got <the text or the count>"``, naming the file and the line.
    """
    try:
        values = np.array([float(v) for v in text.split()], dtype=np.float64)
    except ValueError:
        raise DataFileError(path, f"{rule}, got {text.strip()[:80]!r}", line=line) from None
    if values.size != count:
        raise DataFileError(path, f"{rule}, got {values.size}", line=line)
    return values
