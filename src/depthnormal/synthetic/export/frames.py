"""A rendered sequence as a folder of frames: what a phone video becomes once its frames are extracted.

The tree, read by :class:`depthnormal.sfm.data.frames.FrameFolder` (training) and its
evaluation set (ground truth matched by file stem)::

    <root>/frames/000000.png ...        the frames, 8-bit RGB (PNG, or JPEG)
    <root>/frames/calibration.txt       fx fy cx cy at the frames' resolution
    <root>/depth/000000.npy ...         ground-truth depth in metres, float32 (optional)
    <root>/depth_png/000000.png ...     the same as 16-bit PNG: value = round(depth * depth_scale) (optional)

In the 16-bit maps a depth beyond ``65535 / depth_scale`` (65.5 m at the default
scale of 1000, millimetres) cannot be stored and is written as 0, which readers take
as "no depth" (as for the holes of a depth sensor); the ``.npy`` maps keep every depth.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from depthnormal._checks import check_number
from depthnormal.synthetic.export._images import _save_image
from depthnormal.synthetic.sequence import SyntheticSequence
from depthnormal.viz import to_uint8

#: The calibration file name (as the frames reader expects it).
CALIBRATION_FILE = "calibration.txt"


@dataclass(frozen=True)
class FramesExport:
    """What :func:`write_frames` wrote.

    Attributes:
        frames: the folder of frames (with its ``calibration.txt``).
        calibration: the calibration file.
        depth: the folder of ``.npy`` depth maps, or None.
        depth_png: the folder of 16-bit PNG depth maps, or None.
        depth_scale: the PNG maps' scale (depth = value / scale).
        names: the frames' file stems, in time order.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> with tempfile.TemporaryDirectory() as d:
        ...     written = write_frames(d, render_sequence("room", 0, 2, height=8, width=16), depth_png=False)
        ...     written.names, written.calibration.name, written.depth.name, written.depth_png
        (('000000', '000001'), 'calibration.txt', 'depth', None)
    """

    frames: Path
    calibration: Path
    depth: Path | None
    depth_png: Path | None
    depth_scale: float
    names: tuple[str, ...]


def depth_to_png16(depth: np.ndarray, depth_scale: float) -> np.ndarray:
    """Depth in metres as a ``uint16`` map ``round(depth * depth_scale)``; 0 where it does not fit.

    Args:
        depth: ``(H, W)`` depth, 0 (or less, or not finite) where unknown.
        depth_scale: units per metre.

    Returns:
        ``(H, W)`` uint16.

    Example:
        >>> depth_to_png16(np.array([[1.2345, 70.0, 0.0]]), 1000.0).tolist()
        [[1234, 0, 0]]
    """
    values = np.round(np.asarray(depth, dtype=np.float64) * depth_scale)
    fits = np.isfinite(values) & (values > 0) & (values <= np.iinfo(np.uint16).max)
    return np.where(fits, values, 0).astype(np.uint16)


def write_frames(
    root: str | os.PathLike[str],
    sequence: SyntheticSequence,
    *,
    depth: bool = True,
    depth_png: bool = True,
    depth_scale: float = 1000.0,
    image_format: Literal["png", "jpg"] = "png",
    quality: int = 95,
) -> FramesExport:
    """Write a rendered sequence as a frames folder with its calibration (module notes).

    Args:
        root: output folder (created); the frames go to ``root/frames``.
        sequence: the rendered sequence.
        depth: also write ``root/depth/<frame>.npy`` (metres, float32).
        depth_png: also write ``root/depth_png/<frame>.png`` (16-bit).
        depth_scale: units per metre of the 16-bit maps (1000: millimetres).
        image_format: ``"png"`` (lossless) or ``"jpg"`` (as a phone saves).
        quality: JPEG quality.

    Returns:
        A :class:`FramesExport`.

    Raises:
        ValueError: on bad options.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_frames
        >>> with tempfile.TemporaryDirectory() as d:
        ...     written = write_frames(d, render_sequence("room", 0, 3, height=8, width=16))
        ...     sorted(p.name for p in written.frames.iterdir())
        ['000000.png', '000001.png', '000002.png', 'calibration.txt']
    """
    if image_format not in ("png", "jpg"):
        raise ValueError(f"image_format must be 'png' or 'jpg', got {image_format!r}")
    check_number(depth_scale, "depth_scale", low=0.0, strict=True)
    root = Path(root)
    frames = root / "frames"
    frames.mkdir(parents=True, exist_ok=True)
    names = tuple(f"{t:06d}" for t in range(len(sequence)))
    for name, image in zip(names, sequence.images, strict=True):
        _save_image(frames / f"{name}.{image_format}", to_uint8(image), image_format, quality)
    K = sequence.intrinsics.double().cpu()
    calibration = frames / CALIBRATION_FILE
    values = (K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    calibration.write_text(
        "# fx fy cx cy (pixels, at the frames' resolution)\n"
        + " ".join(repr(float(v)) for v in values)
        + "\n"
    )
    depth_dir = root / "depth" if depth else None
    png_dir = root / "depth_png" if depth_png else None
    maps = sequence.depth[:, 0].double().cpu().numpy()
    if depth_dir is not None:
        depth_dir.mkdir(exist_ok=True)
        for name, d in zip(names, maps, strict=True):
            np.save(depth_dir / f"{name}.npy", d.astype(np.float32))
    if png_dir is not None:
        from PIL import Image  # the writers' dependency (depthnormal[sfm]), as _save_image

        png_dir.mkdir(exist_ok=True)
        for name, d in zip(names, maps, strict=True):
            Image.fromarray(depth_to_png16(d, depth_scale)).save(png_dir / f"{name}.png", format="PNG")
    return FramesExport(frames, calibration, depth_dir, png_dir, float(depth_scale), names)
