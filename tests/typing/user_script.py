"""A user's script: what a typed caller writes with the public API (checked by mypy --strict)."""

import torch
from torch import Tensor

import depthnormal as dn
from depthnormal.losses import DepthNormalLoss, ObjectiveConfig, smoothness_loss
from depthnormal.metrics import depth_metrics

K: Tensor = torch.tensor([[240.0, 0.0, 207.5], [0.0, 240.0, 63.5], [0.0, 0.0, 1.0]])
depth: Tensor = 1 + 9 * torch.rand(2, 1, 32, 48)
image: Tensor = torch.rand(2, 3, 32, 48)

normals: Tensor = dn.depth_to_normal(depth, K, image)
refined: Tensor = dn.normal_to_depth(depth, normals, K, image)
change: Tensor = refined - depth  # a Tensor, not a union
refined_too, weights = dn.normal_to_depth(depth, normals, K, image, return_weights=True)
ratio: Tensor = weights.sum(dim=1) / refined_too

pose: Tensor = dn.pose_vec_to_matrix(torch.zeros(2, 6), "euler")
result: dn.WarpResult = dn.inverse_warp(image, depth, pose, K)
masked: Tensor = result.warped * result.valid
warped, valid = dn.inverse_warp(image, depth, torch.eye(4), K)

smooth: Tensor = smoothness_loss(normals, image, order=1)
total, terms = DepthNormalLoss(ObjectiveConfig())(
    image, torch.stack([image, image], dim=1), [depth], pose[:, None].expand(2, 2, 4, 4), K
)
named: dict[str, Tensor] = terms
scores: dict[str, Tensor] = depth_metrics(refined.detach(), depth)

with dn.disable_checks():
    fast: Tensor = dn.depth_to_normal(depth, K)

# Depth with holes: a named tuple per result, the masks typed as Tensors.
sensor: Tensor = torch.where(torch.rand(2, 1, 32, 48) > 0.1, depth, torch.zeros(()))
measured: Tensor = sensor > 0
holey: dn.MaskedNormals = dn.depth_to_normal(sensor, K, image, valid=measured)
holey_refined: dn.MaskedDepth = dn.normal_to_depth(sensor, holey.normals, K, valid=holey.valid)
gap: Tensor = holey_refined.depth - sensor
(filled_too, filled_valid), holey_weights = dn.normal_to_depth(
    sensor, holey.normals, K, valid=holey.valid, return_weights=True
)
fitted, fitted_valid = dn.plane_fit_normal(sensor, K, valid=measured)
module_normals: dn.MaskedNormals = dn.DepthToNormal()(sensor, K, valid=measured)
plain_normals: Tensor = dn.DepthToNormal()(depth, K)
holey_warp: dn.WarpResult = dn.inverse_warp(image, sensor, pose, K, valid=measured)
