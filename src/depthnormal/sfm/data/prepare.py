"""KITTI raw drives to SfMLearner's prepared format (read by :class:`~depthnormal.sfm.data.KittiPrepared`).

**Which frames.** Drives of the 28 Eigen test scenes
(:data:`~depthnormal.sfm.data.EIGEN_TEST_SCENES`) are left out, as in SfMLearner.
A target frame whose vehicle speed (from ``oxts``: forward and lateral velocity)
is below ``min_speed`` counts as static and is left out too (the paper follows
Zhou et al. in excluding static frames; they used optical flow, the recorded
speed needs no extra model). Both color cameras are used, independently, as in
the paper. Snippets go to ``val.txt`` by a hash of drive, frame and seed.

**Resizing.** Frames are resized bilinearly with anti-aliasing and
``align_corners=False``, the intrinsics with the library's one rule,
:func:`~depthnormal.geometry.scale_intrinsics`, and the Velodyne projection of
the validation ground truth with the same pixel map (:func:`projection_for_size`).
Both start from the calibration's own image size (``S_rect_0c``), the size its
``P_rect_0c`` describes; a frame of any other size is refused, naming it, rather
than given intrinsics of the wrong scale.

**Malformed input** stops the preparation with a one-line
:class:`~depthnormal.formats.DataFileError` (a :class:`ValueError`) or
:class:`FileNotFoundError` naming the file: a corrupt or truncated PNG, a frame of
another size than the calibration's, a malformed calibration (see
:mod:`depthnormal.formats.kitti`), an OXTS record that is not 30 numbers or a frame
without one (where the drive has ``oxts/data``; a drive without it keeps all frames),
a Velodyne scan that is not whole float32 points.

**Nothing half-written.** The output is written into a hidden folder beside
``out_dir`` (``.<name>.partial-*``) and renamed into place only when complete, so a
failure or an interruption leaves ``out_dir`` as it was (a folder a kill left behind
is removed by the next preparation into the same ``out_dir``). An ``out_dir`` that
exists and is not empty is refused unless ``overwrite=True``, which replaces it whole.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

import numpy as np
import torch
from torch import Tensor

from depthnormal._checks import check_sequence_length
from depthnormal.formats import DataFileError
from depthnormal.formats.kitti import (
    KittiCalibration,
    project_velodyne,
    read_kitti_calibration,
    read_oxts,
    read_velodyne,
    velodyne_to_image,
)
from depthnormal.geometry.camera import scale_intrinsics
from depthnormal.sfm.data._io import read_image, resize, save_image
from depthnormal.sfm.data.eigen import EIGEN_TEST_SCENES

#: Image file format of the prepared strips.
ImageFormat = Literal["jpg", "png"]


def _drive_name(drive_dir: Path) -> str:
    """``2011_09_26_drive_0001`` from ``.../2011_09_26_drive_0001_sync``."""
    return drive_dir.name.removesuffix("_sync")


def _speeds(drive_dir: Path, frames: Sequence[Path]) -> np.ndarray | None:
    """Planar vehicle speed (m/s) of each frame from its oxts record (vf, vl at 8, 9).

    None for a drive without ``oxts/data``; a frame without a record is an error.
    """
    folder = drive_dir / "oxts" / "data"
    if not folder.is_dir():
        return None
    speeds = []
    for frame in frames:
        record = folder / f"{frame.stem}.txt"
        if not record.is_file():
            raise FileNotFoundError(
                f"{record} not found: the drive has oxts records but none for frame {frame.name} "
                "(its speed decides whether it is static)"
            )
        values = read_oxts(record)
        if not np.isfinite(values[8:10]).all():
            raise DataFileError(record, f"the velocities vf, vl must be finite, got {values[8]} {values[9]}")
        speeds.append(float(np.hypot(values[8], values[9])))
    return np.asarray(speeds)


def _frame(path: Path, calib: KittiCalibration, camera: int, size: tuple[int, int]) -> Tensor:
    """A raw frame at the calibration's size, resized to ``size``; refuses any other size."""
    image = read_image(path)
    h, w = image.shape[-2:]
    if (h, w) != tuple(calib.image_size):
        H, W = calib.image_size
        raise DataFileError(
            path,
            f"is {h}x{w} pixels (HxW), but S_rect_{camera:02d} of "
            f"{path.parents[3] / 'calib_cam_to_cam.txt'} is {H}x{W}: its intrinsics would be "
            "scaled wrongly (all frames of a drive must have the calibration's size)",
        )
    return resize(image, size)


def _check_out_dir(raw: Path, out: Path, overwrite: bool) -> None:
    """Refuse an output that would clobber data; before any work."""
    raw_abs, out_abs = raw.resolve(), out.resolve()
    if raw_abs == out_abs or out_abs in raw_abs.parents:
        raise ValueError(f"the output folder {out} holds the raw data {raw}: choose another one")
    if out.exists() and not out.is_dir():
        raise ValueError(f"the output folder {out} is a file")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise ValueError(
            f"the output folder {out} exists and is not empty: remove it, choose another one, "
            "or overwrite it (overwrite=True; prepare-kitti --overwrite)"
        )


def _partial_prefix(out: Path) -> str:
    return f".{out.name}.partial-"


def _start_partial(out: Path) -> Path:
    """A fresh hidden folder beside ``out``; removes those a killed preparation left."""
    parent = out.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        for stale in parent.glob(_partial_prefix(out) + "*"):
            if stale.is_dir():
                shutil.rmtree(stale, ignore_errors=True)
        partial = parent / f"{_partial_prefix(out)}{os.getpid()}-{secrets.token_hex(4)}"
        partial.mkdir()
    except OSError as err:
        raise ValueError(f"cannot write the output folder {out}: {err.strerror or err}") from None
    return partial


def _move_into_place(partial: Path, out: Path) -> None:
    """Rename the finished ``partial`` to ``out``, replacing an existing ``out`` whole."""
    if out.exists():
        old = out.parent / f"{_partial_prefix(out)}old-{secrets.token_hex(4)}"
        out.rename(old)
        partial.rename(out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        partial.rename(out)


def _in_val(folder: str, frame: str, val_fraction: float, seed: int) -> bool:
    digest = hashlib.sha256(f"{seed}/{folder}/{frame}".encode()).digest()
    return int.from_bytes(digest[:8], "little") / 2**64 < val_fraction


def projection_for_size(
    projection: np.ndarray, from_size: tuple[int, int], to_size: tuple[int, int]
) -> np.ndarray:
    """A ``(3, 4)`` projection to pixels re-expressed for an image resized to ``to_size``.

    The resize (``align_corners=False``) maps pixel ``u`` to ``(u + 0.5) s - 0.5`` with
    ``s = W' / W``, on homogeneous pixels a scale and a shift of the first two rows,
    which leaves the third -- the depth -- unchanged. That map is
    :func:`~depthnormal.geometry.scale_intrinsics` of the identity, applied to the
    projection from the left.

    Example:
        >>> P = np.array([[100.0, 0, 50, 0], [0, 100, 20, 0], [0, 0, 1, 0]])
        >>> projection_for_size(P, (40, 100), (20, 50))[:2, :3]
        array([[50.  ,  0.  , 24.75],
               [ 0.  , 50.  ,  9.75]])
    """
    factor = (from_size[0] / to_size[0], from_size[1] / to_size[1])
    to_output = scale_intrinsics(torch.eye(3, dtype=torch.float64), factor).numpy()
    return to_output @ np.asarray(projection, dtype=np.float64)


@dataclass
class PrepareSummary:
    """What :func:`prepare_kitti` wrote.

    Attributes:
        train: number of training snippets.
        val: number of validation snippets.
        skipped_test_drives: drives left out as Eigen test scenes.
        skipped_static: target frames left out as static.
        folders: snippet folders written.

    Example:
        >>> PrepareSummary(train=8, val=1, skipped_test_drives=[], skipped_static=0, folders=["a"]).train
        8
    """

    train: int
    val: int
    skipped_test_drives: list[str]
    skipped_static: int
    folders: list[str]


def prepare_kitti(
    raw_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    height: int = 128,
    width: int = 416,
    sequence_length: int = 3,
    cameras: Sequence[int] = (2, 3),
    min_speed: float = 1.0,
    val_fraction: float = 0.1,
    seed: int = 0,
    image_format: ImageFormat = "jpg",
    overwrite: bool = False,
) -> PrepareSummary:
    """Convert KITTI raw drives into SfMLearner's prepared format (see the module notes).

    Args:
        raw_dir: root of the raw data (``<date>/<date>_drive_<NNNN>_sync/...`` and
            ``<date>/calib_*.txt``).
        out_dir: where to write.
        height: output frame height.
        width: output frame width.
        sequence_length: frames per snippet (odd, at least 3).
        cameras: color cameras to use (2 left, 3 right).
        min_speed: target frames slower than this (m/s) are static and left out.
        val_fraction: share of snippets (by a hash of drive and frame) for ``val.txt``;
            those get the Velodyne ground truth as ``<frame>_depth.npy``.
        seed: seed of that split.
        image_format: ``"jpg"`` (SfMLearner's) or ``"png"``.
        overwrite: replace an ``out_dir`` that exists and is not empty (otherwise refused).

    Returns:
        A :class:`PrepareSummary`.

    Raises:
        FileNotFoundError: if ``raw_dir`` holds no drive, or a file it needs is missing.
        ~depthnormal.formats.DataFileError: if an input file is malformed (see the module notes); ``out_dir``
            is left as it was.
        ValueError: on bad options, or an ``out_dir`` that is a file, holds ``raw_dir``,
            cannot be written, or is not empty without ``overwrite``.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_kitti_raw
        >>> with tempfile.TemporaryDirectory() as d:
        ...     _ = write_kitti_raw(f"{d}/raw", [render_sequence("street", 0, 4, height=16, width=48)])
        ...     summary = prepare_kitti(f"{d}/raw", f"{d}/prepared", height=8, width=24, cameras=(2,))
        >>> summary.train + summary.val, summary.folders
        (2, ['2011_09_26_drive_0001_sync_02'])
    """
    raw, out = Path(raw_dir), Path(out_dir)
    check_sequence_length(sequence_length)
    if image_format not in get_args(ImageFormat):
        raise ValueError(f"image_format must be one of {get_args(ImageFormat)}, got {image_format!r}")
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must lie in [0, 1), got {val_fraction}")
    bad = [c for c in cameras if c not in (0, 1, 2, 3)]
    if bad or not cameras:
        raise ValueError(f"cameras must be some of 0, 1, 2, 3, got {tuple(cameras)}")
    drives = sorted(p for p in raw.glob("*/*_sync") if p.is_dir())
    if not drives:
        raise FileNotFoundError(f"no KITTI drives (<date>/<date>_drive_NNNN_sync) under {raw}")
    _check_out_dir(raw, out, overwrite)
    partial = _start_partial(out)
    try:
        summary = _prepare_into(
            drives,
            partial,
            (height, width),
            sequence_length,
            cameras,
            min_speed,
            val_fraction,
            seed,
            image_format,
        )
        _move_into_place(partial, out)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return summary


def _prepare_into(
    drives: list[Path],
    out: Path,
    size: tuple[int, int],
    sequence_length: int,
    cameras: Sequence[int],
    min_speed: float,
    val_fraction: float,
    seed: int,
    image_format: str,
) -> PrepareSummary:
    """The work of :func:`prepare_kitti`, into the (new, empty) folder ``out``."""
    height, width = size
    half = sequence_length // 2
    lines: dict[str, list[str]] = {"train": [], "val": []}
    skipped_test: list[str] = []
    skipped_static = 0
    folders: list[str] = []
    for drive in drives:
        if _drive_name(drive) in EIGEN_TEST_SCENES:
            skipped_test.append(_drive_name(drive))
            continue
        for camera in cameras:
            frames = sorted((drive / f"image_{camera:02d}" / "data").glob("*.png"))
            if len(frames) < sequence_length:
                continue
            calib = read_kitti_calibration(drive.parent, camera=camera)
            # The calibration describes images of its S_rect size; every frame must have it.
            full = calib.image_size
            K = scale_intrinsics(
                torch.from_numpy(calib.intrinsics).float(), (full[0] / height, full[1] / width)
            )
            P_out = projection_for_size(velodyne_to_image(calib), full, size)
            speeds = _speeds(drive, frames)
            folder = f"{drive.name}_{camera:02d}"
            target_dir = out / folder
            target_dir.mkdir(exist_ok=True)
            folders.append(folder)
            cache: dict[int, Tensor] = {}
            for t in range(half, len(frames) - half):
                if speeds is not None and speeds[t] < min_speed:
                    skipped_static += 1
                    continue
                for i in range(t - half, t + half + 1):
                    if i not in cache:
                        cache[i] = _frame(frames[i], calib, camera, size)
                for i in [i for i in cache if i < t - half]:
                    del cache[i]
                strip = torch.cat([cache[i] for i in range(t - half, t + half + 1)], dim=2)
                name = frames[t].stem
                save_image(target_dir / f"{name}.{image_format}", strip)
                (target_dir / f"{name}_cam.txt").write_text(
                    ",".join(f"{v:.9g}" for v in K.flatten().tolist())
                )
                split = "val" if _in_val(folder, name, val_fraction, seed) else "train"
                lines[split].append(f"{folder} {name}")
                scan = drive / "velodyne_points" / "data" / f"{name}.bin"
                if split == "val" and scan.is_file():
                    depth = project_velodyne(read_velodyne(scan), P_out, height, width)
                    if (depth > 0).any():  # a scan with no point in view is no ground truth
                        np.save(target_dir / f"{name}_depth.npy", depth.astype(np.float32))
    for split, listed in lines.items():
        (out / f"{split}.txt").write_text("".join(f"{line}\n" for line in listed))
    return PrepareSummary(len(lines["train"]), len(lines["val"]), skipped_test, skipped_static, folders)
