r"""The ``room`` family: a closed Manhattan room with furniture and a hand-held camera.

Six planes close the room: painted or papered walls with posters, a wooden or tiled
floor, a plain ceiling. Furniture boxes stand in it (cabinets, a table on legs, a sofa,
a rug, pictures; some turned about the vertical), with a ball (sphere) and a bin or lamp
(cylinders). The camera starts near the back wall facing the far wall and moves like a
hand-held camera: a few centimetres and about half a degree per frame, oscillating so it
never leaves the free space.
"""

from __future__ import annotations

from dataclasses import dataclass

from depthnormal.synthetic.draws import _Draw, _stream_seed
from depthnormal.synthetic.materials import Lighting, Material
from depthnormal.synthetic.palette import _CAR_COLORS, _FABRIC, _PAINT, _checks, _wall_material, _wood
from depthnormal.synthetic.scene import FAMILIES, Scene, _Builder, _rotation
from depthnormal.synthetic.shapes import Box, Cylinder, Plane, Sphere
from depthnormal.synthetic.trajectory import Trajectory, Wave

_FAMILY = FAMILIES.index("room") + 1


@dataclass(frozen=True)
class _Room:
    """The floor plan, in metres.

    Eye height ``h`` above the floor (the floor is ``y = h``), the walls at ``x_left``,
    ``x_right``, ``z_back`` and ``z_far``, and ``near``, the free distance in front of the
    start position.
    """

    h: float
    x_left: float
    x_right: float
    z_back: float
    z_far: float
    near: float = 1.4


def _room(seed: int) -> Scene:
    """The room of ``seed``: layout from stream 0, camera path from stream 1."""
    draw = _Draw(_stream_seed(seed, _FAMILY, 0))
    h = draw.uniform(1.35, 1.6)
    height = draw.uniform(2.5, 3.1)
    width = draw.uniform(4.0, 6.5)
    x_left = -draw.uniform(0.35, 0.65) * width
    z_back = -draw.uniform(0.8, 1.5)
    room = _Room(h, x_left, x_left + width, z_back, z_back + draw.uniform(5.0, 8.0))
    b = _Builder()
    _shell(b, draw, room, ceiling=h - height)
    _along_the_walls(b, draw, room)
    _sofa(b, draw, room)
    _table(b, draw, room)
    _rug(b, draw, room)
    _crates(b, draw, room)
    _ball_and_light(b, draw, room)
    lighting = Lighting(
        ambient=0.42,
        directions=((0.2, -1.0, 0.3), (-0.7, -0.2, -0.5), (0.3, 0.8, -0.4)),
        intensities=(0.42, 0.22, 0.18),
    )
    return b.scene("room", seed, lighting, _hand_held(_Draw(_stream_seed(seed, _FAMILY, 1))))


def _shell(b: _Builder, draw: _Draw, room: _Room, ceiling: float) -> None:
    """Four walls, the floor and the ceiling: planes facing into the room."""
    h = room.h
    # On the walls t is the height above the camera (-y).
    b.add("far wall", Plane((0.0, 0.0, -1.0), -room.z_far, (1.0, 0.0, 0.0)), _wall_material(draw, -h))
    b.add("left wall", Plane((1.0, 0.0, 0.0), room.x_left, (0.0, 0.0, 1.0)), _wall_material(draw, -h))
    b.add("right wall", Plane((-1.0, 0.0, 0.0), -room.x_right, (0.0, 0.0, -1.0)), _wall_material(draw, -h))
    b.add("back wall", Plane((0.0, 0.0, 1.0), room.z_back, (-1.0, 0.0, 0.0)), _wall_material(draw, -h))
    if draw.chance(0.5):
        floor = _wood(draw)
    else:
        tile, grout = draw.color((0.8, 0.78, 0.74), 0.05), draw.color((0.35, 0.33, 0.32), 0.05)
        floor = _checks(draw, tile, grout, (0.3, 0.6), noise=0.15, noise_frequency=2.0)
    b.add("floor", Plane((0.0, -1.0, 0.0), -h, (1.0, 0.0, 0.0)), floor)
    b.add(
        "ceiling",
        Plane((0.0, 1.0, 0.0), ceiling, (1.0, 0.0, 0.0)),
        Material(draw.color((0.92, 0.92, 0.9), 0.02), noise=0.015, noise_frequency=0.5, seed=draw.seed()),
    )


def _along_the_walls(b: _Builder, draw: _Draw, room: _Room) -> None:
    """Per side wall: maybe a cabinet, and a picture (a thin box: a small depth edge and a color edge)."""
    h, near = room.h, room.near
    for side, x_wall in ((-1.0, room.x_left), (1.0, room.x_right)):
        if draw.chance(0.8):
            depth, length, tall = draw.uniform(0.35, 0.6), draw.uniform(0.8, 2.2), draw.uniform(0.7, 2.0)
            zc = draw.uniform(near + length / 2, max(near + length / 2, room.z_far - length / 2 - 0.1))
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
        pw, ph = draw.uniform(0.4, 1.0), draw.uniform(0.3, 0.8)
        zc = draw.uniform(max(room.z_back + 1.0, 0.5), room.z_far - 0.8)
        b.add(
            "picture",
            Box((x_wall - side * 0.02, -draw.uniform(0.0, 0.6), zc), (0.02, ph / 2, pw / 2)),
            _checks(
                draw,
                draw.color(draw.pick(_FABRIC), 0.15),
                draw.color((0.9, 0.85, 0.7), 0.1),
                (0.1, 0.3),
                noise=0.1,
                noise_frequency=6.0,
            ),
        )


def _sofa(b: _Builder, draw: _Draw, room: _Room) -> None:
    """Maybe a sofa against the far wall: a seat and a back box."""
    if not draw.chance(0.7):
        return
    h, x_left, x_right = room.h, room.x_left, room.x_right
    sw, sd = draw.uniform(1.5, 2.2), draw.uniform(0.75, 0.9)
    sx = draw.uniform(x_left + sw / 2 + 0.7, max(x_left + sw / 2 + 0.7, x_right - sw / 2 - 0.7))
    color, accent = draw.color(draw.pick(_FABRIC), 0.05), draw.color(draw.pick(_FABRIC), 0.05)
    fabric = _checks(draw, color, accent, (0.15, 0.4), noise=0.3, noise_frequency=4.0, duty=0.2)
    b.add("sofa", Box((sx, h - 0.22, room.z_far - sd / 2 - 0.02), (sw / 2, 0.22, sd / 2)), fabric)
    b.add("sofa", Box((sx, h - 0.45, room.z_far - 0.12), (sw / 2, 0.45, 0.1)), fabric)


def _table(b: _Builder, draw: _Draw, room: _Room) -> None:
    """A table top on four cylinder legs, turned about the vertical."""
    h = room.h
    tw, td = draw.uniform(0.9, 1.5), draw.uniform(0.6, 0.9)
    tx = draw.uniform(room.x_left + 1.0, room.x_right - 1.0)
    tz = draw.uniform(room.near + 0.8, max(room.near + 0.8, room.z_far - 1.6))
    top = h - draw.uniform(0.72, 0.78)
    rotation = _rotation((0.0, draw.uniform(-0.6, 0.6), 0.0))
    wood = _wood(draw)
    b.add("table", Box((tx, top, tz), (tw / 2, 0.025, td / 2), rotation), wood)
    leg_r = draw.uniform(0.02, 0.04)
    (c, _, s), _, (minus_s, _, _) = rotation.tolist()
    for lx, lz in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
        ox, oz = lx * (tw / 2 - 0.08), lz * (td / 2 - 0.08)
        wx = tx + c * ox + s * oz  # (wx, wz) = (tx, tz) + R (ox, 0, oz)
        wz = tz + minus_s * ox + c * oz
        b.add("table", Cylinder((wx, (top + 0.025 + h) / 2, wz), leg_r, (h - top - 0.025) / 2), wood)


def _rug(b: _Builder, draw: _Draw, room: _Room) -> None:
    """A thin patterned box on the floor, turned about the vertical."""
    rw, rd = draw.uniform(1.2, 2.2), draw.uniform(0.8, 1.6)
    b.add(
        "rug",
        Box(
            (
                draw.uniform(room.x_left + 1.0, room.x_right - 1.0),
                room.h - 0.005,
                draw.uniform(room.near, room.z_far - 1.0),
            ),
            (rw / 2, 0.005, rd / 2),
            _rotation((0.0, draw.uniform(-0.5, 0.5), 0.0)),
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


def _crates(b: _Builder, draw: _Draw, room: _Room) -> None:
    """One to three crates on the floor, some turned, some with a smaller one on top."""
    h = room.h
    for _ in range(draw.integer(1, 3)):
        cw, cd, chh = draw.uniform(0.3, 0.7), draw.uniform(0.3, 0.7), draw.uniform(0.25, 0.6)
        x = draw.uniform(room.x_left + 0.5, room.x_right - 0.5)
        z = draw.uniform(room.near + 0.4, room.z_far - 0.5)
        rotation = _rotation((0.0, draw.uniform(-0.8, 0.8), 0.0)) if draw.chance(0.6) else None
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
                    _rotation((0.0, draw.uniform(-0.8, 0.8), 0.0)),
                ),
                Material(
                    draw.color(draw.pick(_CAR_COLORS), 0.05),
                    noise=0.04,
                    noise_frequency=2.0,
                    seed=draw.seed(),
                ),
            )


def _ball_and_light(b: _Builder, draw: _Draw, room: _Room) -> None:
    """A ball (sphere) on the floor, and a bin (cylinder) or a floor lamp (pole and sphere)."""
    h, x_left, x_right, near, z_far = room.h, room.x_left, room.x_right, room.near, room.z_far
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


def _hand_held(motion: _Draw) -> Trajectory:
    """Slow sway plus a faster jitter in position and angle; no drift."""
    position_waves = (
        _wave(motion, ((0.05, 0.12), (0.02, 0.05), (0.08, 0.2)), period=(25.0, 60.0)),
        _wave(motion, ((0.005, 0.015), (0.005, 0.015), (0.005, 0.015)), period=(6.0, 14.0)),
    )
    angle_waves = (
        _wave(motion, ((0.03, 0.08), (0.015, 0.04), (0.005, 0.02)), period=(30.0, 70.0)),
        _wave(motion, ((0.002, 0.006), (0.002, 0.006), 0.002), period=(5.0, 12.0)),
    )
    return Trajectory(
        position=(0.0, 0.0, 0.0),
        velocity=(0.0, 0.0, 0.0),
        position_waves=position_waves,
        angles=(motion.uniform(-0.1, 0.1), motion.uniform(-0.26, -0.12), 0.0),
        angle_waves=angle_waves,
    )


def _wave(
    motion: _Draw, amplitude: tuple[tuple[float, float] | float, ...], period: tuple[float, float]
) -> Wave:
    """A sinusoid with amplitudes drawn from ranges (or fixed), a period in frames and a phase drawn."""
    x, y, z = (motion.uniform(*a) if isinstance(a, tuple) else a for a in amplitude)
    return Wave((x, y, z), 1.0 / motion.uniform(*period), motion.angle())
