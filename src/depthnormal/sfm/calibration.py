"""The intrinsics of a frames folder: an ``fx,fy,cx,cy`` option or a small calibration file.

Both give the pinhole camera at the resolution of the frames as stored (the loaders
rescale it with :func:`~depthnormal.geometry.scale_intrinsics` when they resize).

* The option string (``depthnormal train --intrinsics``): four numbers
  ``fx,fy,cx,cy`` separated by commas (spaces around them are allowed).
* A calibration file (:data:`CALIBRATION_FILE`, ``calibration.txt``): either the four
  numbers ``fx fy cx cy`` or the nine entries of ``K`` row-major, separated by commas,
  spaces or newlines. Lines starting with ``#`` are comments.

Every value must be given, finite, with positive focal lengths; ``K`` must be pinhole
(zero skew, last row ``0 0 1``). Once the frame size is known, the principal point must
lie inside the frames (:func:`check_principal_point`): intrinsics given at another
resolution than the frames' (the calibration of a 4K video for its 1080p frames) put it
outside, and would otherwise train on silently wrong geometry. A malformed option is a
:class:`ValueError`, a malformed file a :class:`~depthnormal.formats.DataFileError`
naming the file.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from depthnormal.formats import DataFileError
from depthnormal.formats._files import pinhole_problem, read_text

#: The calibration file a frames folder (or each of its sequence folders) may hold.
CALIBRATION_FILE = "calibration.txt"

_NAMES = ("fx", "fy", "cx", "cy")


def intrinsics_matrix(fx: float, fy: float, cx: float, cy: float) -> Tensor:
    """The ``(3, 3)`` float32 pinhole matrix of four intrinsics.

    Example:
        >>> intrinsics_matrix(500.0, 510.0, 320.0, 240.0).tolist()
        [[500.0, 0.0, 320.0], [0.0, 510.0, 240.0], [0.0, 0.0, 1.0]]
    """
    return torch.tensor([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], dtype=torch.float32)


def _four_problem(values: Sequence[float]) -> str | None:
    """What is wrong with four numbers ``fx, fy, cx, cy``, or None."""
    for name, value in zip(_NAMES, values, strict=True):
        if not math.isfinite(value):
            return f"{name} must be finite, got {value}"
    if not (values[0] > 0 and values[1] > 0):
        return f"the focal lengths fx, fy must be positive, got fx={values[0]:g}, fy={values[1]:g}"
    return None


def parse_numbers(text: str, names: Sequence[str], what: str, counts: Sequence[int]) -> list[float]:
    """The numbers of a comma-separated option string, each checked under its name.

    Args:
        text: the option's value.
        names: the name of each position (as many as the largest count).
        what: the sentence that says what the option must be, to start the errors with.
        counts: the numbers of values allowed.

    Raises:
        ValueError: on another count (``"{what}, got 2 values in '...'"``), an empty field
            (``"{what}: cx is missing in '...'"``) or a field that is not a number.

    Example:
        >>> parse_numbers("1, 2.5", ("a", "b"), "x must be a,b", (2,))
        [1.0, 2.5]
    """
    fields = [f.strip() for f in text.split(",")]
    if len(fields) not in counts:
        count = len([f for f in fields if f])
        raise ValueError(f"{what}, got {count} value{'s' if count != 1 else ''} in {text!r}")
    values = []
    for name, field in zip(names, fields, strict=False):
        if not field:
            raise ValueError(f"{what}: {name} is missing in {text!r}")
        try:
            values.append(float(field))
        except ValueError:
            raise ValueError(f"{what}: {name} is not a number, got {field!r}") from None
    return values


def parse_intrinsics(text: str) -> Tensor:
    """The ``(3, 3)`` intrinsics of an ``"fx,fy,cx,cy"`` option string.

    Args:
        text: four comma-separated numbers, in pixels of the frames as stored.

    Returns:
        ``(3, 3)`` float32.

    Raises:
        ValueError: naming ``intrinsics`` and what is wrong: not four values, a value
            missing (``"500,500,,240"``), not a number, not finite, a focal length <= 0.

    Example:
        >>> parse_intrinsics("525, 525, 319.5, 239.5")[0].tolist()
        [525.0, 0.0, 319.5]
        >>> try:
        ...     parse_intrinsics("525,525,,239.5")
        ... except ValueError as err:
        ...     print(str(err).split(": ")[-1])
        cx is missing in '525,525,,239.5'
    """
    if not isinstance(text, str):
        raise TypeError(f"intrinsics must be a string 'fx,fy,cx,cy', got {type(text).__name__}")
    values = parse_numbers(text, _NAMES, "intrinsics must be fx,fy,cx,cy (4 comma-separated numbers)", (4,))
    problem = _four_problem(values)
    if problem is not None:
        raise ValueError(f"intrinsics {text!r}: {problem}")
    return intrinsics_matrix(*values)


def read_calibration(path: str | os.PathLike[str]) -> Tensor:
    r"""The ``(3, 3)`` intrinsics of a calibration file (see the module notes).

    Args:
        path: the file: ``fx fy cx cy`` or the 9 entries of ``K`` row-major, separated
            by commas, spaces or newlines; ``#`` starts a comment line.

    Returns:
        ``(3, 3)`` float32.

    Raises:
        FileNotFoundError: if the file does not exist.
        ~depthnormal.formats.DataFileError: naming the file, if it is not text, holds
            something that is not a number, an empty field between two commas, another
            count than 4 or 9, or values that are not pinhole intrinsics.

    Example:
        >>> import pathlib, tempfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     path = pathlib.Path(d) / "calibration.txt"
        ...     _ = path.write_text("# fx fy cx cy\n525 525 319.5 239.5\n")
        ...     read_calibration(path)[1].tolist()
        [0.0, 525.0, 239.5]
    """
    path = Path(path)
    text = read_text(path)
    lines = [line for line in text.splitlines() if not line.lstrip().startswith("#")]
    body = "\n".join(lines)
    if re.search(r",\s*,|^\s*,|,\s*$", body, flags=re.MULTILINE):
        raise DataFileError(path, "a value is missing (an empty field between commas)")
    fields = [f for f in re.split(r"[,\s]+", body) if f]
    values = []
    for field in fields:
        try:
            values.append(float(field))
        except ValueError:
            raise DataFileError(
                path, f"must hold 4 numbers (fx fy cx cy) or the 9 of K, got {field!r}"
            ) from None
    if len(values) == 4:
        problem = _four_problem(values)
        if problem is not None:
            raise DataFileError(path, problem)
        return intrinsics_matrix(*values)
    if len(values) == 9:
        K = np.array(values, dtype=np.float64).reshape(3, 3)
        problem = pinhole_problem(K)
        if problem is not None:
            raise DataFileError(path, f"the intrinsics {problem}")
        return torch.tensor(values, dtype=torch.float32).view(3, 3)
    raise DataFileError(path, f"must hold 4 numbers (fx fy cx cy) or the 9 of K, got {len(values)} value(s)")


def check_principal_point(K: Tensor, size: tuple[int, int], source: str | os.PathLike[str]) -> None:
    """Raise unless the principal point of ``K`` lies inside frames of ``size``.

    Args:
        K: ``(3, 3)`` intrinsics.
        size: ``(H, W)`` of the frames they are for.
        source: where they came from: a file (the error is a
            :class:`~depthnormal.formats.DataFileError` naming it) or a description
            such as ``"intrinsics '500,500,960,540'"`` (a :class:`ValueError`).

    Raises:
        ValueError: if ``cx`` is outside ``[0, W - 1]`` or ``cy`` outside ``[0, H - 1]``.

    Example:
        >>> K = intrinsics_matrix(500.0, 500.0, 960.0, 540.0)
        >>> check_principal_point(K, (1080, 1920), "intrinsics")
        >>> try:
        ...     check_principal_point(K, (480, 640), "intrinsics")
        ... except ValueError as err:
        ...     print(str(err).split(": ")[1])
        the principal point (cx, cy) = (960, 540) lies outside the 480x640 frames
    """
    h, w = size
    cx, cy = float(K[0, 2]), float(K[1, 2])
    if 0.0 <= cx <= w - 1 and 0.0 <= cy <= h - 1:
        return
    problem = (
        f"the principal point (cx, cy) = ({cx:g}, {cy:g}) lies outside the {h}x{w} frames: "
        "give the intrinsics at the frames' resolution"
    )
    if isinstance(source, Path):
        raise DataFileError(source, problem)
    raise ValueError(f"{source}: {problem}")


def _given_intrinsics(intrinsics: str | Tensor | Sequence[float]) -> tuple[Tensor, str]:
    """The matrix of intrinsics given as an option, and how to name them in an error."""
    if isinstance(intrinsics, str):
        return parse_intrinsics(intrinsics), f"intrinsics {intrinsics!r}"
    if isinstance(intrinsics, Tensor):
        K = intrinsics.detach().to("cpu", torch.float32)
        if K.shape != (3, 3):
            raise ValueError(f"intrinsics must be a (3, 3) matrix, got shape {tuple(K.shape)}")
        problem = pinhole_problem(K.double().numpy())
        if problem is not None:
            raise ValueError(f"intrinsics: the matrix {problem}")
        return K.clone(), "intrinsics"
    values = [float(v) for v in intrinsics]
    if len(values) != 4:
        raise ValueError(f"intrinsics must be 4 numbers fx, fy, cx, cy, got {len(values)}")
    problem = _four_problem(values)
    if problem is not None:
        raise ValueError(f"intrinsics {values}: {problem}")
    return intrinsics_matrix(*values), f"intrinsics {values}"


def folder_intrinsics(
    root: Path,
    folders: Sequence[Path],
    sizes: Sequence[tuple[int, int]],
    intrinsics: str | Tensor | Sequence[float] | None = None,
    calibration: str | os.PathLike[str] | None = None,
) -> list[Tensor]:
    """The intrinsics of each sequence folder of a frames folder, checked against its frame size.

    Given ``intrinsics`` (an ``"fx,fy,cx,cy"`` string, four numbers or a ``(3, 3)``
    matrix) or a ``calibration`` file apply to every sequence. Without either, each
    sequence folder's own :data:`CALIBRATION_FILE` is used, else the one in ``root``.

    Args:
        root: the frames folder.
        folders: its sequence folders (``[root]`` for a single sequence).
        sizes: ``(H, W)`` of each sequence's frames.
        intrinsics: intrinsics at the frames' resolution, for every sequence.
        calibration: a calibration file, for every sequence.

    Returns:
        One ``(3, 3)`` float32 matrix per folder.

    Raises:
        ValueError: if both or neither (and no :data:`CALIBRATION_FILE`) are given, or the
            given intrinsics are malformed or put the principal point outside a sequence's frames.
        ~depthnormal.formats.DataFileError: if a calibration file is malformed or puts the principal
            point outside its frames.
        FileNotFoundError: if ``calibration`` does not exist.
    """
    if intrinsics is not None and calibration is not None:
        raise ValueError("give the intrinsics or a calibration file, not both")
    if intrinsics is not None or calibration is not None:
        if intrinsics is not None:
            K, source = _given_intrinsics(intrinsics)
            named: str | Path = source
        else:
            named = Path(calibration)  # type: ignore[arg-type]
            K = read_calibration(named)
        for size in sizes:
            check_principal_point(K, size, named)
        return [K.clone() for _ in folders]
    shared = root / CALIBRATION_FILE
    out = []
    for folder, size in zip(folders, sizes, strict=True):
        own = folder / CALIBRATION_FILE
        path = own if own.is_file() else shared if shared.is_file() else None
        if path is None:
            raise ValueError(
                f"{folder}: no intrinsics: give them (fx,fy,cx,cy at the frames' resolution) or a "
                f"calibration file, or put a {CALIBRATION_FILE} (fx fy cx cy) beside the frames"
            )
        K = read_calibration(path)
        check_principal_point(K, size, path)
        out.append(K)
    return out
