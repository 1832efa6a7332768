r"""Write synthetic sequences as KITTI-style file trees, for testing the KITTI code.

**SfMLearner prepared format** (:func:`write_sfmlearner`), as produced by SfMLearner's
``prepare_train_data.py``::

    <root>/<family>_<seed>/000001.jpg        snippet of frames 0, 1, 2 side by side (3W x H)
    <root>/<family>_<seed>/000001_cam.txt    fx,0,cx,0,fy,cy,0,0,1 (K row-major, comma-separated)
    <root>/train.txt, <root>/val.txt         lines "<folder> <frame id>"

A snippet of ``L`` frames (odd) is named after its middle (target) frame and holds the
frames ``t - L//2 .. t + L//2`` from left to right. Whole sequences go either to
``train.txt`` or ``val.txt`` (the last ones are validation), so the lists are disjoint.

**KITTI raw** (:func:`write_kitti_raw`)::

    <root>/<date>/calib_cam_to_cam.txt, calib_velo_to_cam.txt, calib_imu_to_velo.txt
    <root>/<date>/<date>_drive_<NNNN>_sync/image_02/data/<%010d>.png, image_02/timestamps.txt
    <root>/<date>/<date>_drive_<NNNN>_sync/velodyne_points/data/<%010d>.bin, timestamps.txt
    <root>/<date>/<date>_drive_<NNNN>_sync/oxts/data/<%010d>.txt, timestamps.txt, dataformat.txt

The rendered camera is KITTI's camera 2. Its rectified projection is
``P_rect_02 = [K | (fx b, 0, 0)]`` with ``b = 0.06`` m (camera 2 sits 6 cm left of the
rectified camera 0, like KITTI's) and ``P_rect_02[2, 3] = 0``, so the third homogeneous
coordinate of a projection is the renderer's z-depth. ``R_rect_00`` and the
Velodyne-to-camera transform are KITTI-like (the Velodyne frame is x forward, y left,
z up, mounted above and behind the camera). All matrices are used exactly as written
to the text files (six-decimal ``%e``), so reading them back reproduces the points.

Each scan samples the rendered depth at pixel centers along scan lines (every
``beam_spacing``-th row with a slow vertical wobble, every ``point_spacing``-th column
with random jitter: about 4% of the pixels, like KITTI's projected scans), transforms
the points into the Velodyne frame and stores them as float32 with the pixel's grey
value as reflectance; it adds points hit by Velodyne rays outside the camera's view
(behind, beside, below), which a projection must drop. Projecting a scan with
:func:`depthnormal.formats.kitti.project_velodyne` reproduces the rendered
depth at the sampled pixels (to float32 precision) and nothing elsewhere.

``oxts`` files hold KITTI's 30 values (lat, lon, alt, roll, pitch, yaw, vn, ve, vf, vl,
vu, ax, ay, az, af, al, au, wx, wy, wz, wf, wl, wu, pos_accuracy, vel_accuracy,
navstat, numsats, posmode, velmode, orimode) computed from the camera path at 10 Hz
(velocities by backward differences). ``hold_frames`` inserts a repeat of a frame
with zero velocity after it, a static frame for a preparer to detect.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Literal

import numpy as np
import torch

from depthnormal.formats.kitti import (
    KittiCalibration,
    read_kitti_calibration,
    velodyne_to_image,
    write_calib_file,
    write_velodyne,
)
from depthnormal.synthetic.primitives import cast_rays
from depthnormal.synthetic.render import SyntheticSequence
from depthnormal.synthetic.scenes import Scene, make_scene
from depthnormal.viz import to_uint8

__all__ = ["OXTS_FIELDS", "KittiDrive", "sfmlearner_folder", "write_kitti_raw", "write_sfmlearner"]

#: The 30 OXTS fields in file order.
OXTS_FIELDS: tuple[str, ...] = (
    "lat",
    "lon",
    "alt",
    "roll",
    "pitch",
    "yaw",
    "vn",
    "ve",
    "vf",
    "vl",
    "vu",
    "ax",
    "ay",
    "az",
    "af",
    "al",
    "au",
    "wx",
    "wy",
    "wz",
    "wf",
    "wl",
    "wu",
    "pos_accuracy",
    "vel_accuracy",
    "navstat",
    "numsats",
    "posmode",
    "velmode",
    "orimode",
)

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
_START = datetime(2011, 9, 26, 13, 2, 25, 964389)
_LAT0, _LON0, _ALT0 = 49.011212804408, 8.4228850417969, 112.83492279053
_EARTH = 6378137.0


def _save_image(path: Path, array: np.ndarray, image_format: str, quality: int) -> None:
    try:
        from PIL import Image
    except ImportError as error:  # pragma: no cover - depends on the environment
        raise ImportError("the writers need Pillow: pip install 'depthnormal[sfm]'") from error
    image = Image.fromarray(array)
    if image_format == "jpg":
        image.save(path, format="JPEG", quality=quality)
    else:
        image.save(path, format="PNG")


def sfmlearner_folder(sequence: SyntheticSequence) -> str:
    """Folder name of a sequence in the SfMLearner tree: ``<family>_<seed, 7 digits>``.

    Args:
        sequence: a rendered sequence.

    Returns:
        The name.

    Example:
        >>> from depthnormal.synthetic.render import render_sequence
        >>> sfmlearner_folder(render_sequence("room", 12, 1, height=4, width=8))
        'room_0000012'
    """
    return f"{sequence.family}_{sequence.seed:07d}"


def write_sfmlearner(
    root: str | os.PathLike,
    sequences: Sequence[SyntheticSequence],
    *,
    sequence_length: int = 3,
    val_fraction: float = 0.25,
    image_format: Literal["jpg", "png"] = "jpg",
    quality: int = 95,
) -> dict[str, list[str]]:
    """Write sequences in SfMLearner's prepared-data format (see the module notes).

    Args:
        root: output folder (created).
        sequences: rendered sequences, each with at least ``sequence_length`` frames and
            a distinct ``(family, seed)``.
        sequence_length: frames per snippet, odd and >= 3.
        val_fraction: share of the sequences (the last ones) listed in ``val.txt``;
            at least one sequence stays in training and, when there are two or more
            sequences and the fraction is positive, at least one goes to validation.
        image_format: ``"jpg"`` (as SfMLearner) or ``"png"`` (lossless).
        quality: JPEG quality.

    Returns:
        ``{"train": [...], "val": [...]}``, the lines written to ``train.txt`` and ``val.txt``.

    Raises:
        ValueError: on bad options, a too short sequence or repeated folder names.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic.render import render_sequence
        >>> seqs = [render_sequence("room", s, 3, height=8, width=16) for s in (0, 1)]
        >>> with tempfile.TemporaryDirectory() as d:
        ...     write_sfmlearner(d, seqs, val_fraction=0.5)
        {'train': ['room_0000000 000001'], 'val': ['room_0000001 000001']}
    """
    if sequence_length < 3 or sequence_length % 2 == 0:
        raise ValueError(f"sequence_length must be odd and >= 3, got {sequence_length}")
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must lie in [0, 1), got {val_fraction}")
    if image_format not in ("jpg", "png"):
        raise ValueError(f"image_format must be 'jpg' or 'png', got {image_format!r}")
    if len(sequences) == 0:
        raise ValueError("sequences must not be empty")
    names = [sfmlearner_folder(s) for s in sequences]
    if len(set(names)) != len(names):
        raise ValueError(f"sequences must have distinct (family, seed), got folders {names}")
    n_val = min(
        len(sequences) - 1,
        max(1 if val_fraction > 0 and len(sequences) > 1 else 0, round(val_fraction * len(sequences))),
    )
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    half = sequence_length // 2
    lists: dict[str, list[str]] = {"train": [], "val": []}
    for k, (seq, name) in enumerate(zip(sequences, names, strict=True)):
        if len(seq) < sequence_length:
            raise ValueError(
                f"sequence {name} has {len(seq)} frames, fewer than sequence_length={sequence_length}"
            )
        folder = root / name
        folder.mkdir(exist_ok=True)
        K = seq.intrinsics.double().cpu().numpy()
        cam = ",".join(repr(float(v)) for v in K.ravel())
        frames = [to_uint8(im) for im in seq.images]
        split = "val" if k >= len(sequences) - n_val else "train"
        for t in range(half, len(seq) - half):
            strip = np.concatenate(frames[t - half : t + half + 1], axis=1)
            _save_image(folder / f"{t:06d}.{image_format}", strip, image_format, quality)
            (folder / f"{t:06d}_cam.txt").write_text(cam + "\n")
            lists[split].append(f"{name} {t:06d}")
    for split, lines in lists.items():
        (root / f"{split}.txt").write_text("".join(line + "\n" for line in lines))
    return lists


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
        >>> from depthnormal.synthetic.render import render_sequence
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


def _timestamps(count: int) -> str:
    lines = []
    for i in range(count):
        t = _START + timedelta(microseconds=100_000 * i)
        lines.append(t.strftime("%Y-%m-%d %H:%M:%S.") + f"{t.microsecond:06d}" + "000")
    return "\n".join(lines) + "\n"


def _scan_pixels(
    height: int, width: int, beam_spacing: int, point_spacing: int, g: torch.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels ``(v, u)`` of one scan: wobbly rows, jittered columns, all distinct."""
    us, vs = [], []
    phase = float(torch.rand((), generator=g)) * 2 * math.pi
    for v0 in range(int(torch.randint(0, beam_spacing, (), generator=g)), height, beam_spacing):
        u = (
            np.arange(0, width, point_spacing)
            + torch.randint(0, point_spacing, (len(range(0, width, point_spacing)),), generator=g).numpy()
        )
        u = u[u < width]
        wobble = np.round(0.8 * np.sin(2 * math.pi * u / max(width, 1) * 1.5 + phase + v0)).astype(np.int64)
        v = np.clip(v0 + wobble, 0, height - 1)
        us.append(u)
        vs.append(v)
    u = np.concatenate(us)
    v = np.concatenate(vs)
    flat = np.unique(v * width + u)
    return flat // width, flat % width


def _oxts(centers: np.ndarray, R_wc: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """``(T, 30)`` OXTS rows from camera centers, camera-to-world rotations and ``(yaw, pitch, roll)``.

    Velocities are backward differences at 10 Hz (frame 0: forward difference),
    accelerations and angular rates backward differences of those (frame 0: zero).
    """
    count = len(centers)
    rate = 10.0
    velocity = np.zeros_like(centers)
    accel = np.zeros_like(centers)
    turn = np.zeros_like(angles)
    if count > 1:
        velocity[1:] = (centers[1:] - centers[:-1]) * rate
        velocity[0] = (centers[1] - centers[0]) * rate
        accel[1:] = (velocity[1:] - velocity[:-1]) * rate
        turn[1:] = (angles[1:] - angles[:-1]) * rate
    # Vehicle axes in the world: forward = camera z, left = -camera x, up = -camera y.
    forward, left, up = R_wc[:, :, 2], -R_wc[:, :, 0], -R_wc[:, :, 1]
    rows = np.zeros((count, 30))
    north, east, height = centers[:, 2], centers[:, 0], -centers[:, 1]
    rows[:, 0] = _LAT0 + np.degrees(north / _EARTH)
    rows[:, 1] = _LON0 + np.degrees(east / (_EARTH * math.cos(math.radians(_LAT0))))
    rows[:, 2] = _ALT0 + height
    yaw, pitch, roll = angles[:, 0], angles[:, 1], angles[:, 2]
    rows[:, 3] = roll
    rows[:, 4] = -pitch  # KITTI: positive = front down; ours: positive = looking up
    rows[:, 5] = math.pi / 2 - yaw  # KITTI: 0 = east, counter-clockwise; ours: 0 = north (+z), clockwise
    rows[:, 6], rows[:, 7] = velocity[:, 2], velocity[:, 0]  # vn, ve
    for k, axis in enumerate((forward, left, up)):
        rows[:, 8 + k] = (velocity * axis).sum(-1)  # vf, vl, vu
        rows[:, 11 + k] = rows[:, 14 + k] = (accel * axis).sum(-1)  # ax, ay, az and af, al, au
    rates = np.stack([turn[:, 2], -turn[:, 1], -turn[:, 0]], axis=-1)  # about forward, left, up
    rows[:, 17:20] = rates  # wx, wy, wz
    rows[:, 20:23] = rates  # wf, wl, wu
    rows[:, 23], rows[:, 24] = 0.05, 0.02  # pos_accuracy, vel_accuracy
    rows[:, 25:30] = (4, 10, 4, 4, 6)  # navstat, numsats, posmode, velmode, orimode
    return rows


def _format_oxts(row: np.ndarray) -> str:
    floats = " ".join(repr(float(v)) for v in row[:25])
    ints = " ".join(str(int(v)) for v in row[25:])
    return f"{floats} {ints}\n"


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
    """Write sequences as KITTI raw drives with Velodyne scans of their depth (module notes).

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
        >>> from depthnormal.synthetic.render import render_sequence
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


def _camera2_to_velodyne(points_cam2: np.ndarray, calib: KittiCalibration) -> np.ndarray:
    """Points in the rendered (camera 2) frame to the Velodyne frame, inverting the files' chain."""
    # P_rect = [K | K t] with t = (P[0, 3] / fx, P[1, 3] / fy, 0): camera 2 = rectified camera 0 + t.
    t = np.array([calib.P_rect[0, 3] / calib.P_rect[0, 0], calib.P_rect[1, 3] / calib.P_rect[1, 1], 0.0])
    rect0 = points_cam2 - t
    cam0 = np.linalg.solve(calib.R_rect, rect0.T).T
    return np.linalg.solve(calib.velo_to_cam[:3, :3], (cam0 - calib.velo_to_cam[:3, 3]).T).T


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
    height, width = seq.images.shape[-2:]
    K = seq.intrinsics.double().cpu().numpy()
    K_inv = np.linalg.inv(K)
    world_to_camera = seq.world_to_camera.double().cpu().numpy()
    scene = make_scene(seq.family, seq.seed, len(seq))
    P_velo = velodyne_to_image(calib)
    velo_origin_cam2 = _velodyne_origin_in_camera2(calib)  # where the extra rays start
    counts = []
    for k, t in enumerate(order):
        g = torch.Generator().manual_seed(seq.seed * 1000 + t)
        image = seq.images[t].double().cpu()
        _save_image(drive / "image_02" / "data" / f"{k:010d}.png", to_uint8(image), "png", 100)
        v, u = _scan_pixels(height, width, beam_spacing, point_spacing, g)
        depth = seq.depth[t, 0].double().cpu().numpy()[v, u]
        rays = K_inv @ np.stack([u, v, np.ones_like(u)]).astype(np.float64)
        inside = _camera2_to_velodyne((rays * depth).T, calib)
        grey = image.mean(0).numpy()[v, u]
        outside = _outside_points(
            scene, world_to_camera[t], velo_origin_cam2, calib, P_velo, height, width, outside_points, g
        )
        points = np.concatenate([np.column_stack([inside, grey]), outside])
        write_velodyne(drive / "velodyne_points" / "data" / f"{k:010d}.bin", points)
        counts.append(len(inside))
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


def _velodyne_origin_in_camera2(calib: KittiCalibration) -> np.ndarray:
    t = np.array([calib.P_rect[0, 3] / calib.P_rect[0, 0], calib.P_rect[1, 3] / calib.P_rect[1, 1], 0.0])
    return calib.R_rect @ calib.velo_to_cam[:3, 3] + t


def _outside_points(
    scene: Scene,
    world_to_camera: np.ndarray,
    origin_cam2: np.ndarray,
    calib: KittiCalibration,
    P_velo: np.ndarray,
    height: int,
    width: int,
    count: int,
    g: torch.Generator,
) -> np.ndarray:
    """Scene points hit by Velodyne rays that do not project into the image, ``(n, 4)``."""
    if count == 0:
        return np.zeros((0, 4))
    azimuth = torch.rand(count, generator=g, dtype=torch.float64) * 2 * math.pi
    elevation = torch.deg2rad(-24.8 + 26.8 * torch.rand(count, generator=g, dtype=torch.float64))
    # Directions in the Velodyne frame (x forward, y left, z up), then into camera 2.
    d_velo = torch.stack(
        [
            torch.cos(elevation) * torch.cos(azimuth),
            torch.cos(elevation) * torch.sin(azimuth),
            torch.sin(elevation),
        ],
        -1,
    ).numpy()
    d_cam2 = (calib.R_rect @ calib.velo_to_cam[:3, :3] @ d_velo.T).T
    camera_to_world = np.linalg.inv(world_to_camera)
    origin_w = camera_to_world[:3, :3] @ origin_cam2 + camera_to_world[:3, 3]
    d_w = d_cam2 @ camera_to_world[:3, :3].T
    hit = cast_rays(scene.primitives, torch.from_numpy(origin_w), torch.from_numpy(d_w))
    ok = torch.isfinite(hit.t).numpy()
    points_w = origin_w + hit.t.numpy()[ok, None] * d_w[ok]
    points_cam2 = (points_w - camera_to_world[:3, 3]) @ camera_to_world[:3, :3]
    velo = _camera2_to_velodyne(points_cam2, calib)
    proj = velo @ P_velo[:, :3].T + P_velo[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        u, v = proj[:, 0] / proj[:, 2], proj[:, 1] / proj[:, 2]
    # Keep only points a projection must drop: behind the camera or clearly outside the image.
    in_image = (proj[:, 2] > 0) & (u > -2) & (u < width + 1) & (v > -2) & (v < height + 1)
    velo = velo[~in_image]
    reflectance = torch.rand(len(velo), generator=g, dtype=torch.float64).numpy()
    return np.column_stack([velo, reflectance])
