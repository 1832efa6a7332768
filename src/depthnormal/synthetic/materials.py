"""Surface materials and lights: the descriptions a scene is drawn with.

A :class:`Material` is a procedural texture as a function of a surface's own coordinates
(see :mod:`depthnormal.synthetic.textures` for the formula and its filtering); a
:class:`Lighting` is ambient light plus white directional lights fixed in the world
frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: Pattern names, in the order of their integer codes.
PATTERNS: tuple[str, ...] = ("none", "stripes", "checks", "grid")

Color = tuple[float, float, float]


@dataclass(frozen=True)
class Material:
    """A procedural texture (the formula is in :mod:`depthnormal.synthetic.textures`).

    Attributes:
        color: base RGB in ``[0, 1]``.
        accent: pattern RGB, where the pattern ``m`` is 1.
        pattern: ``"none"``, ``"stripes"``, ``"checks"`` or ``"grid"``.
        frequency: wave 1 frequency ``(f_s, f_t)`` in cycles per metre.
        duty: fraction of wave 1's period that is "on", in ``[0, 1)``; 0 turns the wave off.
        phase: wave 1 phase in cycles.
        frequency_2: wave 2 frequency (``checks`` and ``grid``).
        duty_2: wave 2 duty.
        phase_2: wave 2 phase in cycles.
        warp: ``(A_w, f_w)``: wave 1's phase gains ``A_w sin(2 pi f_w s)`` cycles.
        noise: value-noise amplitude ``A_n`` (relative brightness).
        noise_frequency: lowest noise octave, cycles per metre.
        grain: sinusoidal grain amplitude ``A_g``.
        grain_frequency: grain frequency ``g`` in cycles per metre.
        gradient: brightness change per metre along ``(s, t)``.
        unlit: show the albedo without shading.
        seed: picks the surface's offsets into the noise lattice (different per face and octave).

    Example:
        >>> import torch
        >>> from depthnormal.synthetic.textures import MaterialTable, albedo
        >>> windows = Material((0.8, 0.75, 0.6), accent=(0.15, 0.17, 0.2), pattern="grid",
        ...                    frequency=(1 / 3.0, 0.0), duty=0.4, frequency_2=(0.0, 1 / 3.2), duty_2=0.5)
        >>> uv = torch.tensor([[0.5, 0.5], [2.0, 0.5]])  # inside a window, between windows
        >>> table = MaterialTable.from_materials([windows])
        >>> first = torch.zeros(2, dtype=torch.int64)
        >>> albedo(table, first, first, uv, torch.zeros(2))[:, 0]  # red: glass, then wall (with noise)
        tensor([0.1480, 0.7944])
    """

    color: Color
    accent: Color = (0.0, 0.0, 0.0)
    pattern: str = "none"
    frequency: tuple[float, float] = (1.0, 0.0)
    duty: float = 0.5
    phase: float = 0.0
    frequency_2: tuple[float, float] = (0.0, 1.0)
    duty_2: float = 0.5
    phase_2: float = 0.0
    warp: tuple[float, float] = (0.0, 0.0)
    noise: float = 0.05
    noise_frequency: float = 1.0
    grain: float = 0.0
    grain_frequency: tuple[float, float] = (0.0, 0.0)
    gradient: tuple[float, float] = (0.0, 0.0)
    unlit: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        if self.pattern not in PATTERNS:
            raise ValueError(f"pattern must be one of {list(PATTERNS)}, got {self.pattern!r}")
        for name in ("color", "accent"):
            c = getattr(self, name)
            if len(c) != 3 or not all(0.0 <= v <= 1.0 for v in c):
                raise ValueError(f"{name} must be an RGB triple in [0, 1], got {c!r}")
        for name in ("duty", "duty_2"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"{name} must lie in [0, 1), got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Lighting:
    """Fixed white directional lights in the world frame plus ambient light.

    Attributes:
        ambient: ambient term.
        directions: unit vectors towards the lights (normalized on use).
        intensities: one per light.

    Example:
        >>> import torch
        >>> from depthnormal.synthetic.textures import shade
        >>> sun = Lighting(ambient=0.4, directions=((0.0, -1.0, 0.0),), intensities=(0.6,))  # from above
        >>> shade(torch.full((1, 3), 0.5), torch.tensor([[0.0, -1.0, 0.0]]), sun).tolist()  # a floor
        [[0.5, 0.5, 0.5]]
    """

    ambient: float = 0.4
    directions: tuple[tuple[float, float, float], ...] = field(default=((0.3, -0.9, -0.3),))
    intensities: tuple[float, ...] = (0.6,)

    def __post_init__(self) -> None:
        if len(self.directions) != len(self.intensities):
            raise ValueError(
                f"directions and intensities must have the same length, got "
                f"{len(self.directions)} and {len(self.intensities)}"
            )
