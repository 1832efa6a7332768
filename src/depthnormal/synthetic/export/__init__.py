r"""Write rendered synthetic video in KITTI's and SfMLearner's file formats, or as a frames folder.

A :class:`~depthnormal.synthetic.SyntheticSequence` carries exact depth, poses and
intrinsics; written in the formats that monocular-depth codebases read, it trains and
tests any of them (SfMLearner, Monodepth2 and their descendants) on scenes whose ground
truth is known, and gives small fixture trees for testing KITTI loaders. Writing needs
Pillow (``pip install 'depthnormal[sfm]'``).

**SfMLearner prepared format** (:func:`write_sfmlearner`), as produced by SfMLearner's
``prepare_train_data.py``::

    <root>/<family>_<seed>/000001.jpg        snippet of frames 0, 1, 2 side by side (3W x H)
    <root>/<family>_<seed>/000001_cam.txt    fx,0,cx,0,fy,cy,0,0,1 (K row-major, comma-separated)
    <root>/train.txt, <root>/val.txt         lines "<folder> <frame id>"

A snippet of ``L`` frames (odd) is named after its middle (target) frame and holds the
frames ``t - L//2 .. t + L//2`` from left to right. Whole sequences go either to
``train.txt`` or ``val.txt`` (the last ones are validation), so the lists are disjoint.

**A frames folder** (:func:`write_frames`), what a phone video becomes once its frames
are extracted, read by ``depthnormal train --data frames``::

    <root>/frames/000000.png ..., <root>/frames/calibration.txt   (fx fy cx cy)
    <root>/depth/000000.npy ...      ground-truth depth in metres (optional)
    <root>/depth_png/000000.png ...  the same as 16-bit PNG, depth = value / depth_scale (optional)

**KITTI raw** (:func:`write_kitti_raw`), one date folder with one drive per sequence::

    <root>/<date>/calib_cam_to_cam.txt, calib_velo_to_cam.txt, calib_imu_to_velo.txt
    <root>/<date>/<date>_drive_<NNNN>_sync/image_02/data/<%010d>.png, image_02/timestamps.txt
    <root>/<date>/<date>_drive_<NNNN>_sync/velodyne_points/data/<%010d>.bin, timestamps.txt
    <root>/<date>/<date>_drive_<NNNN>_sync/oxts/data/<%010d>.txt, timestamps.txt, dataformat.txt

The rendered camera is KITTI's camera 2; the calibration, Velodyne scans and OXTS files
are described in :mod:`depthnormal.synthetic.export.kitti_raw`. Projecting a written scan
with :func:`depthnormal.formats.kitti.project_velodyne` and the written calibration
reproduces the rendered depth at the sampled pixels (to float32 precision) and nothing
elsewhere.

Example:
    >>> import tempfile
    >>> from depthnormal.synthetic import render_sequence
    >>> from depthnormal.synthetic.export import write_kitti_raw, write_sfmlearner
    >>> seq = render_sequence("street", 0, 3, height=16, width=52)
    >>> with tempfile.TemporaryDirectory() as root:
    ...     lists = write_sfmlearner(root, [seq])
    ...     drive = write_kitti_raw(root, [seq])[0]
    >>> lists["train"], drive.frames
    (['street_0000000 000001'], (0, 1, 2))
"""

from depthnormal.synthetic.export.frames import FramesExport, write_frames
from depthnormal.synthetic.export.kitti_raw import KittiDrive, write_kitti_raw
from depthnormal.synthetic.export.oxts import OXTS_FIELDS
from depthnormal.synthetic.export.sfmlearner import sfmlearner_folder, write_sfmlearner

__all__ = [
    "OXTS_FIELDS",
    "FramesExport",
    "KittiDrive",
    "sfmlearner_folder",
    "write_frames",
    "write_kitti_raw",
    "write_sfmlearner",
]
