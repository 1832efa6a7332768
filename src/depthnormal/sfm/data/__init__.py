"""KITTI data for the pipeline: the SfMLearner-format preparer and loaders, the Eigen test split.

The synthetic scenes live in :mod:`depthnormal.synthetic`; the KITTI file formats
(calibration, Velodyne) in :mod:`depthnormal.formats.kitti`.
"""

from depthnormal.sfm.data.kitti import (
    EIGEN_TEST_SCENES,
    KittiEigenTest,
    KittiPrepared,
    KittiPreparedEvaluation,
    PrepareSummary,
    prepare_kitti,
    projection_for_size,
)

__all__ = [
    "EIGEN_TEST_SCENES",
    "KittiEigenTest",
    "KittiPrepared",
    "KittiPreparedEvaluation",
    "PrepareSummary",
    "prepare_kitti",
    "projection_for_size",
]
