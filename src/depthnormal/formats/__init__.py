"""Dataset file formats shared by the synthetic exporters and the training pipeline.

* :mod:`depthnormal.formats.kitti` -- KITTI calibration files, Velodyne scans, OXTS
  records and their projection into a camera (NumPy only).
* :class:`~depthnormal.formats.DataFileError` -- what every reader raises for a malformed
  file: a :class:`ValueError` whose one-line message names the file (and line).
"""

from depthnormal.formats._files import DataFileError

__all__ = ["DataFileError"]
