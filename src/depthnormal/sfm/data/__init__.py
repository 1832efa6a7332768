"""Data of the pipeline: KITTI in SfMLearner's prepared format, the Eigen test split, a run's data sets.

* :func:`prepare_kitti` -- KITTI raw drives to the prepared format;
* :class:`KittiPrepared` / :class:`KittiPreparedEvaluation` -- its training snippets
  and validation ground truth;
* :class:`KittiEigenTest` -- the Eigen test split with Velodyne depth and normals;
* :class:`FrameFolder` / :class:`FrameFolderEvaluation` -- your own video as a folder
  of frames: training snippets, and evaluation against your depth maps;
* :func:`build_datasets` -- the training and validation sets of a
  :class:`~depthnormal.sfm.TrainConfig`;
* :func:`with_synthetic_prior` -- a video's snippets with synthetic street snippets,
  rooms walked through (:func:`walked_rooms`) or both mixed in;
* :func:`size_batches` -- batches of one image size for evaluating sets of mixed sizes;
* :class:`DataFileError` -- what a malformed data file raises: a :class:`ValueError`
  whose one-line message names the file (and line) and what is wrong.

The synthetic scenes live in :mod:`depthnormal.synthetic`; the KITTI file formats
(calibration, Velodyne) in :mod:`depthnormal.formats.kitti`.
"""

from depthnormal.formats import DataFileError
from depthnormal.sfm.data._io import size_batches
from depthnormal.sfm.data.build import build_datasets
from depthnormal.sfm.data.eigen import EIGEN_TEST_SCENES, KittiEigenTest
from depthnormal.sfm.data.frames import FrameFolder
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.data.prepare import PrepareSummary, prepare_kitti, projection_for_size
from depthnormal.sfm.data.prepared import KittiPrepared, KittiPreparedEvaluation
from depthnormal.sfm.data.prior import walked_rooms, with_synthetic_prior

__all__ = [
    "EIGEN_TEST_SCENES",
    "DataFileError",
    "FrameFolder",
    "FrameFolderEvaluation",
    "KittiEigenTest",
    "KittiPrepared",
    "KittiPreparedEvaluation",
    "PrepareSummary",
    "build_datasets",
    "prepare_kitti",
    "projection_for_size",
    "size_batches",
    "walked_rooms",
    "with_synthetic_prior",
]
