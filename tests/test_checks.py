"""The value-check switch: with it off, no core op reads a tensor value on the host."""

import pytest
import torch
import torch.nn.functional as F
from helpers import counting_host_reads, intrinsics, textured_plane_view

import depthnormal as dn
from depthnormal.losses import DepthNormalLoss, ObjectiveConfig

H, W = 24, 32
K = intrinsics(30.0, 30.0, 15.5, 11.5, torch.float32)


def training_inputs():
    K64 = K.double()
    poses = dn.pose_vec_to_matrix(torch.tensor([[0.2, 0.0, 0.05, 0.0, 0.01, 0.0]] * 2).double(), "euler")
    target, depth = textured_plane_view(torch.eye(4).double(), K64, H, W)
    sources = torch.stack([textured_plane_view(p, K64, H, W)[0] for p in poses], dim=1)
    target = target.expand(1, 3, H, W).float()
    sources = sources.expand(1, 2, 3, H, W).float()
    depth = depth.float().requires_grad_()
    depths = [depth, F.avg_pool2d(depth, 2)]
    logits = [torch.zeros(1, 2, *d.shape[-2:], requires_grad=True) for d in depths]
    return target, sources, depths, poses[None].float(), logits


def objective_step():
    target, sources, depths, poses, logits = training_inputs()
    config = ObjectiveConfig(ssim_weight=0.85)
    total, _ = DepthNormalLoss(config)(target, sources, depths, poses, K, logits)
    total.backward()
    return total


def every_core_op():
    depth = torch.rand(2, 1, H, W) + 1.0
    image = torch.rand(2, 3, H, W)
    normals = dn.depth_to_normal(depth, K, image)
    dn.normal_to_depth(depth, normals, K, image)
    dn.plane_fit_normal(depth, K, image)
    pose = dn.pose_vec_to_matrix(torch.rand(2, 6) * 0.1, "axis_angle")
    dn.inverse_warp(image, depth, pose, K)
    dn.invert_pose(pose)
    dn.check_rigid(pose)
    dn.project(dn.back_project(depth, K), K)
    dn.scale_intrinsics(K, 2)
    dn.losses.photometric_loss(image, image.flip(-1))
    dn.losses.smoothness_loss(depth, image, order=2)
    dn.losses.gradient_matching_loss(image, image.flip(-1))
    dn.losses.explainability_loss(torch.rand(2, 1, H, W))
    dn.losses.smoothness_loss(depth, image, order=2, mixed=True)
    measured = depth > 1.2
    holey = torch.where(measured, depth, torch.zeros(()))
    normals, defined = dn.depth_to_normal(holey, K, image, valid=measured)
    dn.normal_to_depth(holey, normals, K, image, valid=defined)
    dn.plane_fit_normal(holey, K, image, valid=measured)
    dn.inverse_warp(image, holey, pose, K, valid=measured)


@pytest.mark.parametrize("work", [objective_step, every_core_op], ids=["objective", "ops"])
def test_with_checks_off_nothing_is_read_on_the_host(work):
    with dn.disable_checks(), counting_host_reads() as reads:
        work()
    assert reads == []


@pytest.mark.parametrize("work", [objective_step, every_core_op], ids=["objective", "ops"])
def test_with_checks_on_values_are_read(work):
    # The spy sees the reads that the checks make, so the test above can fail.
    with counting_host_reads() as reads:
        work()
    assert len(reads) > 0


def test_checks_off_skip_value_checks_only():
    depth = torch.ones(1, 1, 8, 8)
    depth[0, 0, 3, 3] = float("nan")
    with pytest.raises(ValueError, match="depth"):
        dn.depth_to_normal(depth, K)
    with dn.disable_checks():
        dn.depth_to_normal(depth, K)  # the caller answers for the values
        with pytest.raises(ValueError, match="depth"):
            dn.depth_to_normal(torch.ones(1, 2, 8, 8), K)  # shapes are still checked


def test_the_switch_is_global_and_the_context_restores_it():
    assert dn.checks_enabled()
    try:
        dn.set_checks(False)
        assert not dn.checks_enabled()
        with dn.disable_checks():
            assert not dn.checks_enabled()
        assert not dn.checks_enabled()
    finally:
        dn.set_checks(True)
    with pytest.raises(RuntimeError), dn.disable_checks():
        raise RuntimeError
    assert dn.checks_enabled()
    with pytest.raises(TypeError, match="enabled"):
        dn.set_checks(0)
