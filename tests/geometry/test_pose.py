import math

import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st
from kornia.geometry.conversions import axis_angle_to_rotation_matrix

from depthnormal.geometry import (
    check_rigid,
    euler_to_rotation_matrix,
    invert_pose,
    pose_matrix_to_vec,
    pose_vec_to_matrix,
    rotation_matrix_to_euler,
)

angles = st.floats(-1.4, 1.4)
vectors = st.lists(st.floats(-3, 3), min_size=3, max_size=3).flatmap(
    lambda t: st.lists(angles, min_size=3, max_size=3).map(
        lambda r: torch.tensor([*t, *r], dtype=torch.float64)
    )
)


def elementary(axis: int, angle: float) -> torch.Tensor:
    c, s = math.cos(angle), math.sin(angle)
    R = torch.eye(3, dtype=torch.float64)
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    R[i, i], R[j, j] = c, c
    # Right-handed: Ry has +s at (0, 2), Rx and Rz have -s above the diagonal.
    sign = 1.0 if axis == 1 else -1.0
    R[i, j], R[j, i] = sign * s, -sign * s
    return R


@given(vec=vectors)
def test_euler_is_rx_ry_rz(vec):
    rx, ry, rz = vec[3:].tolist()
    expected = elementary(0, rx) @ elementary(1, ry) @ elementary(2, rz)
    assert torch.allclose(euler_to_rotation_matrix(vec[3:]), expected, atol=1e-12)


def test_elementary_rotations_are_right_handed():
    # +90 deg about z takes x to y; about x takes y to z; about y takes z to x.
    e = torch.eye(3, dtype=torch.float64)
    q = math.pi / 2
    assert torch.allclose(
        euler_to_rotation_matrix(torch.tensor([0, 0, q], dtype=torch.float64)) @ e[0], e[1], atol=1e-12
    )
    assert torch.allclose(
        euler_to_rotation_matrix(torch.tensor([q, 0, 0], dtype=torch.float64)) @ e[1], e[2], atol=1e-12
    )
    assert torch.allclose(
        euler_to_rotation_matrix(torch.tensor([0, q, 0], dtype=torch.float64)) @ e[2], e[0], atol=1e-12
    )


@pytest.mark.parametrize("rotation", ["euler", "axis_angle"])
@given(vec=vectors)
def test_vec_matrix_round_trip(rotation, vec):
    T = pose_vec_to_matrix(vec[None], rotation)
    check_rigid(T, atol=1e-9)
    assert torch.allclose(pose_matrix_to_vec(T, rotation), vec[None], atol=1e-9)
    assert torch.allclose(T[0, :3, 3], vec[:3])


@given(vec=vectors)
def test_axis_angle_agrees_with_kornia(vec):
    T = pose_vec_to_matrix(vec[None], "axis_angle")
    assert torch.allclose(T[0, :3, :3], axis_angle_to_rotation_matrix(vec[None, 3:])[0], atol=1e-12)


def test_axis_angle_rotates_about_the_axis_by_the_angle():
    axis = torch.tensor([1.0, 2.0, 2.0], dtype=torch.float64) / 3
    R = pose_vec_to_matrix(torch.cat([torch.zeros(3).double(), 0.7 * axis])[None], "axis_angle")[0, :3, :3]
    assert torch.allclose(R @ axis, axis, atol=1e-12)
    assert math.isclose(math.acos((torch.trace(R).item() - 1) / 2), 0.7, rel_tol=1e-12)


@given(vec=vectors)
def test_invert_pose(vec):
    T = pose_vec_to_matrix(vec[None], "euler")
    assert torch.allclose(invert_pose(T) @ T, torch.eye(4, dtype=torch.float64), atol=1e-12)
    assert torch.allclose(invert_pose(T), torch.linalg.inv(T), atol=1e-12)


def test_euler_inverse_near_zero_and_gradients_finite():
    vec = torch.zeros(2, 6, dtype=torch.float64, requires_grad=True)
    for rotation in ("euler", "axis_angle"):
        T = pose_vec_to_matrix(vec, rotation)
        (T * torch.arange(16.0, dtype=torch.float64).view(4, 4)).sum().backward()
        assert bool(torch.isfinite(vec.grad).all())
        vec.grad = None
    assert torch.allclose(rotation_matrix_to_euler(torch.eye(3)), torch.zeros(3))


def test_pose_gradcheck():
    vec = torch.tensor([[0.1, -0.2, 0.3, 0.2, -0.1, 0.05]], dtype=torch.float64, requires_grad=True)
    for rotation in ("euler", "axis_angle"):
        assert torch.autograd.gradcheck(lambda v, r=rotation: pose_vec_to_matrix(v, r), (vec,))


@pytest.mark.parametrize(
    "bad",
    [
        torch.eye(4)[None] * 2,
        torch.diag(torch.tensor([1.0, 1.0, -1.0, 1.0]))[None],
        torch.cat([torch.eye(4)[:3], torch.tensor([[0.0, 0.0, 1.0, 1.0]])])[None],
        torch.full((1, 4, 4), float("nan")),
    ],
    ids=["scaled", "reflection", "bottom row", "nan"],
)
def test_check_rigid_rejects(bad):
    with pytest.raises(ValueError, match="pose"):
        check_rigid(bad)


def test_bad_parametrization_and_shapes():
    with pytest.raises(ValueError, match="rotation"):
        pose_vec_to_matrix(torch.zeros(1, 6), "quaternion")
    with pytest.raises(ValueError, match="vec"):
        pose_vec_to_matrix(torch.zeros(1, 7), "euler")
    with pytest.raises(TypeError, match="vec"):
        pose_vec_to_matrix(torch.zeros(1, 6, dtype=torch.int64), "euler")
    with pytest.raises(ValueError, match="matrix"):
        invert_pose(torch.zeros(3, 3))
