r"""Rigid camera poses: 6-vectors to 4x4 transforms and back, inversion, checks.

A pose is ``T_target_to_source`` ``(B, 4, 4)``: it maps points of the target
camera frame into the source camera frame, :math:`X_s = R X_t + t`. Networks
predict 6-vectors ``[tx, ty, tz, rx, ry, rz]``; the rotation parametrization is
always named:

* ``"euler"``: :math:`R = R_x(r_x)\, R_y(r_y)\, R_z(r_z)` with right-handed
  elementary rotations, the composition of SfMLearner (Zhou et al., 2017) and
  this paper's code.
* ``"axis_angle"``: :math:`R = \exp([r]_\times)` with :math:`r = (r_x, r_y, r_z)`
  the rotation axis times the angle in radians (Rodrigues; computed by Kornia's
  ``axis_angle_to_rotation_matrix``, which is exact to float64 rounding near 0).

Angles are in radians; translations in the units of depth.
"""

from __future__ import annotations

from typing import Literal

import torch
from kornia.geometry.conversions import axis_angle_to_rotation_matrix, rotation_matrix_to_axis_angle
from torch import Tensor

from depthnormal._checks import check_finite, check_floating, check_tensor, checks_enabled
from depthnormal._dtype import exact_under_autocast

__all__ = [
    "RotationParametrization",
    "check_rigid",
    "euler_to_rotation_matrix",
    "invert_pose",
    "pose_matrix_to_vec",
    "pose_vec_to_matrix",
    "rotation_matrix_to_euler",
]

RotationParametrization = Literal["euler", "axis_angle"]
_PARAMETRISATIONS = ("euler", "axis_angle")


def _check_parametrization(rotation: str) -> None:
    if rotation not in _PARAMETRISATIONS:
        raise ValueError(f"rotation must be one of {list(_PARAMETRISATIONS)}, got {rotation!r}")


@exact_under_autocast
def euler_to_rotation_matrix(angles: Tensor) -> Tensor:
    r"""Rotation matrices :math:`R_x(r_x) R_y(r_y) R_z(r_z)` from ``(..., 3)`` angles.

    Args:
        angles: ``(..., 3)`` angles ``(r_x, r_y, r_z)`` in radians.

    Returns:
        ``(..., 3, 3)`` rotation matrices.

    Example:
        >>> R = euler_to_rotation_matrix(torch.tensor([0.0, 0.0, torch.pi / 2]))
        >>> torch.allclose(R @ torch.tensor([1.0, 0.0, 0.0]), torch.tensor([0.0, 1.0, 0.0]), atol=1e-7)
        True
    """
    angles = check_tensor(angles, "angles")
    check_floating(angles, "angles")
    check_finite(angles, "angles")
    if angles.shape[-1:] != (3,):
        raise ValueError(f"angles must have shape (..., 3), got {tuple(angles.shape)}")
    cx, cy, cz = torch.cos(angles).unbind(-1)
    sx, sy, sz = torch.sin(angles).unbind(-1)
    # Rx @ Ry @ Rz multiplied out.
    rows = [
        cy * cz,
        -cy * sz,
        sy,
        cx * sz + sx * sy * cz,
        cx * cz - sx * sy * sz,
        -sx * cy,
        sx * sz - cx * sy * cz,
        sx * cz + cx * sy * sz,
        cx * cy,
    ]
    return torch.stack(rows, dim=-1).reshape(*angles.shape[:-1], 3, 3)


@exact_under_autocast
def rotation_matrix_to_euler(rotation: Tensor) -> Tensor:
    r"""Angles ``(r_x, r_y, r_z)`` with :math:`R = R_x R_y R_z`.

    The inverse of :func:`euler_to_rotation_matrix` for :math:`|r_y| < \pi / 2`.

    Args:
        rotation: ``(..., 3, 3)`` rotation matrices.

    Returns:
        ``(..., 3)`` angles in radians, ``r_y`` in :math:`[-\pi/2, \pi/2]`.

    Example:
        >>> a = torch.tensor([0.1, -0.2, 0.3], dtype=torch.float64)
        >>> torch.allclose(rotation_matrix_to_euler(euler_to_rotation_matrix(a)), a)
        True
    """
    rotation = check_tensor(rotation, "rotation")
    check_floating(rotation, "rotation")
    check_finite(rotation, "rotation")
    if rotation.shape[-2:] != (3, 3):
        raise ValueError(f"rotation must have shape (..., 3, 3), got {tuple(rotation.shape)}")
    # R[0, 2] = sin ry; R[1, 2] = -sx cy, R[2, 2] = cx cy; R[0, 1] = -cy sz, R[0, 0] = cy cz.
    ry = torch.asin(rotation[..., 0, 2].clamp(-1.0, 1.0))
    rx = torch.atan2(-rotation[..., 1, 2], rotation[..., 2, 2])
    rz = torch.atan2(-rotation[..., 0, 1], rotation[..., 0, 0])
    return torch.stack([rx, ry, rz], dim=-1)


@exact_under_autocast
def pose_vec_to_matrix(vec: Tensor, rotation: RotationParametrization) -> Tensor:
    r"""``(B, 6)`` pose vectors ``[tx, ty, tz, rx, ry, rz]`` to ``(B, 4, 4)`` transforms.

    Args:
        vec: ``(B, 6)`` (or ``(..., 6)``) translation then rotation parameters.
        rotation: ``"euler"`` (:math:`R_x R_y R_z`, SfMLearner) or ``"axis_angle"``.

    Returns:
        ``(..., 4, 4)`` rigid transforms ``[[R, t], [0, 0, 0, 1]]``.

    Example:
        >>> T = pose_vec_to_matrix(torch.tensor([[1.0, 2.0, 3.0, 0.0, 0.0, 0.0]]), rotation="euler")
        >>> T[0]
        tensor([[1., 0., 0., 1.],
                [0., 1., 0., 2.],
                [0., 0., 1., 3.],
                [0., 0., 0., 1.]])
    """
    vec = check_tensor(vec, "vec")
    check_floating(vec, "vec")
    check_finite(vec, "vec")
    _check_parametrization(rotation)
    if vec.shape[-1:] != (6,):
        raise ValueError(f"vec must have shape (..., 6), got {tuple(vec.shape)}")
    t, r = vec[..., :3], vec[..., 3:]
    R = euler_to_rotation_matrix(r) if rotation == "euler" else axis_angle_to_rotation_matrix(r)
    top = torch.cat([R, t[..., None]], dim=-1)
    bottom = torch.zeros_like(top[..., :1, :])
    bottom[..., 0, 3] = 1.0
    return torch.cat([top, bottom], dim=-2)


@exact_under_autocast
def pose_matrix_to_vec(matrix: Tensor, rotation: RotationParametrization) -> Tensor:
    """``(..., 4, 4)`` rigid transforms to ``(..., 6)`` vectors; inverse of :func:`pose_vec_to_matrix`.

    Args:
        matrix: ``(..., 4, 4)`` rigid transforms.
        rotation: ``"euler"`` or ``"axis_angle"``.

    Returns:
        ``(..., 6)`` vectors ``[tx, ty, tz, rx, ry, rz]``.

    Example:
        >>> v = torch.tensor([[0.5, -1.0, 2.0, 0.1, 0.2, -0.3]], dtype=torch.float64)
        >>> torch.allclose(pose_matrix_to_vec(pose_vec_to_matrix(v, "axis_angle"), "axis_angle"), v)
        True
    """
    matrix = check_tensor(matrix, "matrix")
    check_floating(matrix, "matrix")
    check_finite(matrix, "matrix")
    _check_parametrization(rotation)
    if matrix.shape[-2:] != (4, 4):
        raise ValueError(f"matrix must have shape (..., 4, 4), got {tuple(matrix.shape)}")
    R, t = matrix[..., :3, :3], matrix[..., :3, 3]
    r = rotation_matrix_to_euler(R) if rotation == "euler" else rotation_matrix_to_axis_angle(R)
    return torch.cat([t, r], dim=-1)


@exact_under_autocast
def invert_pose(matrix: Tensor) -> Tensor:
    r"""Inverse of rigid transforms: :math:`[R, t]^{-1} = [R^T, -R^T t]`.

    Turns ``T_target_to_source`` into ``T_source_to_target``. Uses the rigid
    structure (no general matrix inverse), so it is exact and cheap.

    Args:
        matrix: ``(..., 4, 4)`` rigid transforms.

    Returns:
        ``(..., 4, 4)`` inverses.

    Example:
        >>> T = pose_vec_to_matrix(torch.tensor([[1.0, 0.0, 0.0, 0.0, 0.3, 0.0]]), "euler")
        >>> torch.allclose(invert_pose(T) @ T, torch.eye(4), atol=1e-6)
        True
    """
    matrix = check_tensor(matrix, "matrix")
    check_floating(matrix, "matrix")
    check_finite(matrix, "matrix")
    if matrix.shape[-2:] != (4, 4):
        raise ValueError(f"matrix must have shape (..., 4, 4), got {tuple(matrix.shape)}")
    R_t = matrix[..., :3, :3].transpose(-1, -2)
    t = -(R_t @ matrix[..., :3, 3:4])
    top = torch.cat([R_t, t], dim=-1)
    return torch.cat([top, matrix[..., 3:4, :]], dim=-2)


@exact_under_autocast
def check_rigid(matrix: object, name: str = "pose", *, atol: float = 1e-4) -> Tensor:
    r"""Raise ``ValueError`` unless ``matrix`` holds rigid transforms ``(..., 4, 4)``.

    Rigid means :math:`R^T R = I` and :math:`\det R = 1` to ``atol`` (at least four
    rounding steps of the matrix's dtype, so float16 and bfloat16 poses pass), a finite
    translation and the last row ``[0, 0, 0, 1]``. The value checks run in eager
    mode only (see the *Conventions* page).

    Args:
        matrix: candidate transforms.
        name: argument name used in the error message.
        atol: tolerance on orthonormality and the determinant.

    Returns:
        ``matrix`` unchanged.

    Example:
        >>> check_rigid(torch.eye(4)[None]).shape
        torch.Size([1, 4, 4])
    """
    matrix = check_tensor(matrix, name)
    check_floating(matrix, name)
    if matrix.dim() < 2 or matrix.shape[-2:] != (4, 4):
        raise ValueError(f"{name} must have shape (B, 4, 4), got {tuple(matrix.shape)}")
    check_finite(matrix, name)
    if checks_enabled():
        m = matrix.double()
        R = m[..., :3, :3]
        eye = torch.eye(3, dtype=m.dtype, device=m.device)
        orth = (R.transpose(-1, -2) @ R - eye).abs().amax().item() if R.numel() else 0.0
        det = (torch.linalg.det(R) - 1).abs().amax().item() if R.numel() else 0.0
        bottom = m[..., 3, :] - torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=m.dtype, device=m.device)
        # A half-precision matrix is rigid only to its own rounding.
        tol = max(atol, 4 * torch.finfo(matrix.dtype).eps)
        if orth > tol or det > tol or bool((bottom.abs() > tol).any()):
            raise ValueError(
                f"{name} must be rigid transforms [[R, t], [0, 0, 0, 1]] with R orthonormal and "
                f"det R = 1 (max |R^T R - I| = {orth:.3g}, max |det R - 1| = {det:.3g})"
            )
    return matrix
