r"""KITTI raw calibration files, Velodyne scans, and projection of scans to sparse depth.

File formats (KITTI raw, per date folder):

* ``calib_cam_to_cam.txt``: lines ``key: v1 v2 ...`` with, per camera ``xx``, ``S_xx``,
  ``K_xx``, ``D_xx``, ``R_xx``, ``T_xx``, ``S_rect_xx`` (width height), ``R_rect_xx``
  (3x3) and ``P_rect_xx`` (3x4, row-major), plus ``calib_time`` and ``corner_dist``;
* ``calib_velo_to_cam.txt``: ``R:`` (9 values, row-major) and ``T:`` (3 values), the
  rigid transform from the Velodyne frame (x forward, y left, z up) into the
  unrectified camera-0 frame;
* ``velodyne_points/data/*.bin``: float32 ``N x 4`` rows ``x, y, z, reflectance``;
* ``oxts/data/*.txt``: one line of 30 numbers per frame (GPS/IMU: position, attitude,
  velocities ``vn ve vf vl vu`` at indices 6-10, accelerations, rates, accuracies, modes).

**Malformed files.** The readers raise :class:`~depthnormal.formats.DataFileError` (a
:class:`ValueError`) whose one-line message names the file, the line where it applies, and
what is wrong: a missing or non-numeric calibration entry, one with the wrong number of
values, intrinsics that are not a pinhole matrix, a scan whose size is not a whole number
of points or that holds non-finite values, an OXTS record without 30 numbers. A missing
file is a :class:`FileNotFoundError`.

**Projection** (the Eigen-split ground truth of Eigen et al. 2014, as exported by the
SfMLearner / Monodepth evaluation tools): a Velodyne point :math:`X` maps to
:math:`p = P_{rect,c}\, R_{rect,00}\, [R \mid T]\, [X; 1]`; the pixel is
:math:`(p_0 / p_2, p_1 / p_2)` and the depth is the third homogeneous coordinate
:math:`p_2` (the z of the rectified camera 0, which equals camera ``c``'s z when
``P_rect[2, 3] = 0``). :func:`project_velodyne` drops points with :math:`p_2 \le 0`
and points outside the image, rounds to the nearest pixel center (pixel centers at
integers, the library's convention) and keeps the nearest point where several land on
one pixel. ``legacy=True`` instead reproduces the public export scripts exactly:
points with Velodyne ``x < 0`` are dropped first, the pixel index is
``round(u) - 1`` (their comment: "to get the exact same value as KITTI matlab code"),
and negative depths are zeroed at the end. Fixtures written by
:mod:`depthnormal.synthetic.export` round-trip exactly with the default.

Arrays here are numpy (file data); :func:`project_velodyne` also accepts tensors.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from depthnormal.formats._files import DataFileError, pinhole_problem, read_numbers, read_text
from depthnormal.formats.oxts import read_oxts  # part of this module's interface (in __all__)

__all__ = [
    "KittiCalibration",
    "format_calib_value",
    "project_velodyne",
    "read_calib_file",
    "read_kitti_calibration",
    "read_oxts",
    "read_velodyne",
    "velodyne_to_image",
    "write_calib_file",
    "write_velodyne",
]


def read_calib_file(path: str | os.PathLike) -> dict[str, np.ndarray]:
    r"""Parse a KITTI calibration text file into ``{key: float64 array}``.

    Lines are ``key: values``; entries whose values are not all numbers (such as
    ``calib_time``) are skipped.

    Args:
        path: the file.

    Returns:
        Flat float64 arrays per key (reshape them yourself, e.g. ``P_rect_02`` to 3x4).

    Raises:
        FileNotFoundError: if the file does not exist.
        ~depthnormal.formats.DataFileError: if it is not a text file.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     f = pathlib.Path(d) / "calib.txt"
        ...     _ = f.write_text("calib_time: 09-Jan-2012 13:57:47\nT: 1.0 -2.5e-01 3\n")
        ...     read_calib_file(f)
        {'T': array([ 1.  , -0.25,  3.  ])}
    """
    out: dict[str, np.ndarray] = {}
    for key, (_, rest) in _calib_entries(path).items():
        try:
            out[key] = np.array([float(v) for v in rest.split()], dtype=np.float64)
        except ValueError:
            continue
    return out


def _calib_entries(path: str | os.PathLike) -> dict[str, tuple[int, str]]:
    """``{key: (line number, text after the colon)}`` of a calibration file."""
    entries: dict[str, tuple[int, str]] = {}
    for number, line in enumerate(read_text(path).splitlines(), 1):
        if ":" in line:
            key, _, rest = line.partition(":")
            entries[key.strip()] = (number, rest)
    return entries


def _calib_values(path: Path, entries: dict[str, tuple[int, str]], key: str, count: int) -> np.ndarray:
    """The ``count`` finite numbers of entry ``key``, or a :class:`DataFileError` naming the line."""
    if key not in entries:
        raise DataFileError(path, f"has no {key} entry")
    line, text = entries[key]
    values = read_numbers(path, text, line, count, f"{key} must hold {count} numbers")
    if not np.isfinite(values).all():
        raise DataFileError(path, f"{key} holds NaN or inf", line=line)
    return values


def format_calib_value(values: np.ndarray | float) -> str:
    """Format numbers as KITTI does: ``%e`` with six decimals, space-separated.

    Args:
        values: numbers (any shape; flattened row-major).

    Returns:
        The text after ``key:``.

    Example:
        >>> format_calib_value([721.5377, 0.0])
        '7.215377e+02 0.000000e+00'
    """
    return " ".join(f"{v:.6e}" for v in np.asarray(values, dtype=np.float64).ravel())


def write_calib_file(path: str | os.PathLike, entries: Mapping[str, np.ndarray | float | str]) -> None:
    r"""Write ``key: values`` lines (strings verbatim, numbers by :func:`format_calib_value`).

    Args:
        path: the file.
        entries: keys in writing order.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     write_calib_file(pathlib.Path(d) / "c.txt", {"T": [0.5, 0.0, 0.0]})
        ...     (pathlib.Path(d) / "c.txt").read_text()
        'T: 5.000000e-01 0.000000e+00 0.000000e+00\n'
    """
    lines = [f"{k}: {v if isinstance(v, str) else format_calib_value(v)}" for k, v in entries.items()]
    Path(path).write_text("\n".join(lines) + "\n")


@dataclass(frozen=True)
class KittiCalibration:
    """The calibration of one KITTI camera and the Velodyne.

    Attributes:
        P_rect: ``(3, 4)`` rectified projection of the camera (``P_rect_0c``).
        R_rect: ``(3, 3)`` rectifying rotation of camera 0 (``R_rect_00``).
        velo_to_cam: ``(4, 4)`` Velodyne to (unrectified) camera 0.
        image_size: ``(H, W)`` of the rectified images (``S_rect_0c``).

    Example:
        >>> P = np.array([[100.0, 0, 50, 6], [0, 100, 20, 0], [0, 0, 1, 0]])
        >>> KittiCalibration(P, np.eye(3), np.eye(4), (32, 104)).intrinsics[0].tolist()
        [100.0, 0.0, 50.0]
    """

    P_rect: np.ndarray
    R_rect: np.ndarray
    velo_to_cam: np.ndarray
    image_size: tuple[int, int]

    @property
    def intrinsics(self) -> np.ndarray:
        """``(3, 3)`` pinhole matrix, the left 3x3 block of ``P_rect``."""
        return self.P_rect[:, :3].copy()


def read_kitti_calibration(calib_dir: str | os.PathLike, camera: int = 2) -> KittiCalibration:
    """Read ``calib_cam_to_cam.txt`` and ``calib_velo_to_cam.txt`` of a date folder.

    Args:
        calib_dir: the folder holding both files (e.g. ``<root>/2011_09_26``).
        camera: camera index 0-3 (2 is the left color camera).

    Returns:
        The calibration.

    Raises:
        FileNotFoundError: if a file is missing.
        ~depthnormal.formats.DataFileError: if a needed entry is missing, not numbers, of the wrong length, or
            not a camera (``P_rect``'s left block must be pinhole intrinsics, ``S_rect`` a
            positive whole width and height), naming the file and line.
        ValueError: if ``camera`` is not 0-3.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     P = np.array([[100.0, 0, 50, 6], [0, 100, 20, 0], [0, 0, 1, 0]])
        ...     write_calib_file(pathlib.Path(d) / "calib_cam_to_cam.txt",
        ...                      {"S_rect_02": [104, 32], "R_rect_00": np.eye(3), "P_rect_02": P})
        ...     write_calib_file(pathlib.Path(d) / "calib_velo_to_cam.txt", {"R": np.eye(3), "T": [0, 0, 0]})
        ...     read_kitti_calibration(d).image_size
        (32, 104)
    """
    if camera not in (0, 1, 2, 3):
        raise ValueError(f"camera must be 0, 1, 2 or 3, got {camera!r}")
    calib_dir = Path(calib_dir)
    cam_path, velo_path = calib_dir / "calib_cam_to_cam.txt", calib_dir / "calib_velo_to_cam.txt"
    cam, velo = _calib_entries(cam_path), _calib_entries(velo_path)
    velo_to_cam = np.eye(4)
    velo_to_cam[:3, :3] = _calib_values(velo_path, velo, "R", 9).reshape(3, 3)
    velo_to_cam[:3, 3] = _calib_values(velo_path, velo, "T", 3)
    size_key, p_key = f"S_rect_{camera:02d}", f"P_rect_{camera:02d}"
    width, height = _calib_values(cam_path, cam, size_key, 2)
    if not (width >= 1 and height >= 1 and width == round(width) and height == round(height)):
        raise DataFileError(
            cam_path,
            f"{size_key} must be a positive whole width and height, got {width:g} {height:g}",
            line=cam[size_key][0],
        )
    P_rect = _calib_values(cam_path, cam, p_key, 12).reshape(3, 4)
    problem = pinhole_problem(P_rect[:, :3])
    if problem is not None:
        raise DataFileError(cam_path, f"the intrinsics of {p_key} {problem}", line=cam[p_key][0])
    return KittiCalibration(
        P_rect=P_rect,
        R_rect=_calib_values(cam_path, cam, "R_rect_00", 9).reshape(3, 3),
        velo_to_cam=velo_to_cam,
        image_size=(round(height), round(width)),
    )


def velodyne_to_image(calibration: KittiCalibration) -> np.ndarray:
    r"""The ``(3, 4)`` matrix :math:`P_{rect} R_{rect,00} [R \mid T]` from Velodyne to pixels.

    Args:
        calibration: from :func:`read_kitti_calibration`.

    Returns:
        ``(3, 4)`` float64.

    Example:
        >>> c = KittiCalibration(np.hstack([np.eye(3), np.zeros((3, 1))]), np.eye(3), np.eye(4), (2, 2))
        >>> velodyne_to_image(c).shape
        (3, 4)
    """
    R_rect = np.eye(4)
    R_rect[:3, :3] = calibration.R_rect
    return calibration.P_rect @ R_rect @ calibration.velo_to_cam


def read_velodyne(path: str | os.PathLike) -> np.ndarray:
    """Read a KITTI ``.bin`` scan as ``(N, 4)`` float32 ``x, y, z, reflectance``.

    Args:
        path: the file.

    Returns:
        The points.

    Raises:
        FileNotFoundError: if the file does not exist.
        ~depthnormal.formats.DataFileError: if its size is not a whole number of 16-byte points (a truncated
            or foreign file) or it holds NaN or inf.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     write_velodyne(pathlib.Path(d) / "0.bin", np.ones((2, 4)))
        ...     read_velodyne(pathlib.Path(d) / "0.bin").shape
        (2, 4)
    """
    if Path(path).is_dir():
        raise DataFileError(path, "is a folder, not a Velodyne scan")
    data = np.fromfile(os.fspath(path), dtype=np.uint8)
    if data.size % 16:
        raise DataFileError(
            path,
            f"is not a Velodyne scan: {data.size} bytes is not a whole number of points "
            "(4 float32 each, 16 bytes); truncated?",
        )
    points = data.view(np.float32).reshape(-1, 4)
    if not np.isfinite(points).all():
        bad = int((~np.isfinite(points)).any(axis=1).sum())
        raise DataFileError(path, f"is not a Velodyne scan: {bad} of {len(points)} points hold NaN or inf")
    return points


def write_velodyne(path: str | os.PathLike, points: np.ndarray) -> None:
    """Write ``(N, 4)`` points as float32 ``x, y, z, reflectance`` rows (KITTI ``.bin``).

    Args:
        path: the file.
        points: ``(N, 4)``.

    Raises:
        ValueError: if ``points`` is not ``(N, 4)``.

    Example:
        >>> import tempfile, pathlib, os
        >>> with tempfile.TemporaryDirectory() as d:
        ...     write_velodyne(pathlib.Path(d) / "0.bin", np.zeros((3, 4)))
        ...     os.path.getsize(pathlib.Path(d) / "0.bin")
        48
    """
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] != 4:
        raise ValueError(f"points must have shape (N, 4), got {points.shape}")
    np.ascontiguousarray(points, dtype=np.float32).tofile(os.fspath(path))


def project_velodyne(
    points: np.ndarray | torch.Tensor,
    velo_to_image: np.ndarray | KittiCalibration,
    height: int | None = None,
    width: int | None = None,
    *,
    legacy: bool = False,
) -> np.ndarray:
    """Sparse depth map from Velodyne points (see the module notes for the rules).

    Conventions:
        Velodyne frame x forward, y left, z up; depth is the third homogeneous coordinate
        of the projection; pixel centers at integer coordinates (default).

    Args:
        points: ``(N, 3)`` or ``(N, 4)`` Velodyne-frame points (a 4th column is ignored).
        velo_to_image: ``(3, 4)`` from :func:`velodyne_to_image`, or the calibration itself.
        height: image height; default the calibration's ``S_rect`` height.
        width: image width; default the calibration's ``S_rect`` width.
        legacy: reproduce the public Eigen-split export scripts (drop Velodyne ``x < 0``,
            pixel ``round(u) - 1``, zero negative depths) instead of the default rules.

    Returns:
        ``(H, W)`` float64 depth, 0 where no point landed.

    Raises:
        ValueError: on mis-shaped inputs, or a matrix without ``height`` and ``width``.

    Example:
        >>> P = np.array([[10.0, 0, 2, 0], [0, 10, 1, 0], [0, 0, 1, 0]])  # camera = Velodyne frame
        >>> pts = np.array([[0.0, 0.0, 2.0], [0.1, 0.0, 1.0], [0.0, 0.0, 4.0], [0.0, 0.0, -1.0]])
        >>> project_velodyne(pts, P, 3, 4)
        array([[0., 0., 0., 0.],
               [0., 0., 2., 1.],
               [0., 0., 0., 0.]])
    """
    if isinstance(points, torch.Tensor):
        points = points.detach().cpu().numpy()
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (3, 4):
        raise ValueError(f"points must have shape (N, 3) or (N, 4), got {pts.shape}")
    if isinstance(velo_to_image, KittiCalibration):
        height = velo_to_image.image_size[0] if height is None else height
        width = velo_to_image.image_size[1] if width is None else width
        velo_to_image = velodyne_to_image(velo_to_image)
    if height is None or width is None:
        raise ValueError("height and width must be given with a projection matrix")
    P = np.asarray(velo_to_image, dtype=np.float64)
    if P.shape != (3, 4):
        raise ValueError(f"velo_to_image must have shape (3, 4), got {P.shape}")
    pts = pts[:, :3]
    if legacy:
        pts = pts[pts[:, 0] >= 0]
    proj = pts @ P[:, :3].T + P[:, 3]
    z = proj[:, 2]
    if not legacy:
        keep = z > 0
        proj, z = proj[keep], z[keep]
    with np.errstate(divide="ignore", invalid="ignore"):
        u, v = proj[:, 0] / z, proj[:, 1] / z
    if legacy:
        ui, vi = np.round(u) - 1, np.round(v) - 1
    else:
        ui, vi = np.floor(u + 0.5), np.floor(v + 0.5)
    inside = np.isfinite(ui) & np.isfinite(vi) & (ui >= 0) & (vi >= 0) & (ui < width) & (vi < height)
    ui, vi, z = ui[inside].astype(np.int64), vi[inside].astype(np.int64), z[inside]
    depth = np.full((height, width), np.inf)
    np.minimum.at(depth, (vi, ui), z)
    depth[~np.isfinite(depth)] = 0.0
    if legacy:
        depth[depth < 0] = 0.0
    return depth
