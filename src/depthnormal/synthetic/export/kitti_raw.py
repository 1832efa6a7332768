r"""KITTI raw drives (see :mod:`depthnormal.synthetic.export` for the tree).

**Calibration.** The rendered camera is KITTI's camera 2. Its rectified projection is
``P_rect_02 = [K | (fx b, 0, 0)]`` with ``b = 0.06`` m (camera 2 sits 6 cm left of the
rectified camera 0, like KITTI's) and ``P_rect_02[2, 3] = 0``, so the third homogeneous
coordinate of a projection is the renderer's z-depth. ``R_rect_00`` and the
Velodyne-to-camera transform are KITTI-like (the Velodyne frame is x forward, y left,
z up, mounted above and behind the camera). All matrices are used exactly as written
to the text files (six-decimal ``%e``), so reading them back reproduces the points.

**Scans.** Each scan samples the rendered depth at pixel centers along scan lines (every
``beam_spacing``-th row with a slow vertical wobble, every ``point_spacing``-th column
with random jitter: about 4% of the pixels, like KITTI's projected scans),
back-projects them (:func:`depthnormal.geometry.back_project`), transforms the points
into the Velodyne frame and stores them as float32 with the pixel's grey value as
reflectance; it adds points hit by Velodyne rays outside the camera's view (behind,
beside, below), which a projection must drop. Projecting a scan with
:func:`depthnormal.formats.kitti.project_velodyne` reproduces the rendered depth at the
sampled pixels (to float32 precision) and nothing elsewhere.

**OXTS** files (:mod:`depthnormal.synthetic.export.oxts`) follow the camera path at
10 Hz. ``hold_frames`` inserts a repeat of a frame with zero velocity after it, a static
frame for a preparer to detect.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from depthnormal.formats.kitti import (
    KittiCalibration,
    read_kitti_calibration,
    write_calib_file,
    write_velodyne,
)
from depthnormal.synthetic.export._images import _save_image
from depthnormal.synthetic.export.oxts import OXTS_FIELDS, _format_oxts, _oxts, _timestamps
from depthnormal.synthetic.export.scans import _scan
from depthnormal.synthetic.families import make_scene
from depthnormal.synthetic.sequence import SyntheticSequence
from depthnormal.viz import to_uint8

_BASELINE_02 = 0.06
# KITTI-like extrinsics (close to those of the 2011_09_26 drives).
_R_RECT_00 = np.array(
    [
        [0.9999239, 0.00983776, -0.007445048],
        [-0.009869795, 0.9999421, -0.004278459],
        [0.007402527, 0.004351614, 0.9999631],
    ]
)
_VELO_R = np.array(
    [
        [0.007533745, -0.9999714, -0.0006166020],
        [0.01480249, 0.0007280733, -0.9998902],
        [0.9998621, 0.007523790, 0.01480755],
    ]
)
_VELO_T = np.array([-0.004069766, -0.07631618, -0.2717806])


@dataclass(frozen=True)
class KittiDrive:
    """What :func:`write_kitti_raw` wrote for one sequence.

    Attributes:
        path: the drive folder ``<root>/<date>/<date>_drive_<NNNN>_sync``.
        frames: source frame index of each written frame (a held frame appears twice).
        points_in_view: per written frame, how many Velodyne points were sampled from the
            image (all other points of the scan lie outside the view).

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_kitti_raw
        >>> with tempfile.TemporaryDirectory() as d:
        ...     drive = write_kitti_raw(d, [render_sequence("room", 0, 1, height=16, width=52)])[0]
        ...     drive.frames, 0 < drive.points_in_view[0] < 16 * 52
        ((0,), True)
    """

    path: Path
    frames: tuple[int, ...]
    points_in_view: tuple[int, ...]


def _calibration_entries(K: np.ndarray, height: int, width: int) -> dict[str, str | np.ndarray]:
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    entries: dict[str, str | np.ndarray] = {
        "calib_time": "09-Jan-2012 13:57:47",
        "corner_dist": np.array([0.0995]),
    }
    # Cameras 0-3 at KITTI-like offsets (m) along x of the rectified camera 0.
    for cam, baseline in ((0, 0.0), (1, -0.537), (2, _BASELINE_02), (3, -0.474)):
        P = np.array([[fx, 0.0, cx, fx * baseline], [0.0, fy, cy, 0.0], [0.0, 0.0, 1.0, 0.0]])
        entries.update(
            {
                f"S_{cam:02d}": np.array([width, height], dtype=np.float64),
                f"K_{cam:02d}": K,
                f"D_{cam:02d}": np.zeros(5),
                f"R_{cam:02d}": np.eye(3) if cam == 0 else _R_RECT_00.T,
                f"T_{cam:02d}": np.array([-baseline, 0.0, 0.0]),
                f"S_rect_{cam:02d}": np.array([width, height], dtype=np.float64),
                f"R_rect_{cam:02d}": _R_RECT_00 if cam == 0 else np.eye(3),
                f"P_rect_{cam:02d}": P,
            }
        )
    return entries


def write_kitti_raw(
    root: str | os.PathLike,
    sequences: Sequence[SyntheticSequence],
    *,
    date: str = "2011_09_26",
    first_drive: int = 1,
    hold_frames: Iterable[int] = (),
    beam_spacing: int = 4,
    point_spacing: int = 6,
    outside_points: int = 1500,
) -> list[KittiDrive]:
    """Write sequences as KITTI raw drives with Velodyne scans of their depth (see the module notes).

    Conventions:
        The rendered camera is KITTI's camera 2; Velodyne frame x forward, y left, z up;
        frames at 10 Hz.

    Args:
        root: output folder (created).
        sequences: rendered sequences sharing one intrinsics matrix and image size (a
            date folder has one calibration); drive ``first_drive + i`` is ``sequences[i]``.
        date: the date folder name, ``YYYY_MM_DD``.
        first_drive: number of the first drive.
        hold_frames: source frame indices after which the car stands still for one
            frame: that frame is written twice, the second time with zero velocity.
        beam_spacing: rows between scan lines.
        point_spacing: columns between points on a scan line.
        outside_points: Velodyne rays per scan cast outside the camera's view.

    Returns:
        One :class:`KittiDrive` per sequence.

    Raises:
        ValueError: on an empty list, bad options, or sequences with different intrinsics.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_kitti_raw
        >>> seq = render_sequence("street", 0, 2, height=16, width=52)
        >>> with tempfile.TemporaryDirectory() as d:
        ...     drive = write_kitti_raw(d, [seq], hold_frames=[0])[0]
        ...     drive.path.name, drive.frames, sorted(p.name for p in drive.path.iterdir())
        ('2011_09_26_drive_0001_sync', (0, 0, 1), ['image_02', 'oxts', 'velodyne_points'])
    """
    if len(sequences) == 0:
        raise ValueError("sequences must not be empty")
    for name, value in (
        ("beam_spacing", beam_spacing),
        ("point_spacing", point_spacing),
        ("first_drive", first_drive),
    ):
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")
    if outside_points < 0:
        raise ValueError(f"outside_points must be >= 0, got {outside_points}")
    hold = set(hold_frames)
    K = sequences[0].intrinsics.double().cpu()
    height, width = sequences[0].images.shape[-2:]
    for s in sequences[1:]:
        if s.images.shape[-2:] != (height, width) or not torch.equal(s.intrinsics.double().cpu(), K):
            raise ValueError(
                "sequences must share one intrinsics matrix and image size (one calibration per date)"
            )
    date_dir = Path(root) / date
    date_dir.mkdir(parents=True, exist_ok=True)
    cam_entries = _calibration_entries(K.numpy(), height, width)
    write_calib_file(date_dir / "calib_cam_to_cam.txt", cam_entries)
    write_calib_file(
        date_dir / "calib_velo_to_cam.txt",
        {
            "calib_time": "15-Mar-2012 11:37:16",
            "R": _VELO_R,
            "T": _VELO_T,
            "delta_f": np.zeros(2),
            "delta_c": np.zeros(2),
        },
    )
    write_calib_file(
        date_dir / "calib_imu_to_velo.txt",
        {
            "calib_time": "25-May-2012 16:47:16",
            "R": np.eye(3),
            "T": np.array([-0.8086759, 0.3195559, -0.7997231]),
        },
    )
    calib = read_kitti_calibration(date_dir, camera=2)  # exactly what a reader will use
    drives = []
    for i, seq in enumerate(sequences):
        drives.append(
            _write_drive(
                date_dir, date, first_drive + i, seq, calib, hold, beam_spacing, point_spacing, outside_points
            )
        )
    return drives


def _write_drive(
    date_dir: Path,
    date: str,
    number: int,
    seq: SyntheticSequence,
    calib: KittiCalibration,
    hold: set[int],
    beam_spacing: int,
    point_spacing: int,
    outside_points: int,
) -> KittiDrive:
    drive = date_dir / f"{date}_drive_{number:04d}_sync"
    for sub in ("image_02/data", "velodyne_points/data", "oxts/data"):
        (drive / sub).mkdir(parents=True, exist_ok=True)
    order: list[int] = []
    for t in range(len(seq)):
        order.append(t)
        if t in hold:
            order.append(t)
    world_to_camera = seq.world_to_camera.double().cpu().numpy()
    scene = make_scene(seq.family, seq.seed, len(seq))
    counts = []
    for k, t in enumerate(order):
        g = torch.Generator().manual_seed(seq.seed * 1000 + t)
        image = to_uint8(seq.images[t].double().cpu())
        _save_image(drive / "image_02" / "data" / f"{k:010d}.png", image, "png", 100)
        points, in_view = _scan(scene, seq, t, calib, beam_spacing, point_spacing, outside_points, g)
        write_velodyne(drive / "velodyne_points" / "data" / f"{k:010d}.bin", points)
        counts.append(in_view)
    # OXTS from the written frame order (a held frame has the same pose: zero velocity).
    inverse = np.linalg.inv(world_to_camera[order])
    centers, R_wc = inverse[:, :3, 3], inverse[:, :3, :3]
    angles = scene.trajectory.centers_and_angles(len(seq))[1].numpy()[order]
    for k, row in enumerate(_oxts(centers, R_wc, angles)):
        (drive / "oxts" / "data" / f"{k:010d}.txt").write_text(_format_oxts(row))
    (drive / "oxts" / "dataformat.txt").write_text("".join(f"{f}\n" for f in OXTS_FIELDS))
    stamps = _timestamps(len(order))
    for sub in ("image_02", "velodyne_points", "oxts"):
        (drive / sub / "timestamps.txt").write_text(stamps)
    return KittiDrive(drive, tuple(order), tuple(counts))
