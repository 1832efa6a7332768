"""The Eigen test split of KITTI with Velodyne ground-truth depth and normals.

The 697 images of Eigen et al. (2014) from the 28 drives of
:data:`EIGEN_TEST_SCENES`, given as a file list (SfMLearner's
``test_files_eigen.txt`` format, one ``<date>/<drive>/image_02/data/<frame>.png``
per line, or ``<date>/<drive> <frame>``). Ground-truth depth is the Velodyne scan
projected into the image (:func:`~depthnormal.formats.kitti.project_velodyne`);
ground-truth normals come from the depth-to-normal layer on the inpainted
ground truth, as the paper does (the inpainting is
:func:`~depthnormal.inpaint.inpaint_depth`, an image-guided smooth fill of
inverse depth in the spirit of the NYUv2 toolbox's colorization fill that the
paper used). Both count only where a laser point landed.

**Checks.** Opening the set parses every line of the list, reads the calibration of
every date it names, and checks that every image and scan exists, before any work; a
malformed line, a malformed calibration or a missing file stops there. An item whose
image is not a readable PNG, is not the size the calibration gives (``S_rect``: the
projection would put the laser points at the wrong pixels), or whose scan is not a
Velodyne ``.bin`` or has no point in the image stops when it is read. Each raises
:class:`~depthnormal.formats.DataFileError` (a :class:`ValueError`) or
:class:`FileNotFoundError`, its one-line message naming the file (and line). The
images of one split may differ in size (the five dates of the Eigen split do); batch
them with :func:`~depthnormal.sfm.data.size_batches`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch.utils.data import Dataset

from depthnormal.formats import DataFileError
from depthnormal.formats._files import read_text
from depthnormal.formats.kitti import (
    KittiCalibration,
    project_velodyne,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
)
from depthnormal.sfm.data._io import evaluation_item, image_size, read_image

#: The 28 drives of the Eigen et al. (2014) test split, excluded from training.
EIGEN_TEST_SCENES: frozenset[str] = frozenset(
    [
        f"2011_09_26_drive_{n:04d}"
        for n in (2, 9, 13, 20, 23, 27, 29, 36, 46, 48, 52, 56, 59, 64, 84, 86, 93, 96, 101, 106, 117)
    ]
    + [
        "2011_09_28_drive_0002",
        "2011_09_29_drive_0071",
        "2011_09_30_drive_0016",
        "2011_09_30_drive_0018",
        "2011_09_30_drive_0027",
        "2011_10_03_drive_0027",
        "2011_10_03_drive_0047",
    ]
)


_FORMATS = "a line must be '<date>/<drive>/image_0N/data/<frame>.png' or '<date>/<drive> <frame> [l|r]'"
_SIDES = {"l": 2, "r": 3}
_IMAGE_DIR = re.compile(r"image_0([0-3])")


def _parse_eigen_line(line: str, camera: int) -> tuple[str, str, str]:
    """``(date, drive_sync, frame)`` from either file-list format; ValueError if malformed."""
    parts = line.split()
    if len(parts) == 1:
        path = Path(parts[0])
        folder = _IMAGE_DIR.fullmatch(path.parts[2]) if len(path.parts) == 5 else None
        if folder is None or path.parts[3] != "data" or path.suffix != ".png" or not path.stem.isdigit():
            raise ValueError(f"{_FORMATS}, got {line.strip()[:100]!r}")
        if int(folder.group(1)) != camera:
            raise ValueError(
                f"names camera {folder.group(1)} ({path.parts[2]}), the set reads camera {camera}"
            )
        return path.parts[0], path.parts[1], path.stem
    folder_parts = Path(parts[0]).parts if len(parts) in (2, 3) else ()
    if len(folder_parts) != 2 or not parts[1].isdigit() or (len(parts) == 3 and parts[2] not in _SIDES):
        raise ValueError(f"{_FORMATS}, got {line.strip()[:100]!r}")
    if len(parts) == 3 and _SIDES[parts[2]] != camera:
        raise ValueError(
            f"names side {parts[2]!r} (camera {_SIDES[parts[2]]}), the set reads camera {camera}"
        )
    # KITTI raw names frames with 10 digits; monodepth2's lists may drop the zeros.
    return folder_parts[0], folder_parts[1], f"{int(parts[1]):010d}"


class KittiEigenTest(Dataset):
    """The Eigen test split with Velodyne ground-truth depth and normals (see the module notes).

    Args:
        raw_dir: root of the KITTI raw data.
        file_list: path of the list of test images, or the lines themselves.
        camera: color camera of the images (2).

    Item: ``image`` ``(3, H, W)`` at the original resolution, ``depth`` ``(1, H, W)``
    (0 where no laser point landed), ``valid`` ``(1, H, W)``, ``normals``
    ``(3, H, W)``, ``intrinsics`` ``(3, 3)`` of that resolution. Evaluate with
    ``crop="garg"`` (what published Eigen-split tables use), ``max_depth=80`` and the
    network's input size.

    Raises:
        FileNotFoundError: if ``file_list`` is a path that does not exist, or an image,
            scan or calibration file it names.
        ~depthnormal.formats.DataFileError: if a line of the list or a calibration file is
            malformed (here), or an image or scan (when read); see the module notes.
        ValueError: if the list is empty.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_kitti_raw
        >>> with tempfile.TemporaryDirectory() as d:
        ...     _ = write_kitti_raw(d, [render_sequence("street", 0, 2, height=16, width=48)])
        ...     test_set = KittiEigenTest(d, ["2011_09_26/2011_09_26_drive_0001_sync 0000000001"])
        ...     item = test_set[0]
        >>> len(test_set), tuple(item["depth"].shape), bool(item["valid"].any())
        (1, (1, 16, 48), True)
    """

    def __init__(
        self,
        raw_dir: str | os.PathLike[str],
        file_list: str | os.PathLike[str] | Sequence[str],
        camera: int = 2,
    ) -> None:
        self.raw = Path(raw_dir)
        if camera not in (0, 1, 2, 3):
            raise ValueError(f"camera must be 0, 1, 2 or 3, got {camera!r}")
        self.camera = camera
        if isinstance(file_list, (str, os.PathLike)) and Path(file_list).is_file():
            source = os.fspath(file_list)
            lines = read_text(file_list).splitlines()
        elif isinstance(file_list, (str, os.PathLike)):
            raise FileNotFoundError(f"file list not found: {file_list}")
        else:
            source = "the Eigen file list"
            lines = list(file_list)
        self.entries: list[tuple[str, str, str]] = []
        self._calibrations: dict[str, KittiCalibration] = {}
        for number, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                date, drive, frame = _parse_eigen_line(line, camera)
            except ValueError as err:
                raise DataFileError(source, str(err), line=number) from None
            for path in (self._image_path(date, drive, frame), self._scan_path(date, drive, frame)):
                if not path.is_file():
                    raise FileNotFoundError(f"{source}, line {number}: {path} not found")
            if date not in self._calibrations:
                self._calibrations[date] = read_kitti_calibration(self.raw / date, camera=camera)
            self.entries.append((date, drive, frame))
        if not self.entries:
            raise ValueError("the Eigen file list is empty")

    def _image_path(self, date: str, drive: str, frame: str) -> Path:
        return self.raw / date / drive / f"image_{self.camera:02d}" / "data" / f"{frame}.png"

    def _scan_path(self, date: str, drive: str, frame: str) -> Path:
        return self.raw / date / drive / "velodyne_points" / "data" / f"{frame}.bin"

    def _check_size(self, path: Path, size: tuple[int, int], date: str) -> None:
        h, w = self._calibrations[date].image_size
        if tuple(size) != (h, w):
            raise DataFileError(
                path,
                f"is {size[0]}x{size[1]} pixels (HxW), but S_rect_{self.camera:02d} of "
                f"{self.raw / date / 'calib_cam_to_cam.txt'} is {h}x{w}: the calibration does not "
                "describe this image",
            )

    def __len__(self) -> int:
        return len(self.entries)

    def image_size(self, index: int) -> tuple[int, int]:
        """``(H, W)`` of item ``index``'s image, from the file's header (checked against ``S_rect``)."""
        date, drive, frame = self.entries[index]
        path = self._image_path(date, drive, frame)
        size = image_size(path)
        self._check_size(path, size, date)
        return size

    def __getitem__(self, index: int) -> dict[str, Any]:
        date, drive, frame = self.entries[index]
        calib = self._calibrations[date]
        path = self._image_path(date, drive, frame)
        image = read_image(path)
        h, w = image.shape[-2:]
        self._check_size(path, (h, w), date)
        scan_path = self._scan_path(date, drive, frame)
        scan = read_velodyne(scan_path)
        depth = torch.from_numpy(project_velodyne(scan, velodyne_to_image(calib), h, w)).float()[None]
        if not bool((depth > 0).any()):
            raise DataFileError(scan_path, f"no point of the scan ({len(scan)} points) lands in the image")
        K = torch.from_numpy(calib.intrinsics).float()
        return evaluation_item(image, depth, K)
