"""Data for the pipeline: synthetic scenes with exact ground truth, datasets, KITTI formats.

* :mod:`~depthnormal.sfm.data.synthetic` -- render monocular video with exact depth,
  normals, poses and intrinsics (:func:`render_sequence`);
* :mod:`~depthnormal.sfm.data.scenes` -- the ``street`` and ``room`` families;
* :mod:`~depthnormal.sfm.data.primitives`, :mod:`~depthnormal.sfm.data.textures` -- ray
  casting of analytic primitives, procedural textures and shading;
* :mod:`~depthnormal.sfm.data.datasets` -- torch datasets of training snippets and
  held-out evaluation frames;
* :mod:`~depthnormal.sfm.data.writers`, :mod:`~depthnormal.sfm.data.kitti_calib` -- KITTI
  style fixture trees, calibration files and Velodyne projection.
"""

from depthnormal.sfm.data.datasets import (
    EVAL_SEED_OFFSET,
    SyntheticEvaluation,
    SyntheticSnippets,
    eval_seeds,
    train_seeds,
)
from depthnormal.sfm.data.kitti_calib import (
    KittiCalibration,
    project_velodyne,
    read_calib_file,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
)
from depthnormal.sfm.data.scenes import FAMILIES, Scene, make_scene
from depthnormal.sfm.data.synthetic import (
    SyntheticSequence,
    default_intrinsics,
    planar_interior,
    relative_pose,
    render_frame,
    render_sequence,
)
from depthnormal.sfm.data.writers import KittiDrive, write_kitti_raw, write_sfmlearner

__all__ = [
    "EVAL_SEED_OFFSET",
    "FAMILIES",
    "KittiCalibration",
    "KittiDrive",
    "Scene",
    "SyntheticEvaluation",
    "SyntheticSequence",
    "SyntheticSnippets",
    "default_intrinsics",
    "eval_seeds",
    "make_scene",
    "planar_interior",
    "project_velodyne",
    "read_calib_file",
    "read_kitti_calibration",
    "read_velodyne",
    "relative_pose",
    "render_frame",
    "render_sequence",
    "train_seeds",
    "velodyne_to_image",
    "write_kitti_raw",
    "write_sfmlearner",
]
