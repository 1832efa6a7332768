"""Synthetic monocular video with exact depth, normals, poses and intrinsics.

* :func:`render_sequence` / :func:`render_frame` -- ray-cast a scene along its camera path;
* :func:`make_scene` -- the ``street`` and ``room`` scene families, deterministic by seed;
* :class:`SyntheticSnippets` / :class:`SyntheticEvaluation` -- torch datasets of training
  snippets and held-out evaluation frames;
* :mod:`depthnormal.synthetic.export` -- write a rendered video as a KITTI-raw drive or in
  SfMLearner's prepared format, for training any codebase that reads those.
"""

from depthnormal.synthetic.datasets import (
    EVAL_SEED_OFFSET,
    SyntheticEvaluation,
    SyntheticSnippets,
    eval_seeds,
    train_seeds,
)
from depthnormal.synthetic.render import (
    RenderedFrame,
    SyntheticSequence,
    default_intrinsics,
    planar_interior,
    relative_pose,
    render_frame,
    render_sequence,
)
from depthnormal.synthetic.scenes import FAMILIES, Scene, make_scene

__all__ = [
    "EVAL_SEED_OFFSET",
    "FAMILIES",
    "RenderedFrame",
    "Scene",
    "SyntheticEvaluation",
    "SyntheticSequence",
    "SyntheticSnippets",
    "default_intrinsics",
    "eval_seeds",
    "make_scene",
    "planar_interior",
    "relative_pose",
    "render_frame",
    "render_sequence",
    "train_seeds",
]
