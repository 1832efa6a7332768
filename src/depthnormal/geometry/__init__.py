"""Differentiable geometry: camera model, depth-to-normal and normal-to-depth layers."""

from depthnormal.geometry.camera import (
    back_project,
    intrinsics_parameters,
    pixel_rays,
    project,
    scale_intrinsics,
)
from depthnormal.geometry.normal_to_depth import NEIGHBOUR_OFFSETS, NormalToDepth, normal_to_depth
from depthnormal.geometry.normals import DEFAULT_ALPHA, DepthToNormal, depth_to_normal
from depthnormal.geometry.plane_fit import PlaneFitNormal, plane_fit_normal

__all__ = [
    "DEFAULT_ALPHA",
    "NEIGHBOUR_OFFSETS",
    "DepthToNormal",
    "NormalToDepth",
    "PlaneFitNormal",
    "back_project",
    "depth_to_normal",
    "intrinsics_parameters",
    "normal_to_depth",
    "pixel_rays",
    "plane_fit_normal",
    "project",
    "scale_intrinsics",
]
