"""Colors and material recipes of the scene families (drawn from a scene's random stream)."""

from __future__ import annotations

from depthnormal.synthetic.draws import _Draw
from depthnormal.synthetic.materials import Color, Material


def _palette(table: str) -> tuple[Color, ...]:
    """RGB colors from ``"r g b, r g b, ..."``; a scene draws them by position."""
    return tuple((float(r), float(g), float(b)) for r, g, b in (rgb.split() for rgb in table.split(",")))


# Sandstone, brick, concrete, cream, slate, salmon, sage.
_FACADE_COLORS = _palette(
    "0.78 0.72 0.62, 0.62 0.33 0.25, 0.56 0.57 0.6, 0.86 0.8 0.66, "
    "0.46 0.52 0.62, 0.8 0.62 0.56, 0.7 0.74 0.66"
)
_GLASS = _palette("0.14 0.17 0.22, 0.26 0.31 0.36, 0.2 0.22 0.2")
# Red, blue, white, black, silver, yellow, green.
_CAR_COLORS = _palette(
    "0.72 0.1 0.1, 0.15 0.25 0.62, 0.9 0.9 0.9, 0.1 0.1 0.11, 0.66 0.68 0.71, 0.86 0.7 0.15, 0.2 0.45 0.25"
)
_PAINT = _palette("0.85 0.83 0.78, 0.72 0.8 0.78, 0.86 0.76 0.62, 0.7 0.74 0.84, 0.9 0.88 0.86")
_WOOD = _palette("0.55 0.38 0.22, 0.68 0.52 0.34, 0.4 0.27 0.17")
_FABRIC = _palette("0.3 0.35 0.5, 0.55 0.25 0.22, 0.35 0.45 0.32, 0.5 0.48 0.45")


def _checks(
    draw: _Draw,
    color: Color,
    accent: Color,
    cell: tuple[float, float],
    noise: float,
    noise_frequency: float,
    duty: float = 0.5,
) -> Material:
    """A checkerboard whose cell sizes along ``s`` and ``t`` (metres) are drawn from the range ``cell``."""
    return Material(
        color,
        accent=accent,
        pattern="checks",
        frequency=(1.0 / draw.uniform(*cell), 0.0),
        frequency_2=(0.0, 1.0 / draw.uniform(*cell)),
        duty=duty,
        duty_2=duty,
        noise=noise,
        noise_frequency=noise_frequency,
        seed=draw.seed(),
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
