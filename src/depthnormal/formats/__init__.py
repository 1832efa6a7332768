"""Dataset file formats shared by the synthetic exporters and the training pipeline.

* :mod:`depthnormal.formats.kitti` -- KITTI calibration files, Velodyne scans and their
  projection into a camera (NumPy only).
"""
