"""depthnormal: differentiable depth-normal geometry (Yang et al., AAAI 2018).

The layers live in :mod:`depthnormal.geometry` and are re-exported here.
"""

from depthnormal.geometry import (
    DEFAULT_ALPHA,
    DepthToNormal,
    InverseWarp,
    NormalToDepth,
    PlaneFitNormal,
    back_project,
    depth_to_normal,
    inverse_warp,
    invert_pose,
    normal_to_depth,
    pixel_rays,
    plane_fit_normal,
    pose_matrix_to_vec,
    pose_vec_to_matrix,
    project,
    scale_intrinsics,
)

__version__ = "0.1.0.dev0"

__all__ = [
    "DEFAULT_ALPHA",
    "DepthToNormal",
    "InverseWarp",
    "NormalToDepth",
    "PlaneFitNormal",
    "__version__",
    "back_project",
    "depth_to_normal",
    "inverse_warp",
    "invert_pose",
    "normal_to_depth",
    "pixel_rays",
    "plane_fit_normal",
    "pose_matrix_to_vec",
    "pose_vec_to_matrix",
    "project",
    "scale_intrinsics",
]
