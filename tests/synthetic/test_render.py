import math

import pytest
import torch

from depthnormal import pixel_rays
from depthnormal.geometry import euler_to_rotation_matrix
from depthnormal.synthetic import cast_rays, default_intrinsics, make_scene, render_frame


def test_renderer_equals_brute_force_casting_for_any_pose():
    # Screen-rectangle culling must never drop a primitive: compare with all-pairs casting,
    # also for poses the trajectories never take (looking back, up, down, sideways).
    scene = make_scene("street", 1)
    K = default_intrinsics(24, 78, torch.float64)
    g = torch.Generator().manual_seed(0)
    for angles in ([0.0, 0.0, 0.0], [0.0, math.pi, 0.0], [0.6, 2.0, 0.2], [-0.7, -1.2, 0.0], [0.2, 0.5, 1.0]):
        R_wc = euler_to_rotation_matrix(torch.tensor(angles, dtype=torch.float64))
        center = torch.tensor([1.0, 0.0, 30.0], dtype=torch.float64) + torch.rand(
            3, generator=g, dtype=torch.float64
        )
        T = torch.eye(4, dtype=torch.float64)
        T[:3, :3] = R_wc.T
        T[:3, 3] = -R_wc.T @ center
        frame = render_frame(scene, T, K, 24, 78)
        d = pixel_rays(K, 24, 78)[0].reshape(3, -1).T @ R_wc.T
        hit = cast_rays(scene.primitives, center, d)
        # A dropped primitive would leave a farther surface: depths must agree everywhere.
        assert torch.allclose(frame.depth.flatten(), hit.t, rtol=1e-9, atol=0)
        same = frame.labels.flatten() == hit.primitive * 8 + hit.face
        assert same.double().mean().item() > 0.995  # only exact ties may differ


def test_render_frame_checks():
    scene = make_scene("room", 0)
    with pytest.raises(ValueError, match="world_to_camera"):
        render_frame(scene, torch.eye(3), default_intrinsics(8, 8), 8, 8)
