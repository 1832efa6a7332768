r"""The ``street`` family: a KITTI-like drive between facades, parked cars and trees.

A ground plane with asphalt noise and a dashed center line, kerbs (boxes), facades at
varying setbacks with window grids, plain plaster or storey bands, tall buildings
behind, parked cars (body and cabin boxes, some at an angle, wheel cylinders), lamp
posts and trees (cylinders, sphere crowns), all closed by a far backdrop of five unlit
planes (sky and a hilly horizon) so no pixel is empty. The camera (1.55-1.75 m above
the ground, like KITTI's camera 2) drives about 0.8-1.2 m per frame (KITTI at 10 Hz)
with small yaw (its lateral motion follows the heading, as a car's does), pitch, roll
and height bounce. The layout is built in 40 m segments, each from its own random
stream, and covers at least 280 m (about 100 frames); longer sequences extend it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from depthnormal.synthetic.draws import _Draw, _stream_seed
from depthnormal.synthetic.materials import Lighting, Material
from depthnormal.synthetic.palette import _CAR_COLORS, _GLASS, _checks, _facade_material
from depthnormal.synthetic.scene import FAMILIES, Scene, _Builder, _rotation
from depthnormal.synthetic.shapes import Box, Cylinder, Plane, Sphere
from depthnormal.synthetic.trajectory import Trajectory, Wave

_FAMILY = FAMILIES.index("street") + 1
_SEGMENT = 40.0
_START = -40.0
_MIN_SEGMENTS = 7


@dataclass(frozen=True)
class _Street:
    """The cross-section, in metres.

    Camera height above the ground ``h`` (the ground is ``y = h``), half road width and
    pavement width.
    """

    h: float
    road: float
    walk: float


def _street(seed: int, frames: int) -> Scene:
    """The street of ``seed``, long enough for ``frames`` frames."""
    draw = _Draw(_stream_seed(seed, _FAMILY, 0))
    street = _Street(h=draw.uniform(1.55, 1.75), road=draw.uniform(5.0, 6.0), walk=draw.uniform(1.8, 3.0))
    lane = draw.uniform(0.8, 1.6)
    speed = draw.uniform(0.8, 1.2)
    trajectory = _drive(draw, lane, speed)
    segments = max(_MIN_SEGMENTS, math.ceil((1.1 * speed * frames + 150.0 - _START) / _SEGMENT))
    z_end = _START + segments * _SEGMENT
    b = _Builder()
    _road(b, draw, street, z_end)
    _backdrop(
        b, draw, street.h, z_far=z_end + 160.0, z_back=_START - 60.0, x_far=street.road + street.walk + 150.0
    )
    for k in range(segments):
        _segment(b, _Draw(_stream_seed(seed, _FAMILY, k + 1)), _START + k * _SEGMENT, street)
    lighting = Lighting(
        ambient=0.45,
        directions=((0.45, -0.8, -0.35), (-0.6, -0.3, 0.75)),
        intensities=(0.6, 0.2),
    )
    return b.scene("street", seed, lighting, trajectory)


def _drive(draw: _Draw, lane: float, speed: float) -> Trajectory:
    """Heading waves, with the lateral motion that a car following that heading makes."""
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
    return Trajectory(
        position=(lane, 0.0, 0.0),
        velocity=(0.0, 0.0, speed),
        position_waves=tuple(position_waves),
        angles=(0.0, draw.uniform(-0.015, 0.01), 0.0),
        angle_waves=tuple(angle_waves),
    )


def _road(b: _Builder, draw: _Draw, street: _Street, z_end: float) -> None:
    """The ground plane with its dashed center line, and a kerbed pavement on each side."""
    h, road = street.h, street.road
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
    length = z_end - _START
    for side in (-1.0, 1.0):
        b.add(
            "pavement",
            Box(
                (side * (road + 30.0), h - kerb / 2 + 0.25, _START + length / 2),
                (30.0, kerb / 2 + 0.25, length / 2),
            ),
            _checks(
                draw,
                draw.color((0.62, 0.6, 0.57), 0.03),
                draw.color((0.48, 0.46, 0.44), 0.02),
                (0.4, 0.8),
                noise=0.2,
                noise_frequency=2.0,
            ),
        )


def _segment(b: _Builder, draw: _Draw, z0: float, street: _Street) -> None:
    """One 40 m segment ``z0 .. z0 + 40``: per side facades, parked cars, posts and trees."""
    z1 = z0 + _SEGMENT
    for side in (-1.0, 1.0):
        _facades(b, draw, side, z0, z1, street)
        _parked_cars(b, draw, side, z0, z1, street)
        _posts_and_trees(b, draw, side, z0, z1, street)


def _facades(b: _Builder, draw: _Draw, side: float, z0: float, z1: float, street: _Street) -> None:
    """Facades marching along the segment, and maybe a tall building further back."""
    h, road, walk = street.h, street.road, street.walk
    z = z0 + draw.uniform(0.0, 3.0)
    while z < z1 - 4.0:
        length = min(draw.uniform(6.0, 20.0), z1 - z)
        setback = 0.0 if draw.chance(0.5) else draw.uniform(0.5, 5.0)
        depth = draw.uniform(8.0, 14.0)
        height = draw.uniform(5.0, 20.0)
        inner = road + walk + setback
        center = (side * (inner + depth / 2), h - height / 2, z + length / 2)
        rotation = _rotation((0.0, draw.uniform(-0.2, 0.2), 0.0)) if draw.chance(0.15) else None
        b.add("facade", Box(center, (depth / 2, height / 2, length / 2), rotation), _facade_material(draw))
        z += length + (0.0 if draw.chance(0.5) else draw.uniform(1.0, 6.0))
    if draw.chance(0.5):
        x = side * (road + walk + draw.uniform(22.0, 35.0))
        height = draw.uniform(15.0, 35.0)
        length = draw.uniform(10.0, 25.0)
        zc = draw.uniform(z0, z1)
        b.add("facade", Box((x, h - height / 2, zc), (6.0, height / 2, length / 2)), _facade_material(draw))


def _parked_cars(b: _Builder, draw: _Draw, side: float, z0: float, z1: float, street: _Street) -> None:
    """Cars along the kerb, with gaps; a few parked at an angle."""
    z = z0 + draw.uniform(0.0, 6.0)
    while z < z1 - 5.0:
        if draw.chance(0.3):
            z += draw.uniform(3.0, 10.0)
            continue
        length, width = draw.uniform(3.9, 4.7), draw.uniform(1.65, 1.9)
        yaw = draw.uniform(-0.3, 0.3) if draw.chance(0.2) else draw.uniform(-0.03, 0.03)
        _car(b, draw, (side * (street.road - 1.1), z + length / 2), length, width, yaw, street.h)
        z += length + draw.uniform(0.8, 6.0)


def _posts_and_trees(b: _Builder, draw: _Draw, side: float, z0: float, z1: float, street: _Street) -> None:
    """Lamp posts (cylinders) and trees (a cylinder trunk and a sphere crown) on the pavement."""
    h, road, walk = street.h, street.road, street.walk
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
    """Body and cabin boxes and two wheel cylinders across the car, turned by ``yaw``."""
    x, z = xz
    rotation = _rotation((0.0, yaw, 0.0))
    ahead_x, ahead_z = float(rotation[0, 2]), float(rotation[2, 2])  # the car's forward axis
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
    cabin_center = (x + ahead_x * shift, (body_top + cabin_top) / 2, z + ahead_z * shift)
    b.add(
        "car",
        Box(cabin_center, (width * 0.44, (body_top - cabin_top) / 2, cabin_len / 2), rotation),
        Material(draw.color(draw.pick(_GLASS), 0.02), noise=0.05, noise_frequency=2.0, seed=draw.seed()),
    )
    # Two wheel pairs: cylinders across the car (cylinder y axis turned onto the car's x axis).
    across = _rotation((0.0, yaw, -math.pi / 2))
    for sign in (-1.0, 1.0):
        offset = sign * length * 0.32
        b.add(
            "wheel",
            Cylinder((x + ahead_x * offset, h - 0.32, z + ahead_z * offset), 0.32, width / 2 + 0.01, across),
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
