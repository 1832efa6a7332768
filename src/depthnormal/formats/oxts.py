"""KITTI raw OXTS records (``oxts/data/*.txt``): one line of 30 numbers per frame.

The GPS/IMU values in file order: position, attitude, velocities ``vn ve vf vl vu``
at indices 6-10, accelerations, rates, accuracies, modes. Also importable from
:mod:`depthnormal.formats.kitti`, beside the other KITTI raw readers.
"""

from __future__ import annotations

import os

import numpy as np

from depthnormal.formats._files import DataFileError, read_numbers, read_text

__all__ = ["read_oxts"]


# Values per OXTS record (KITTI raw ``oxts/data/*.txt``).
_OXTS_VALUES = 30


def read_oxts(path: str | os.PathLike) -> np.ndarray:
    r"""Read one KITTI OXTS record as its 30 float64 values (see the module notes).

    Args:
        path: an ``oxts/data/<frame>.txt`` file.

    Returns:
        ``(30,)`` float64: ``lat lon alt roll pitch yaw vn ve vf vl vu ...`` in file order.

    Raises:
        FileNotFoundError: if the file does not exist.
        ~depthnormal.formats.DataFileError: if it does not hold 30 numbers on its first line.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     f = pathlib.Path(d) / "0000000000.txt"
        ...     _ = f.write_text(" ".join(["0"] * 8 + ["3.0", "4.0"] + ["0"] * 20) + "\n")
        ...     values = read_oxts(f)
        >>> values.shape, float(np.hypot(values[8], values[9]))
        ((30,), 5.0)
    """
    lines = [(n, line) for n, line in enumerate(read_text(path).splitlines(), 1) if line.strip()]
    if not lines:
        raise DataFileError(path, f"is empty: an OXTS record holds {_OXTS_VALUES} numbers")
    number, text = lines[0]
    return read_numbers(path, text, number, _OXTS_VALUES, f"an OXTS record holds {_OXTS_VALUES} numbers")
