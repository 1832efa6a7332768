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
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch.utils.data import Dataset

from depthnormal.formats.kitti import (
    project_velodyne,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
)
from depthnormal.sfm.data._io import evaluation_item, read_image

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


def _parse_eigen_line(line: str) -> tuple[str, str, str]:
    """``(date, drive_sync, frame)`` from either file-list format."""
    parts = line.split()
    if len(parts) >= 2 and "/" in parts[0] and not parts[0].endswith(".png"):
        date, drive = parts[0].split("/")[:2]
        return date, drive, parts[1]
    path = Path(parts[0])
    # <date>/<drive>/image_02/data/<frame>.png
    return path.parts[0], path.parts[1], path.stem


class KittiEigenTest(Dataset):
    """The Eigen test split with Velodyne ground-truth depth and normals (see the module notes).

    Args:
        raw_dir: root of the KITTI raw data.
        file_list: path of the list of test images, or the lines themselves.
        camera: color camera of the images (2).

    Item: ``image`` ``(3, H, W)`` at the original resolution, ``depth`` ``(1, H, W)``
    (0 where no laser point landed), ``valid`` ``(1, H, W)``, ``normals``
    ``(3, H, W)``, ``intrinsics`` ``(3, 3)`` of that resolution. Evaluate with
    ``crop="eigen"``, ``max_depth=80`` and the network's input size.

    Raises:
        FileNotFoundError: if ``file_list`` is a path that does not exist.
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
        if isinstance(file_list, (str, os.PathLike)) and Path(file_list).is_file():
            lines = Path(file_list).read_text().splitlines()
        elif isinstance(file_list, (str, os.PathLike)):
            raise FileNotFoundError(f"file list not found: {file_list}")
        else:
            lines = list(file_list)
        self.entries = [_parse_eigen_line(line) for line in lines if line.strip()]
        if not self.entries:
            raise ValueError("the Eigen file list is empty")
        self.camera = camera

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, index: int) -> dict[str, Any]:
        date, drive, frame = self.entries[index]
        drive_dir = self.raw / date / drive
        image = read_image(drive_dir / f"image_{self.camera:02d}" / "data" / f"{frame}.png")
        h, w = image.shape[-2:]
        calib = read_kitti_calibration(self.raw / date, camera=self.camera)
        scan = read_velodyne(drive_dir / "velodyne_points" / "data" / f"{frame}.bin")
        depth = torch.from_numpy(project_velodyne(scan, velodyne_to_image(calib), h, w)).float()[None]
        K = torch.from_numpy(calib.intrinsics).float()
        return evaluation_item(image, depth, K)
