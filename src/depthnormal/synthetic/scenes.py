r"""The scene families: a static layout and a camera trajectory drawn from a seed.

**World frame.** y points down (gravity), and the first camera of a trajectory sits
near the origin looking along +z, so the world is the OpenCV camera frame of a level
camera at the start: x right, y down, z forward. Lights are fixed in this frame.

**Camera poses.** A :class:`Trajectory` gives, per frame, the camera center :math:`C`
and the camera-to-world rotation :math:`R_{wc} = R_y(\psi) R_x(\theta) R_z(\rho)`
(yaw :math:`\psi > 0` turns right, pitch :math:`\theta > 0` looks up, roll about
the optical axis); :meth:`Trajectory.world_to_camera` returns
:math:`T_{cw} = [R_{wc}^T \mid -R_{wc}^T C]`. Every parameter is a constant plus a
sum of sinusoids of the frame index, so the pose of frame ``i`` does not depend on
how many frames are rendered.

**Families.**

* ``street`` -- a KITTI-like drive: ground plane with asphalt noise and a dashed
  center line, kerbs (boxes), facades at varying setbacks with window grids, plain
  plaster or storey bands, tall buildings behind, parked cars (body and cabin boxes,
  some at an angle, wheel cylinders), lamp posts and trees (cylinders, sphere crowns),
  all closed by a far backdrop of five unlit planes (sky and a hilly horizon) so no
  pixel is empty. The camera (1.55-1.75 m above the ground, like KITTI's camera 2)
  drives about 0.8-1.2 m per frame (KITTI at 10 Hz) with small yaw (its lateral motion
  follows the heading, as a car's does), pitch, roll and height bounce.
  The layout is built in 40 m segments, each from its own random stream, and
  covers at least 280 m (about 100 frames); longer sequences extend it.
* ``room`` -- a closed Manhattan room (six planes: painted or papered walls with
  posters, a wooden or tiled floor, a plain ceiling), furniture boxes (cabinets,
  a table on legs, a sofa, a rug, pictures; some turned about the vertical), a ball
  (sphere) and a bin or lamp (cylinders). The camera starts near the back wall
  facing the far wall and moves like a hand-held camera: a few centimetres and about
  half a degree per frame, oscillating so it never leaves the free space.

Every random draw comes from a :class:`torch.Generator` seeded from the scene seed
(and the segment index): no global random state is used or changed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

import torch
from torch import Tensor

from depthnormal.synthetic.primitives import Box, Cylinder, Plane, Primitives, Shape, Sphere, rotation_about_y
from depthnormal.synthetic.textures import Lighting, Material, MaterialTable

__all__ = ["FAMILIES", "Scene", "Trajectory", "Wave", "make_scene"]

#: The scene families.
FAMILIES: tuple[str, ...] = ("street", "room")

T = TypeVar("T")

_SEGMENT = 40.0
_STREET_START = -40.0
_MIN_SEGMENTS = 7


@dataclass(frozen=True)
class Wave:
    """A sinusoid ``amplitude * sin(2 pi frequency i + phase)`` of the frame index ``i``.

    Attributes:
        amplitude: per component (x, y, z or yaw, pitch, roll).
        frequency: cycles per frame.
        phase: radians.

    Example:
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
        R_wc = _rot_y(yaw) @ _rot_x(pitch) @ _rot_z(roll)
        out = torch.eye(4, dtype=torch.float64).repeat(frames, 1, 1)
        R = R_wc.transpose(-1, -2)
        out[:, :3, :3] = R
        out[:, :3, 3] = -(R @ centers[..., None])[..., 0]
        return out


def _rot_x(a: Tensor) -> Tensor:
    c, s, o, z = torch.cos(a), torch.sin(a), torch.ones_like(a), torch.zeros_like(a)
    return torch.stack([o, z, z, z, c, -s, z, s, c], -1).reshape(*a.shape, 3, 3)


def _rot_y(a: Tensor) -> Tensor:
    c, s, o, z = torch.cos(a), torch.sin(a), torch.ones_like(a), torch.zeros_like(a)
    return torch.stack([c, z, s, z, o, z, -s, z, c], -1).reshape(*a.shape, 3, 3)


def _rot_z(a: Tensor) -> Tensor:
    c, s, o, z = torch.cos(a), torch.sin(a), torch.ones_like(a), torch.zeros_like(a)
    return torch.stack([c, -s, z, s, c, z, z, z, o], -1).reshape(*a.shape, 3, 3)


@dataclass(frozen=True)
class Scene:
    """A static scene and its camera trajectory.

    Attributes:
        family: ``"street"`` or ``"room"``.
        seed: the seed it was drawn from.
        primitives: the geometry; primitive ``i`` has material row ``i``.
        materials: the textures.
        lighting: the lights.
        trajectory: the camera path.
        names: a short name per primitive (``"ground"``, ``"facade"``, ``"far wall"`` ...).

    Example:
        >>> scene = make_scene("room", 1)
        >>> len(scene.names) == len(scene.primitives), scene.names[:2]
        (True, ('far wall', 'left wall'))
    """

    family: str
    seed: int
    primitives: Primitives
    materials: MaterialTable
    lighting: Lighting
    trajectory: Trajectory
    names: tuple[str, ...]

    def to(self, dtype: torch.dtype | None = None, device: torch.device | str | None = None) -> Scene:
        """The scene with its tensors converted (geometry is drawn in float64 on the CPU).

        Args:
            dtype: floating dtype.
            device: device.

        Returns:
            The converted scene.

        Example:
            >>> make_scene("room", 0).to(torch.float32).primitives.dtype
            torch.float32
        """
        return Scene(
            self.family,
            self.seed,
            self.primitives.to(dtype, device),
            self.materials.to(dtype, device),
            self.lighting,
            self.trajectory,
            self.names,
        )

    def ids_named(self, name: str) -> list[int]:
        """Primitive ids whose name is ``name``.

        Args:
            name: e.g. ``"ground"``.

        Returns:
            The ids, ascending.

        Example:
            >>> make_scene("street", 0).ids_named("ground")
            [0]
        """
        return [i for i, n in enumerate(self.names) if n == name]


def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
    return x ^ (x >> 31)


def _stream_seed(seed: int, family: str, stream: int) -> int:
    """Seed of an independent random stream for ``(seed, family, stream)``."""
    x = _splitmix64(seed)
    x = _splitmix64(x ^ (FAMILIES.index(family) + 1) * 0x632BE59BD9B4E019)
    return _splitmix64(x ^ stream) >> 1  # torch.Generator.manual_seed takes < 2**63 here


class _Draw:
    """Scalar draws from one seeded generator."""

    def __init__(self, seed: int) -> None:
        self.g = torch.Generator().manual_seed(seed)

    def uniform(self, lo: float, hi: float) -> float:
        return lo + (hi - lo) * float(torch.rand((), generator=self.g, dtype=torch.float64))

    def chance(self, p: float) -> bool:
        return self.uniform(0.0, 1.0) < p

    def integer(self, lo: int, hi: int) -> int:
        """Uniform in ``lo .. hi`` inclusive."""
        return int(torch.randint(lo, hi + 1, (), generator=self.g))

    def pick(self, items: Sequence[T]) -> T:
        return items[self.integer(0, len(items) - 1)]

    def angle(self) -> float:
        return self.uniform(0.0, 2 * math.pi)

    def color(self, base: Sequence[float], jitter: float = 0.05) -> tuple[float, float, float]:
        r, g, b = (min(1.0, max(0.0, c + self.uniform(-jitter, jitter))) for c in base)
        return (r, g, b)

    def seed(self) -> int:
        return self.integer(0, 2**31 - 1)


class _Builder:
    def __init__(self) -> None:
        self.shapes: list[Shape] = []
        self.materials: list[Material] = []
        self.names: list[str] = []

    def add(self, name: str, shape: Shape, material: Material) -> None:
        self.shapes.append(shape)
        self.materials.append(material)
        self.names.append(name)


# ----------------------------------------------------------------------------------------------
# street
# ----------------------------------------------------------------------------------------------

_FACADE_COLORS = (
    (0.78, 0.72, 0.62),
    (0.62, 0.33, 0.25),
    (0.56, 0.57, 0.6),
    (0.86, 0.8, 0.66),
    (0.46, 0.52, 0.62),
    (0.8, 0.62, 0.56),
    (0.7, 0.74, 0.66),
)
_GLASS = ((0.14, 0.17, 0.22), (0.26, 0.31, 0.36), (0.2, 0.22, 0.2))
_CAR_COLORS = (
    (0.72, 0.1, 0.1),
    (0.15, 0.25, 0.62),
    (0.9, 0.9, 0.9),
    (0.1, 0.1, 0.11),
    (0.66, 0.68, 0.71),
    (0.86, 0.7, 0.15),
    (0.2, 0.45, 0.25),
)


def _facade_material(draw: _Draw) -> Material:
    color = draw.color(draw.pick(_FACADE_COLORS))
    style = draw.integer(0, 3)
    seed = draw.seed()
    if style <= 1:  # window grid: color edges on a planar face
        return Material(
            color,
            accent=draw.color(draw.pick(_GLASS), 0.03),
            pattern="grid",
            frequency=(1.0 / draw.uniform(2.2, 4.0), 0.0),
            duty=draw.uniform(0.3, 0.6),
            phase=draw.uniform(0.0, 1.0),
            frequency_2=(0.0, 1.0 / draw.uniform(2.8, 3.6)),
            duty_2=draw.uniform(0.35, 0.6),
            phase_2=draw.uniform(0.0, 1.0),
            noise=draw.uniform(0.08, 0.25),
            noise_frequency=draw.uniform(0.8, 2.5),
            seed=seed,
        )
    if style == 2:  # storey bands
        return Material(
            color,
            accent=draw.color(color, 0.2),
            pattern="stripes",
            frequency=(0.0, 1.0 / draw.uniform(2.8, 3.6)),
            duty=draw.uniform(0.15, 0.3),
            noise=draw.uniform(0.15, 0.35),
            noise_frequency=draw.uniform(1.0, 3.0),
            seed=seed,
        )
    return Material(  # plain plaster: low texture
        color,
        noise=draw.uniform(0.02, 0.05),
        noise_frequency=draw.uniform(0.2, 0.6),
        gradient=(0.0, draw.uniform(-0.01, 0.01)),
        seed=seed,
    )


def _street_segment(b: _Builder, draw: _Draw, z0: float, h: float, road: float, walk: float) -> None:
    z1 = z0 + _SEGMENT
    for side in (-1.0, 1.0):
        # Facades, marching along the segment.
        z = z0 + draw.uniform(0.0, 3.0)
        while z < z1 - 4.0:
            length = min(draw.uniform(6.0, 20.0), z1 - z)
            setback = 0.0 if draw.chance(0.5) else draw.uniform(0.5, 5.0)
            depth = draw.uniform(8.0, 14.0)
            height = draw.uniform(5.0, 20.0)
            inner = road + walk + setback
            center = (side * (inner + depth / 2), h - height / 2, z + length / 2)
            rotation = rotation_about_y(draw.uniform(-0.2, 0.2)) if draw.chance(0.15) else None
            b.add(
                "facade", Box(center, (depth / 2, height / 2, length / 2), rotation), _facade_material(draw)
            )
            z += length + (0.0 if draw.chance(0.5) else draw.uniform(1.0, 6.0))
        if draw.chance(0.5):  # a tall building further back
            x = side * (road + walk + draw.uniform(22.0, 35.0))
            height = draw.uniform(15.0, 35.0)
            length = draw.uniform(10.0, 25.0)
            zc = draw.uniform(z0, z1)
            b.add(
                "facade", Box((x, h - height / 2, zc), (6.0, height / 2, length / 2)), _facade_material(draw)
            )
        # Parked cars along the kerb.
        z = z0 + draw.uniform(0.0, 6.0)
        while z < z1 - 5.0:
            if draw.chance(0.3):
                z += draw.uniform(3.0, 10.0)
                continue
            length, width = draw.uniform(3.9, 4.7), draw.uniform(1.65, 1.9)
            yaw = draw.uniform(-0.3, 0.3) if draw.chance(0.2) else draw.uniform(-0.03, 0.03)
            _car(b, draw, (side * (road - 1.1), z + length / 2), length, width, yaw, h)
            z += length + draw.uniform(0.8, 6.0)
        # Lamp posts and trees on the pavement.
        for _ in range(draw.integer(0, 2)):
            x = side * (road + draw.uniform(0.4, 0.8))
            height = draw.uniform(4.5, 7.0)
            b.add(
                "pole",
                Cylinder((x, h - height / 2, draw.uniform(z0, z1)), draw.uniform(0.07, 0.12), height / 2),
                Material(draw.color((0.45, 0.46, 0.48)), noise=0.04, noise_frequency=4.0, seed=draw.seed()),
            )
        for _ in range(draw.integer(0, 2)):
            x = side * (road + walk * draw.uniform(0.4, 0.7))
            zt = draw.uniform(z0, z1)
            trunk = draw.uniform(2.2, 3.4)
            radius = draw.uniform(1.2, 2.2)
            b.add(
                "trunk",
                Cylinder((x, h - trunk / 2, zt), draw.uniform(0.12, 0.22), trunk / 2),
                Material(
                    draw.color((0.36, 0.26, 0.16)),
                    pattern="stripes",
                    accent=(0.22, 0.16, 0.1),
                    frequency=(draw.uniform(6.0, 12.0), 0.0),
                    duty=0.3,
                    noise=0.1,
                    noise_frequency=3.0,
                    seed=draw.seed(),
                ),
            )
            b.add(
                "crown",
                Sphere((x, h - trunk - 0.6 * radius, zt), radius),
                Material(
                    draw.color((0.22, 0.42, 0.16)),
                    noise=draw.uniform(0.35, 0.55),
                    noise_frequency=draw.uniform(1.5, 3.0),
                    seed=draw.seed(),
                ),
            )


def _car(
    b: _Builder, draw: _Draw, xz: tuple[float, float], length: float, width: float, yaw: float, h: float
) -> None:
    x, z = xz
    rotation = rotation_about_y(yaw)
    paint = Material(
        draw.color(draw.pick(_CAR_COLORS), 0.04), noise=0.03, noise_frequency=1.0, seed=draw.seed()
    )
    body_bottom, body_top = h - 0.28, h - draw.uniform(0.85, 1.0)
    b.add(
        "car",
        Box(
            (x, (body_bottom + body_top) / 2, z),
            (width / 2, (body_bottom - body_top) / 2, length / 2),
            rotation,
        ),
        paint,
    )
    cabin_top = h - draw.uniform(1.4, 1.55)
    cabin_len = length * draw.uniform(0.45, 0.6)
    shift = draw.uniform(-0.1, 0.15) * length
    cabin_center = (x + math.sin(yaw) * shift, (body_top + cabin_top) / 2, z + math.cos(yaw) * shift)
    b.add(
        "car",
        Box(cabin_center, (width * 0.44, (body_top - cabin_top) / 2, cabin_len / 2), rotation),
        Material(draw.color(draw.pick(_GLASS), 0.02), noise=0.05, noise_frequency=2.0, seed=draw.seed()),
    )
    # Two wheel pairs: cylinders across the car (cylinder y axis turned onto the car's x axis).
    axle = rotation_about_y(yaw)
    across = tuple(
        tuple(row)
        for row in (
            torch.tensor(axle, dtype=torch.float64) @ _rot_z(torch.tensor(-math.pi / 2, dtype=torch.float64))
        ).tolist()
    )
    for sign in (-1.0, 1.0):
        offset = sign * length * 0.32
        b.add(
            "wheel",
            Cylinder(
                (x + math.sin(yaw) * offset, h - 0.32, z + math.cos(yaw) * offset),
                0.32,
                width / 2 + 0.01,
                across,
            ),
            Material((0.08, 0.08, 0.08), noise=0.05, noise_frequency=5.0, seed=draw.seed()),
        )


def _backdrop(b: _Builder, draw: _Draw, h: float, z_far: float, z_back: float, x_far: float) -> None:
    """Five unlit planes closing the street: a sky ceiling and four walls with a hilly horizon."""
    sky = draw.color((0.56, 0.72, 0.92), 0.04)
    b.add(
        "sky",
        Plane((0.0, 1.0, 0.0), -80.0),
        Material(sky, noise=0.02, noise_frequency=0.01, unlit=True, seed=draw.seed()),
    )
    period = 1000.0
    for name, normal, offset, s_axis in (
        ("far wall", (0.0, 0.0, -1.0), -z_far, (1.0, 0.0, 0.0)),
        ("backdrop", (-1.0, 0.0, 0.0), -x_far, (0.0, 0.0, -1.0)),
        ("backdrop", (1.0, 0.0, 0.0), -x_far, (0.0, 0.0, 1.0)),
        ("backdrop", (0.0, 0.0, 1.0), z_back, (-1.0, 0.0, 0.0)),
    ):
        # t = height above the camera level; the hills cover t in [-h - 50, top] (wavy top).
        top = draw.uniform(6.0, 25.0)
        b.add(
            name,
            Plane(normal, offset, s_axis),
            Material(
                draw.color((0.62, 0.76, 0.93), 0.03),
                accent=draw.color((0.32, 0.42, 0.3), 0.05),
                pattern="stripes",
                frequency=(0.0, 1.0 / period),
                duty=(top + h + 50.0) / period,
                phase=(h + 50.0) / period,
                warp=(draw.uniform(3.0, 8.0) / period, 1.0 / draw.uniform(30.0, 90.0)),
                noise=0.06,
                noise_frequency=0.05,
                unlit=True,
                seed=draw.seed(),
            ),
        )


def _street(seed: int, frames: int) -> tuple[_Builder, Lighting, Trajectory]:
    draw = _Draw(_stream_seed(seed, "street", 0))
    h = draw.uniform(1.55, 1.75)
    road = draw.uniform(5.0, 6.0)
    walk = draw.uniform(1.8, 3.0)
    lane = draw.uniform(0.8, 1.6)
    speed = draw.uniform(0.8, 1.2)

    # Trajectory: heading waves, with the lateral motion that a car following that heading makes.
    position_waves, angle_waves = [], []
    for period_range, amp_range in (((30.0, 90.0), (0.01, 0.035)), ((8.0, 20.0), (0.002, 0.008))):
        f = 1.0 / draw.uniform(*period_range)
        # Keep the sideways sway within 0.35 m, clear of the parked cars.
        a = min(draw.uniform(*amp_range), 0.35 * 2 * math.pi * f / speed)
        phase = draw.angle()
        angle_waves.append(Wave((a, 0.0, 0.0), f, phase))
        position_waves.append(Wave((-speed * a / (2 * math.pi * f), 0.0, 0.0), f, phase + math.pi / 2))
    f = 1.0 / draw.uniform(20.0, 60.0)
    position_waves.append(Wave((0.0, 0.0, speed * 0.08 / (2 * math.pi * f)), f, draw.angle()))  # speed +-8%
    position_waves.append(
        Wave((0.0, draw.uniform(0.005, 0.015), 0.0), 1.0 / draw.uniform(4.0, 12.0), draw.angle())
    )
    angle_waves.append(
        Wave((0.0, draw.uniform(0.003, 0.01), 0.0), 1.0 / draw.uniform(6.0, 20.0), draw.angle())
    )
    angle_waves.append(
        Wave((0.0, 0.0, draw.uniform(0.002, 0.006)), 1.0 / draw.uniform(8.0, 25.0), draw.angle())
    )
    trajectory = Trajectory(
        position=(lane, 0.0, 0.0),
        velocity=(0.0, 0.0, speed),
        position_waves=tuple(position_waves),
        angles=(0.0, draw.uniform(-0.015, 0.01), 0.0),
        angle_waves=tuple(angle_waves),
    )

    segments = max(_MIN_SEGMENTS, math.ceil((1.1 * speed * frames + 150.0 - _STREET_START) / _SEGMENT))
    z_end = _STREET_START + segments * _SEGMENT
    b = _Builder()
    dash = 6.0 / draw.uniform(1.0, 1.5)
    b.add(
        "ground",
        Plane((0.0, -1.0, 0.0), -h, (1.0, 0.0, 0.0)),
        Material(
            draw.color((0.33, 0.33, 0.35), 0.03),
            accent=(0.9, 0.9, 0.84),
            pattern="grid",
            frequency=(1.0 / 1000.0, 0.0),  # one line 0.15 m wide at x = 0 ...
            duty=0.15 / 1000.0,
            phase=0.075 / 1000.0,
            frequency_2=(0.0, 1.0 / dash),  # ... dashed along z
            duty_2=0.5,
            noise=draw.uniform(0.35, 0.6),
            noise_frequency=draw.uniform(0.8, 1.5),
            seed=draw.seed(),
        ),
    )
    kerb = draw.uniform(0.12, 0.18)
    length = z_end - _STREET_START
    for side in (-1.0, 1.0):
        b.add(
            "pavement",
            Box(
                (side * (road + 30.0), h - kerb / 2 + 0.25, _STREET_START + length / 2),
                (30.0, kerb / 2 + 0.25, length / 2),
            ),
            Material(
                draw.color((0.62, 0.6, 0.57), 0.03),
                accent=draw.color((0.48, 0.46, 0.44), 0.02),
                pattern="checks",
                frequency=(1.0 / draw.uniform(0.4, 0.8), 0.0),
                frequency_2=(0.0, 1.0 / draw.uniform(0.4, 0.8)),
                noise=0.2,
                noise_frequency=2.0,
                seed=draw.seed(),
            ),
        )
    _backdrop(b, draw, h, z_far=z_end + 160.0, z_back=_STREET_START - 60.0, x_far=road + walk + 150.0)
    for k in range(segments):
        _street_segment(
            b, _Draw(_stream_seed(seed, "street", k + 1)), _STREET_START + k * _SEGMENT, h, road, walk
        )

    lighting = Lighting(
        ambient=0.45,
        directions=((0.45, -0.8, -0.35), (-0.6, -0.3, 0.75)),
        intensities=(0.6, 0.2),
    )
    return b, lighting, trajectory


# ----------------------------------------------------------------------------------------------
# room
# ----------------------------------------------------------------------------------------------

_PAINT = ((0.85, 0.83, 0.78), (0.72, 0.8, 0.78), (0.86, 0.76, 0.62), (0.7, 0.74, 0.84), (0.9, 0.88, 0.86))
_WOOD = ((0.55, 0.38, 0.22), (0.68, 0.52, 0.34), (0.4, 0.27, 0.17))
_FABRIC = ((0.3, 0.35, 0.5), (0.55, 0.25, 0.22), (0.35, 0.45, 0.32), (0.5, 0.48, 0.45))


def _wall_material(draw: _Draw, floor_t: float) -> Material:
    """A wall: paint (low texture), wallpaper stripes, or paint with posters (color edges)."""
    color = draw.color(draw.pick(_PAINT), 0.03)
    style = draw.integer(0, 2)
    if style == 0:
        return Material(color, noise=0.02, noise_frequency=0.5, seed=draw.seed())
    if style == 1:
        return Material(
            color,
            accent=draw.color(color, 0.12),
            pattern="stripes",
            frequency=(1.0 / draw.uniform(0.12, 0.35), 0.0),
            duty=draw.uniform(0.3, 0.6),
            noise=0.1,
            noise_frequency=2.0,
            seed=draw.seed(),
        )
    bottom = floor_t + draw.uniform(0.9, 1.3)
    tall = draw.uniform(0.5, 1.0)
    period = 10.0
    return Material(
        color,
        accent=draw.color(draw.pick(_FABRIC + _WOOD), 0.1),
        pattern="grid",
        frequency=(1.0 / draw.uniform(1.6, 3.0), 0.0),
        duty=draw.uniform(0.25, 0.45),
        phase=draw.uniform(0.0, 1.0),
        frequency_2=(0.0, 1.0 / period),
        duty_2=tall / period,
        phase_2=-bottom / period,
        noise=0.03,
        noise_frequency=1.0,
        seed=draw.seed(),
    )


def _wood(draw: _Draw) -> Material:
    color = draw.color(draw.pick(_WOOD), 0.04)
    return Material(
        color,
        accent=tuple(0.75 * c for c in color),
        pattern="stripes",
        frequency=(1.0 / draw.uniform(0.08, 0.2), 0.0),
        duty=draw.uniform(0.1, 0.3),
        warp=(draw.uniform(0.1, 0.4), draw.uniform(0.5, 2.0)),
        noise=0.2,
        noise_frequency=3.0,
        grain=0.08,
        grain_frequency=(0.0, draw.uniform(8.0, 15.0)),
        seed=draw.seed(),
    )


def _room(seed: int) -> tuple[_Builder, Lighting, Trajectory]:
    draw = _Draw(_stream_seed(seed, "room", 0))
    h = draw.uniform(1.35, 1.6)  # eye height: the floor is y = h
    height = draw.uniform(2.5, 3.1)
    width = draw.uniform(4.0, 6.5)
    x_left = -draw.uniform(0.35, 0.65) * width
    x_right = x_left + width
    z_back = -draw.uniform(0.8, 1.5)
    z_far = z_back + draw.uniform(5.0, 8.0)
    ceiling = h - height

    b = _Builder()
    # Walls: planes facing into the room; on the walls t is the height above the camera (-y).
    b.add("far wall", Plane((0.0, 0.0, -1.0), -z_far, (1.0, 0.0, 0.0)), _wall_material(draw, -h))
    b.add("left wall", Plane((1.0, 0.0, 0.0), x_left, (0.0, 0.0, 1.0)), _wall_material(draw, -h))
    b.add("right wall", Plane((-1.0, 0.0, 0.0), -x_right, (0.0, 0.0, -1.0)), _wall_material(draw, -h))
    b.add("back wall", Plane((0.0, 0.0, 1.0), z_back, (-1.0, 0.0, 0.0)), _wall_material(draw, -h))
    if draw.chance(0.5):
        floor = _wood(draw)
    else:
        floor = Material(
            draw.color((0.8, 0.78, 0.74), 0.05),
            accent=draw.color((0.35, 0.33, 0.32), 0.05),
            pattern="checks",
            frequency=(1.0 / draw.uniform(0.3, 0.6), 0.0),
            frequency_2=(0.0, 1.0 / draw.uniform(0.3, 0.6)),
            noise=0.15,
            noise_frequency=2.0,
            seed=draw.seed(),
        )
    b.add("floor", Plane((0.0, -1.0, 0.0), -h, (1.0, 0.0, 0.0)), floor)
    b.add(
        "ceiling",
        Plane((0.0, 1.0, 0.0), ceiling, (1.0, 0.0, 0.0)),
        Material(draw.color((0.92, 0.92, 0.9), 0.02), noise=0.015, noise_frequency=0.5, seed=draw.seed()),
    )

    near = 1.4  # nothing stands closer than this in front of the start position
    # Cabinets / shelves along the side walls.
    for side, x_wall in ((-1.0, x_left), (1.0, x_right)):
        if draw.chance(0.8):
            depth, length, tall = draw.uniform(0.35, 0.6), draw.uniform(0.8, 2.2), draw.uniform(0.7, 2.0)
            zc = draw.uniform(near + length / 2, max(near + length / 2, z_far - length / 2 - 0.1))
            material = (
                _wood(draw)
                if draw.chance(0.5)
                else Material(draw.color(draw.pick(_PAINT), 0.1), noise=0.03, seed=draw.seed())
            )
            b.add(
                "cabinet",
                Box(
                    (x_wall - side * (depth / 2 + 0.01), h - tall / 2, zc), (depth / 2, tall / 2, length / 2)
                ),
                material,
            )
        # A picture: a thin box on the wall (a small depth edge and a color edge).
        pw, ph = draw.uniform(0.4, 1.0), draw.uniform(0.3, 0.8)
        zc = draw.uniform(max(z_back + 1.0, 0.5), z_far - 0.8)
        b.add(
            "picture",
            Box((x_wall - side * 0.02, -draw.uniform(0.0, 0.6), zc), (0.02, ph / 2, pw / 2)),
            Material(
                draw.color(draw.pick(_FABRIC), 0.15),
                accent=draw.color((0.9, 0.85, 0.7), 0.1),
                pattern="checks",
                frequency=(1.0 / draw.uniform(0.1, 0.3), 0.0),
                frequency_2=(0.0, 1.0 / draw.uniform(0.1, 0.3)),
                noise=0.1,
                noise_frequency=6.0,
                seed=draw.seed(),
            ),
        )
    # A sofa against the far wall.
    if draw.chance(0.7):
        sw, sd = draw.uniform(1.5, 2.2), draw.uniform(0.75, 0.9)
        sx = draw.uniform(x_left + sw / 2 + 0.7, max(x_left + sw / 2 + 0.7, x_right - sw / 2 - 0.7))
        fabric = Material(
            draw.color(draw.pick(_FABRIC), 0.05),
            accent=draw.color(draw.pick(_FABRIC), 0.05),
            pattern="checks",
            frequency=(1.0 / draw.uniform(0.15, 0.4), 0.0),
            frequency_2=(0.0, 1.0 / draw.uniform(0.15, 0.4)),
            duty=0.2,
            duty_2=0.2,
            noise=0.3,
            noise_frequency=4.0,
            seed=draw.seed(),
        )
        b.add("sofa", Box((sx, h - 0.22, z_far - sd / 2 - 0.02), (sw / 2, 0.22, sd / 2)), fabric)
        b.add("sofa", Box((sx, h - 0.45, z_far - 0.12), (sw / 2, 0.45, 0.1)), fabric)
    # A table on four legs, turned about the vertical.
    tw, td = draw.uniform(0.9, 1.5), draw.uniform(0.6, 0.9)
    tx = draw.uniform(x_left + 1.0, x_right - 1.0)
    tz = draw.uniform(near + 0.8, max(near + 0.8, z_far - 1.6))
    top = h - draw.uniform(0.72, 0.78)
    yaw = draw.uniform(-0.6, 0.6)
    rotation = rotation_about_y(yaw)
    wood = _wood(draw)
    b.add("table", Box((tx, top, tz), (tw / 2, 0.025, td / 2), rotation), wood)
    leg_r = draw.uniform(0.02, 0.04)
    for lx, lz in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
        ox, oz = lx * (tw / 2 - 0.08), lz * (td / 2 - 0.08)
        wx = tx + math.cos(yaw) * ox + math.sin(yaw) * oz
        wz = tz - math.sin(yaw) * ox + math.cos(yaw) * oz
        b.add("table", Cylinder((wx, (top + 0.025 + h) / 2, wz), leg_r, (h - top - 0.025) / 2), wood)
    # A rug: a thin patterned box on the floor.
    rw, rd = draw.uniform(1.2, 2.2), draw.uniform(0.8, 1.6)
    b.add(
        "rug",
        Box(
            (draw.uniform(x_left + 1.0, x_right - 1.0), h - 0.005, draw.uniform(near, z_far - 1.0)),
            (rw / 2, 0.005, rd / 2),
            rotation_about_y(draw.uniform(-0.5, 0.5)),
        ),
        Material(
            draw.color(draw.pick(_FABRIC), 0.1),
            accent=draw.color((0.85, 0.8, 0.7), 0.1),
            pattern="stripes",
            frequency=(1.0 / draw.uniform(0.1, 0.3), draw.uniform(-1.0, 1.0)),
            duty=draw.uniform(0.2, 0.5),
            noise=0.1,
            noise_frequency=5.0,
            seed=draw.seed(),
        ),
    )
    # Crates on the floor, some turned, some stacked.
    for _ in range(draw.integer(1, 3)):
        cw, cd, chh = draw.uniform(0.3, 0.7), draw.uniform(0.3, 0.7), draw.uniform(0.25, 0.6)
        x = draw.uniform(x_left + 0.5, x_right - 0.5)
        z = draw.uniform(near + 0.4, z_far - 0.5)
        rotation = rotation_about_y(draw.uniform(-0.8, 0.8)) if draw.chance(0.6) else None
        material = (
            _wood(draw)
            if draw.chance(0.5)
            else Material(
                draw.color(draw.pick(_FABRIC + _PAINT), 0.1),
                noise=0.06,
                noise_frequency=3.0,
                seed=draw.seed(),
            )
        )
        b.add("crate", Box((x, h - chh / 2, z), (cw / 2, chh / 2, cd / 2), rotation), material)
        if draw.chance(0.4):
            top = draw.uniform(0.2, 0.4)
            b.add(
                "crate",
                Box(
                    (x, h - chh - top / 2, z),
                    (cw * 0.35, top / 2, cd * 0.35),
                    rotation_about_y(draw.uniform(-0.8, 0.8)),
                ),
                Material(
                    draw.color(draw.pick(_CAR_COLORS), 0.05),
                    noise=0.04,
                    noise_frequency=2.0,
                    seed=draw.seed(),
                ),
            )
    # A ball and a bin or a lamp.
    r = draw.uniform(0.12, 0.3)
    b.add(
        "ball",
        Sphere((draw.uniform(x_left + 0.5, x_right - 0.5), h - r, draw.uniform(near + 0.3, z_far - 0.5)), r),
        Material(
            draw.color(draw.pick(_CAR_COLORS), 0.05),
            accent=(0.95, 0.95, 0.95),
            pattern="stripes",
            frequency=(draw.uniform(1.0, 3.0), 0.0),
            duty=0.3,
            noise=0.05,
            noise_frequency=2.0,
            seed=draw.seed(),
        ),
    )
    cx, cz = draw.uniform(x_left + 0.4, x_right - 0.4), draw.uniform(near + 0.3, z_far - 0.4)
    metal = Material(draw.color((0.6, 0.6, 0.62), 0.1), noise=0.04, noise_frequency=3.0, seed=draw.seed())
    if draw.chance(0.5):
        cr, ch = draw.uniform(0.15, 0.3), draw.uniform(0.35, 0.7)
        b.add("bin", Cylinder((cx, h - ch / 2, cz), cr, ch / 2), metal)
    else:
        pole = draw.uniform(1.2, 1.6)
        b.add("lamp", Cylinder((cx, h - pole / 2, cz), 0.02, pole / 2), metal)
        b.add(
            "lamp",
            Sphere((cx, h - pole - 0.15, cz), 0.18),
            Material((0.95, 0.92, 0.8), noise=0.02, seed=draw.seed()),
        )

    # Hand-held motion: slow sway plus a faster jitter in position and angle; no drift.
    motion = _Draw(_stream_seed(seed, "room", 1))
    position_waves = [
        Wave(
            (motion.uniform(0.05, 0.12), motion.uniform(0.02, 0.05), motion.uniform(0.08, 0.2)),
            1.0 / motion.uniform(25.0, 60.0),
            motion.angle(),
        ),
        Wave(
            (motion.uniform(0.005, 0.015), motion.uniform(0.005, 0.015), motion.uniform(0.005, 0.015)),
            1.0 / motion.uniform(6.0, 14.0),
            motion.angle(),
        ),
    ]
    angle_waves = [
        Wave(
            (motion.uniform(0.03, 0.08), motion.uniform(0.015, 0.04), motion.uniform(0.005, 0.02)),
            1.0 / motion.uniform(30.0, 70.0),
            motion.angle(),
        ),
        Wave(
            (motion.uniform(0.002, 0.006), motion.uniform(0.002, 0.006), 0.002),
            1.0 / motion.uniform(5.0, 12.0),
            motion.angle(),
        ),
    ]
    trajectory = Trajectory(
        position=(0.0, 0.0, 0.0),
        velocity=(0.0, 0.0, 0.0),
        position_waves=tuple(position_waves),
        angles=(motion.uniform(-0.1, 0.1), motion.uniform(-0.26, -0.12), 0.0),
        angle_waves=tuple(angle_waves),
    )
    lighting = Lighting(
        ambient=0.42,
        directions=((0.2, -1.0, 0.3), (-0.7, -0.2, -0.5), (0.3, 0.8, -0.4)),
        intensities=(0.42, 0.22, 0.18),
    )
    return b, lighting, trajectory


def make_scene(family: str, seed: int, frames: int = 1) -> Scene:
    """Draw the scene and camera trajectory of ``family`` from ``seed``.

    Args:
        family: ``"street"`` or ``"room"``.
        seed: a non-negative integer; equal seeds give identical scenes.
        frames: how many frames will be rendered; a street layout is extended beyond
            its minimum length (about 100 frames) to cover them. Shorter sequences of
            one seed share the layout, so their frames agree.

    Returns:
        The scene in float64 on the CPU (see :meth:`Scene.to`).

    Raises:
        ValueError: on an unknown family, a negative seed or ``frames < 1``.
        TypeError: if ``seed`` or ``frames`` is not an int.

    Example:
        >>> scene = make_scene("street", 3)
        >>> scene.family, len(scene.primitives) > 50, scene.names[0]
        ('street', True, 'ground')
    """
    if family not in FAMILIES:
        raise ValueError(f"family must be one of {list(FAMILIES)}, got {family!r}")
    for name, value, lo in (("seed", seed, 0), ("frames", frames, 1)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"{name} must be an int, got {type(value).__name__}")
        if value < lo:
            raise ValueError(f"{name} must be >= {lo}, got {value}")
    b, lighting, trajectory = _street(seed, frames) if family == "street" else _room(seed)
    return Scene(
        family=family,
        seed=seed,
        primitives=Primitives.from_shapes(b.shapes),
        materials=MaterialTable.from_materials(b.materials),
        lighting=lighting,
        trajectory=trajectory,
        names=tuple(b.names),
    )
