import math

import torch

from depthnormal.geometry import euler_to_rotation_matrix, invert_pose
from depthnormal.synthetic import Trajectory, Wave, make_scene

D = torch.float64


def rotation_y_x_z(yaw, pitch, roll):
    """R_y(yaw) R_x(pitch) R_z(roll), each written out independently of the library."""
    cy, sy, cp, sp, cr, sr = (f(a) for a in (yaw, pitch, roll) for f in (math.cos, math.sin))
    ry = torch.tensor([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]], dtype=D)
    rx = torch.tensor([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]], dtype=D)
    rz = torch.tensor([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]], dtype=D)
    return ry @ rx @ rz


def test_world_to_camera_is_the_inverse_of_center_and_yaw_pitch_roll():
    waves = (Wave((0.3, -0.1, 0.2), 0.05, 0.4),)
    traj = Trajectory(
        (1.0, -0.5, 2.0), (0.1, 0.0, 0.9), waves, (0.3, -0.2, 0.1), (Wave((0.1, 0.05, 0.02), 0.1, 1.0),)
    )
    centers, angles = traj.centers_and_angles(6)
    T = traj.world_to_camera(6)
    assert T.dtype == D
    for i in range(6):
        camera_to_world = invert_pose(T[i])
        assert torch.allclose(camera_to_world[:3, 3], centers[i], atol=1e-12)
        assert torch.allclose(camera_to_world[:3, :3], rotation_y_x_z(*angles[i].tolist()), atol=1e-12)
        assert torch.equal(T[i, 3], torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=D))


def test_waves_and_drift_are_functions_of_the_frame_index():
    traj = Trajectory(
        (0.0, 1.0, 0.0), (0.0, 0.0, 2.0), (Wave((0.5, 0.0, 0.0), 0.25, 0.0),), (0.0, 0.0, 0.0), ()
    )
    centers, angles = traj.centers_and_angles(5)
    expected_x = [0.5 * math.sin(2 * math.pi * 0.25 * i) for i in range(5)]
    assert torch.allclose(centers[:, 0], torch.tensor(expected_x, dtype=D), atol=1e-15)
    assert centers[:, 1].tolist() == [1.0] * 5
    assert centers[:, 2].tolist() == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert torch.equal(angles, torch.zeros(5, 3, dtype=D))
    # A pose does not depend on how many frames are asked for.
    assert torch.equal(traj.world_to_camera(3), traj.world_to_camera(5)[:3])


def test_a_yaw_turns_the_camera_right_and_pitch_looks_up():
    right = Trajectory((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (), (0.2, 0.0, 0.0), ()).world_to_camera(1)[0]
    ahead = invert_pose(right)[:3, 2]  # the optical axis in the world
    assert ahead[0].item() > 0  # turned towards +x
    up = Trajectory((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (), (0.0, 0.2, 0.0), ()).world_to_camera(1)[0]
    assert invert_pose(up)[:3, 2][1].item() < 0  # towards -y, up in the y-down world


def test_scene_trajectories_use_the_euler_builder():
    traj = make_scene("room", 3).trajectory
    _, angles = traj.centers_and_angles(4)
    yaw, pitch, roll = angles.unbind(-1)
    zero = torch.zeros_like(yaw)
    R_wc = (
        euler_to_rotation_matrix(torch.stack([zero, yaw, zero], -1))
        @ euler_to_rotation_matrix(torch.stack([pitch, zero, zero], -1))
        @ euler_to_rotation_matrix(torch.stack([zero, zero, roll], -1))
    )
    assert torch.equal(traj.world_to_camera(4)[:, :3, :3], R_wc.transpose(-1, -2))
