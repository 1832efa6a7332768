r"""Camera trajectories: constants, drifts and sinusoids of the frame index.

Conventions:
    A :class:`Trajectory` gives, per frame, the camera center :math:`C` and the
    camera-to-world rotation :math:`R_{wc} = R_y(\psi) R_x(\theta) R_z(\rho)` (yaw
    :math:`\psi > 0` turns right in the scenes' y-down world, pitch :math:`\theta > 0`
    looks up, roll about the optical axis); :meth:`Trajectory.world_to_camera` returns
    :math:`T_{cw} = [R_{wc}^T \mid -R_{wc}^T C]`. Every parameter is a constant plus a
    sum of sinusoids of the frame index, so the pose of frame ``i`` does not depend on
    how many frames are rendered. The elementary rotations come from
    :func:`depthnormal.geometry.euler_to_rotation_matrix`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

from depthnormal.geometry import euler_to_rotation_matrix


def _about_axis(angle: Tensor, axis: int) -> Tensor:
    """The rotation ``(..., 3, 3)`` by ``angle`` about the x, y or z axis (``axis`` 0, 1, 2)."""
    angles = torch.zeros(*angle.shape, 3, dtype=angle.dtype, device=angle.device)
    angles[..., axis] = angle
    return euler_to_rotation_matrix(angles)


@dataclass(frozen=True)
class Wave:
    """A sinusoid ``amplitude * sin(2 pi frequency i + phase)`` of the frame index ``i``.

    Attributes:
        amplitude: per component (x, y, z or yaw, pitch, roll).
        frequency: cycles per frame.
        phase: radians.

    Example:
        >>> from depthnormal.synthetic import Trajectory, Wave
        >>> sway = Wave((0.1, 0.0, 0.0), frequency=0.25, phase=0.0)  # x: 0, 0.1, 0, -0.1, ...
        >>> traj = Trajectory((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (sway,), (0.0, 0.0, 0.0), ())
        >>> [round(x, 6) + 0.0 for x in traj.centers_and_angles(4)[0][:, 0].tolist()]
        [0.0, 0.1, 0.0, -0.1]
    """

    amplitude: tuple[float, float, float]
    frequency: float
    phase: float


@dataclass(frozen=True)
class Trajectory:
    """Camera center and orientation as constants, drifts and sinusoids of the frame index.

    Attributes:
        position: center at frame 0 before the waves, world frame (metres).
        velocity: constant drift per frame.
        position_waves: sinusoids added to the center.
        angles: ``(yaw, pitch, roll)`` in radians before the waves.
        angle_waves: sinusoids added to the angles.

    Example:
        >>> from depthnormal.synthetic import Trajectory
        >>> look_right = Trajectory((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (), (math.pi / 2, 0.0, 0.0), ())
        >>> T = look_right.world_to_camera(1)[0]
        >>> (T[:3, :3] @ torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64)).round().tolist()  # +x is ahead
        [0.0, 0.0, 1.0]
    """

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    position_waves: tuple[Wave, ...]
    angles: tuple[float, float, float]
    angle_waves: tuple[Wave, ...]

    def centers_and_angles(self, frames: int) -> tuple[Tensor, Tensor]:
        """Camera centers and ``(yaw, pitch, roll)`` of frames ``0 .. frames - 1``.

        Args:
            frames: number of frames.

        Returns:
            ``(centers (T, 3), angles (T, 3))`` float64.

        Example:
            >>> traj = Trajectory((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (), (0.0, 0.0, 0.0), ())
            >>> traj.centers_and_angles(3)[0][:, 2].tolist()
            [0.0, 1.0, 2.0]
        """
        i = torch.arange(frames, dtype=torch.float64)[:, None]

        def evaluate(base: Sequence[float], drift: Sequence[float], waves: Sequence[Wave]) -> Tensor:
            out = torch.tensor(base, dtype=torch.float64) + i * torch.tensor(drift, dtype=torch.float64)
            for w in waves:
                out = out + torch.tensor(w.amplitude, dtype=torch.float64) * torch.sin(
                    2 * math.pi * w.frequency * i + w.phase
                )
            return out

        return (
            evaluate(self.position, self.velocity, self.position_waves),
            evaluate(self.angles, (0.0, 0.0, 0.0), self.angle_waves),
        )

    def world_to_camera(self, frames: int) -> Tensor:
        """World-to-camera transforms ``(T, 4, 4)`` float64 of frames ``0 .. frames - 1``.

        Args:
            frames: number of frames.

        Returns:
            ``T_cw`` with ``X_camera = R X_world + t``.

        Example:
            >>> traj = Trajectory((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (), (0.0, 0.0, 0.0), ())
            >>> traj.world_to_camera(2)[1, :3, 3].tolist()
            [0.0, 0.0, -1.0]
        """
        centers, angles = self.centers_and_angles(frames)
        yaw, pitch, roll = angles.unbind(-1)
        R_wc = _about_axis(yaw, 1) @ _about_axis(pitch, 0) @ _about_axis(roll, 2)
        out = torch.eye(4, dtype=torch.float64).repeat(frames, 1, 1)
        R = R_wc.transpose(-1, -2)
        out[:, :3, :3] = R
        out[:, :3, 3] = -(R @ centers[..., None])[..., 0]
        return out
