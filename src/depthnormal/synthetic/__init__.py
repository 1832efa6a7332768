"""Synthetic monocular video with exact depth, normals, poses and intrinsics.

* :func:`render_sequence` / :func:`render_frame` -- ray-cast a scene along its camera path;
* :func:`make_scene` -- the ``street`` and ``room`` scene families, deterministic by seed;
  a :class:`Scene` of your own is built from shapes (:class:`Plane`, :class:`Box`,
  :class:`Sphere`, :class:`Cylinder`), :class:`Material` textures, a :class:`Lighting`
  and a :class:`Trajectory`;
* :func:`cast_rays` -- the first hit of any rays against a set of :class:`Primitives`;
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
from depthnormal.synthetic.families import make_scene
from depthnormal.synthetic.materials import Lighting, Material
from depthnormal.synthetic.raycast import RayHit, cast_rays
from depthnormal.synthetic.render import RenderedFrame, render_frame
from depthnormal.synthetic.scene import FAMILIES, Scene
from depthnormal.synthetic.sequence import (
    SyntheticSequence,
    default_intrinsics,
    planar_interior,
    relative_pose,
    render_sequence,
)
from depthnormal.synthetic.shapes import Box, Cylinder, Plane, Primitives, Sphere
from depthnormal.synthetic.textures import MaterialTable
from depthnormal.synthetic.trajectory import Trajectory, Wave

__all__ = [
    "EVAL_SEED_OFFSET",
    "FAMILIES",
    "Box",
    "Cylinder",
    "Lighting",
    "Material",
    "MaterialTable",
    "Plane",
    "Primitives",
    "RayHit",
    "RenderedFrame",
    "Scene",
    "Sphere",
    "SyntheticEvaluation",
    "SyntheticSequence",
    "SyntheticSnippets",
    "Trajectory",
    "Wave",
    "cast_rays",
    "default_intrinsics",
    "eval_seeds",
    "make_scene",
    "planar_interior",
    "relative_pose",
    "render_frame",
    "render_sequence",
    "train_seeds",
]
