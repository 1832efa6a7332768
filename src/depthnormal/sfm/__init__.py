"""The paper's pipeline as an importable package.

:mod:`depthnormal.sfm.data` holds the data (synthetic scenes with exact ground truth,
datasets, KITTI formats) and :mod:`depthnormal.sfm.cli` the ``depthnormal`` command.
This package may use the ``sfm`` extra (``pip install depthnormal[sfm]``: Pillow, tqdm);
the core (:mod:`depthnormal.geometry`) never imports it.
"""
