"""Dataset file formats shared by the synthetic exporters and the training pipeline.

* :mod:`depthnormal.formats.kitti` -- KITTI calibration files, Velodyne scans and their
  projection into a camera (NumPy only).
"""

from depthnormal.formats.kitti import (
    KittiCalibration,
    project_velodyne,
    read_calib_file,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
    write_calib_file,
    write_velodyne,
)

__all__ = [
    "KittiCalibration",
    "project_velodyne",
    "read_calib_file",
    "read_kitti_calibration",
    "read_velodyne",
    "velodyne_to_image",
    "write_calib_file",
    "write_velodyne",
]
