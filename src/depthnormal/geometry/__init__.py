"""Differentiable geometry: camera model, depth-to-normal and normal-to-depth layers."""

from depthnormal.geometry.camera import (
    back_project,
    intrinsics_parameters,
    pixel_rays,
    project,
    scale_intrinsics,
)
from depthnormal.geometry.depth_to_normal import DEFAULT_ALPHA, DepthToNormal, depth_to_normal
from depthnormal.geometry.masked import MaskedDepth, MaskedNormals
from depthnormal.geometry.normal_to_depth import NEIGHBOR_OFFSETS, NormalToDepth, normal_to_depth
from depthnormal.geometry.plane_fit import PlaneFitNormal, plane_fit_normal
from depthnormal.geometry.pose import (
    check_rigid,
    euler_to_rotation_matrix,
    invert_pose,
    pose_matrix_to_vec,
    pose_vec_to_matrix,
    rotation_matrix_to_euler,
)
from depthnormal.geometry.warp import InverseWarp, WarpResult, inverse_warp

__all__ = [
    "DEFAULT_ALPHA",
    "NEIGHBOR_OFFSETS",
    "DepthToNormal",
    "InverseWarp",
    "MaskedDepth",
    "MaskedNormals",
    "NormalToDepth",
    "PlaneFitNormal",
    "WarpResult",
    "back_project",
    "check_rigid",
    "depth_to_normal",
    "euler_to_rotation_matrix",
    "intrinsics_parameters",
    "inverse_warp",
    "invert_pose",
    "normal_to_depth",
    "pixel_rays",
    "plane_fit_normal",
    "pose_matrix_to_vec",
    "pose_vec_to_matrix",
    "project",
    "rotation_matrix_to_euler",
    "scale_intrinsics",
]
