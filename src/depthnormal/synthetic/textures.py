r"""Procedural textures fixed to surfaces, and Lambertian shading with fixed lights.

A :class:`~depthnormal.synthetic.Material` describes a texture as a function of a
surface's own coordinates ``(s, t)`` in metres (see :mod:`depthnormal.synthetic.shapes`);
:class:`MaterialTable` packs the materials of a scene into tensors. A texture moves
with its surface and two frames of a static scene see the same color at the same
surface point. The albedo at a point is

.. math::

    a = \big((1 - m)\,c_{\text{base}} + m\,c_{\text{accent}}\big)\,
        \big(1 + A_n\,\nu(s, t) + A_g \sin 2\pi (g \cdot (s, t)) + \gamma \cdot (s, t)\big),

clamped to ``[0, 1]``, where

* ``m`` is a sharp pattern (color edges that are *not* depth edges): ``stripes`` (a
  square wave ``w_1``), ``checks`` (``w_1`` xor ``w_2``) or ``grid`` (``w_1`` and
  ``w_2``: windows, tiles, posters, lane markings). A square wave is
  ``frac(f . (s, t) + phase + A_w sin(2 pi f_w s)) < duty``; the optional warp bends
  stripes into wood grain or a hilly horizon;
* :math:`\nu \in [-1, 1]` is value noise at three scales (``f``, ``2.7 f``, ``7.3 f``
  lattice cells per metre, weights 0.5, 0.3, 0.2) with smoothstep interpolation,
  read from one fixed periodic 256 x 256 random lattice per octave at an offset that
  each surface (primitive seed and face) draws;
* a sinusoidal grain and a linear brightness gradient.

A small ``noise`` and no pattern give a nearly uniform, *low-texture* surface.

**Anti-aliasing.** Every component is filtered by the pixel footprint ``w`` (the size
of a pixel on the surface, in metres): square-wave edges are ramps 1.5 footprints
wide, and components whose period falls below about two footprints fade to their
mean. Without it distant stripes alias, and the same surface point would get
different colors in neighboring frames.

**Shading** (:func:`shade`) is Lambertian and view-independent:
``rgb = albedo * (ambient + sum_l I_l max(0, n . l_l))`` with white directional lights
fixed in the world frame (``l`` points towards the light), clamped to ``[0, 1]``;
*unlit* materials (sky, distant backdrop) show their albedo. The normal used is the
one facing the camera, which is a fixed side of each surface because the camera never
crosses a surface in the scene families.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal.synthetic.draws import _splitmix64
from depthnormal.synthetic.materials import PATTERNS, Lighting, Material

_OCTAVES = ((1.0, 0.5), (2.7, 0.3), (7.3, 0.2))


@dataclass(frozen=True)
class MaterialTable:
    """Materials of all primitives as one ``(P, F)`` parameter table.

    Attributes:
        params: ``(F, P)`` floating parameters, one column per primitive (rows private to
            this module; stored transposed so that gathering them gives contiguous rows).
        pattern: ``(P,)`` int64 pattern codes (index into :data:`PATTERNS`).
        offsets: ``(P, 8, 3, 2)`` noise-lattice offsets per face and octave, from the seeds.
        unlit: ``(P,)`` bool.

    Example:
        >>> from depthnormal.synthetic import Material
        >>> sky = Material((0.2, 0.6, 0.9), unlit=True)
        >>> table = MaterialTable.from_materials([Material((0.5, 0.5, 0.5)), sky])
        >>> table.unlit.tolist(), table.offsets.shape
        ([False, True], torch.Size([2, 8, 3, 2]))
    """

    params: Tensor
    pattern: Tensor
    offsets: Tensor
    unlit: Tensor

    @staticmethod
    def from_materials(materials: Sequence[Material], dtype: torch.dtype = torch.float64) -> MaterialTable:
        """Stack materials; row ``i`` belongs to primitive ``i``.

        Args:
            materials: one per primitive.
            dtype: floating dtype of ``params``.

        Returns:
            The table.

        Example:
            >>> from depthnormal.synthetic import Material
            >>> MaterialTable.from_materials([Material((0.5, 0.5, 0.5))]).params.shape
            torch.Size([29, 1])
        """
        # Pattern m = c1 w1 + c2 w2 + c12 w1 w2 (a wave with duty 0 is off): none, stripes, checks (xor),
        # grid (and).
        mix = {"none": (0, 0, 0), "stripes": (1, 0, 0), "checks": (1, 1, -2), "grid": (0, 0, 1)}
        rows = []
        for m in materials:
            on1, on2 = float(m.duty > 0), float(m.duty_2 > 0)
            c1, c2, c12 = mix[m.pattern]
            rows.append(
                [
                    *m.color,
                    *(a - c for a, c in zip(m.accent, m.color, strict=True)),
                    *m.frequency,
                    m.duty,
                    m.phase,
                    *m.frequency_2,
                    m.duty_2,
                    m.phase_2,
                    *m.warp,
                    m.noise,
                    m.noise_frequency,
                    m.grain,
                    *m.grain_frequency,
                    *m.gradient,
                    math.hypot(*m.frequency),
                    math.hypot(*m.frequency_2),
                    math.hypot(*m.grain_frequency),
                    c1 * on1,
                    c2 * on2,
                    c12 * on1 * on2,
                ]
            )
        params = torch.tensor(rows, dtype=dtype).T.contiguous()
        return MaterialTable(
            params=params,
            pattern=torch.tensor([PATTERNS.index(m.pattern) for m in materials], dtype=torch.int64),
            offsets=_noise_offsets([m.seed for m in materials]).to(dtype),
            unlit=torch.tensor([m.unlit for m in materials], dtype=torch.bool),
        )

    def to(self, dtype: torch.dtype | None = None, device: torch.device | str | None = None) -> MaterialTable:
        """A copy with the floating tables in ``dtype`` and everything on ``device``.

        Args:
            dtype: floating dtype of ``params`` and ``offsets``; ``None`` keeps it.
            device: device; ``None`` keeps it.

        Returns:
            The converted table.

        Example:
            >>> from depthnormal.synthetic import Material
            >>> t = MaterialTable.from_materials([Material((0.5, 0.5, 0.5))]).to(torch.float32)
            >>> t.params.dtype
            torch.float32
        """
        return MaterialTable(
            self.params.to(device=device, dtype=dtype),
            self.pattern.to(device),
            self.offsets.to(device=device, dtype=dtype),
            self.unlit.to(device),
        )


_LATTICE = 256
_LATTICE_SEED = 20180201
_lattice_cache: dict[tuple[torch.dtype, torch.device], Tensor] = {}


def _lattice(dtype: torch.dtype, device: torch.device) -> Tensor:
    """The noise lattice: ``(3, 1, 257, 257)`` uniform values, periodic (last row/column = first).

    One fixed table for every scene (drawn once from a fixed seed); scenes differ through
    per-surface offsets into it. Cached per dtype and device.
    """
    key = (dtype, device)
    if key not in _lattice_cache:
        g = torch.Generator().manual_seed(_LATTICE_SEED)
        values = torch.rand(len(_OCTAVES), 1, _LATTICE, _LATTICE, generator=g, dtype=torch.float64)
        values = torch.cat([values, values[:, :, :1]], dim=2)
        values = torch.cat([values, values[:, :, :, :1]], dim=3)
        _lattice_cache[key] = values.to(dtype=dtype, device=device)
    return _lattice_cache[key]


def _noise_offsets(seeds: Sequence[int]) -> Tensor:
    """Lattice offsets ``(P, 8, len(_OCTAVES), 2)`` in ``[0, 256)`` per primitive seed, face and octave.

    Draw ``k`` of a seed is the SplitMix64 output ``mix(seed + (k + 1) * golden)``, in uint64
    arithmetic (wrapping, as the generator is defined).
    """
    count = 8 * len(_OCTAVES) * 2
    base = np.array([s & 0xFFFFFFFFFFFFFFFF for s in seeds], dtype=np.uint64)[:, None]
    steps = np.arange(count, dtype=np.uint64)[None] * np.uint64(0x9E3779B97F4A7C15)
    z = _splitmix64(base + steps)
    values = (z >> np.uint64(40)).astype(np.float64) / 2**24 * _LATTICE
    return torch.from_numpy(values).reshape(len(seeds), 8, len(_OCTAVES), 2)


def _smooth_lattice_coordinate(x: Tensor) -> Tensor:
    """Warp ``x`` so that bilinear lattice sampling becomes smoothstep interpolation, then wrap."""
    cell = torch.floor(x)
    f = x - cell
    x = cell + f * f * (3 - 2 * f)
    return x - torch.floor(x / _LATTICE) * _LATTICE


def _value_noise(s: Tensor, t: Tensor, frequency: Tensor, offsets: Tensor) -> Tensor:
    """Value noise in ``[0, 1]`` of every octave, ``(O, N)``, at ``frequency * scale`` cycles/m.

    Args:
        s: ``(N,)`` surface coordinate.
        t: ``(N,)`` surface coordinate.
        frequency: ``(O, N)`` lattice cells per metre per octave.
        offsets: ``(N, O, 2)`` lattice offsets.
    """
    x = _smooth_lattice_coordinate(s[None] * frequency + offsets[:, :, 0].T)
    y = _smooth_lattice_coordinate(t[None] * frequency + offsets[:, :, 1].T)
    grid = torch.stack([x, y], dim=-1)[:, None] * (2.0 / _LATTICE) - 1.0  # (O, 1, N, 2)
    lattice = _lattice(s.dtype, s.device)
    return F.grid_sample(lattice, grid, mode="bilinear", padding_mode="border", align_corners=True)[:, 0, 0]


def _square_wave(phase: Tensor, duty: Tensor, cycles_per_footprint: Tensor) -> Tensor:
    """Filtered ``frac(phase) < duty``: edges ramp over 1.5 footprints, fades to ``duty`` when fine.

    Branch-free: with ``x = frac(phase)``, the signed distance (cycles) to the nearer edge is
    ``min(x, duty - x)`` inside and ``max(duty - x, x - 1)`` outside, and the second is never
    smaller than the first.
    """
    x = phase - torch.floor(phase)
    inner = torch.minimum(x, duty - x)
    outer = torch.maximum(duty - x, x - 1)
    inside = torch.sign(duty - x).clamp_min(0)  # 1 where x < duty, else 0 (cheaper than a bool cast)
    dist = outer - inside * (outer - inner)
    w = cycles_per_footprint.clamp_min(1e-9)
    soft = (0.5 + dist / (1.5 * w)).clamp(0, 1)
    fade = (2 * w - 0.5).clamp(0, 1)
    return soft + fade * (duty - soft)


def albedo(table: MaterialTable, primitive: Tensor, face: Tensor, uv: Tensor, footprint: Tensor) -> Tensor:
    """Albedo of surface points.

    Args:
        table: the materials.
        primitive: ``(N,)`` int64 primitive ids.
        face: ``(N,)`` int64 face indices (vary the noise per face).
        uv: ``(N, 2)`` surface coordinates in metres.
        footprint: ``(N,)`` pixel size on the surface in metres (0 = unfiltered).

    Returns:
        ``(N, 3)`` RGB in ``[0, 1]`` in the dtype of ``uv``.

    Example:
        >>> from depthnormal.synthetic import Material
        >>> table = MaterialTable.from_materials([Material((0.2, 0.4, 0.6), noise=0.0)])
        >>> albedo(table, torch.tensor([0]), torch.tensor([0]), torch.zeros(1, 2), torch.zeros(1))
        tensor([[0.2000, 0.4000, 0.6000]])
    """
    p = table.params.index_select(1, primitive).to(uv.dtype)  # (F, N)
    s, t = uv.T.contiguous()
    fp = footprint.to(uv.dtype)
    two_pi = 2 * math.pi
    warp = p[14] * torch.sin(two_pi * p[15] * s)
    w1 = _square_wave(p[6] * s + p[7] * t + p[9] + warp, p[8], fp * p[23])
    w2 = _square_wave(p[10] * s + p[11] * t + p[13], p[12], fp * p[24])
    m = p[26] * w1 + p[27] * w2 + p[28] * (w1 * w2)

    scales = torch.tensor([o[0] for o in _OCTAVES], dtype=uv.dtype, device=uv.device)[:, None]
    weights = torch.tensor([o[1] for o in _OCTAVES], dtype=uv.dtype, device=uv.device)[:, None]
    frequency = p[17][None] * scales  # (O, N)
    offsets = table.offsets.reshape(-1, len(_OCTAVES), 2).index_select(0, primitive * 8 + face).to(uv.dtype)
    octaves = _value_noise(s, t, frequency, offsets)
    nu = (weights * torch.exp(-((2 * fp[None] * frequency) ** 2)) * (2 * octaves - 1)).sum(0)
    grain = p[18] * torch.exp(-((2 * fp * p[25]) ** 2)) * torch.sin(two_pi * (p[19] * s + p[20] * t))
    brightness = 1 + p[16] * nu + grain + p[21] * s + p[22] * t
    color = p[0:3] + m * p[3:6]
    return (color * brightness).clamp(0, 1).T


def shade(albedo_rgb: Tensor, normal: Tensor, lighting: Lighting, unlit: Tensor | None = None) -> Tensor:
    """Lambertian shading with fixed directional lights, clamped to ``[0, 1]``.

    Args:
        albedo_rgb: ``(N, 3)``.
        normal: ``(N, 3)`` unit world normals (the side the camera sees).
        lighting: ambient and lights.
        unlit: ``(N,)`` bool, pixels that show their albedo unshaded.

    Returns:
        ``(N, 3)`` RGB in ``[0, 1]``.

    Example:
        >>> from depthnormal.synthetic import Lighting
        >>> light = Lighting(ambient=0.5, directions=((0.0, -1.0, 0.0),), intensities=(0.5,))
        >>> shade(torch.full((1, 3), 0.8), torch.tensor([[0.0, -1.0, 0.0]]), light)
        tensor([[0.8000, 0.8000, 0.8000]])
    """
    dirs = torch.tensor(lighting.directions, dtype=normal.dtype, device=normal.device).reshape(-1, 3)
    dirs = dirs / dirs.norm(dim=-1, keepdim=True)
    power = torch.tensor(lighting.intensities, dtype=normal.dtype, device=normal.device)
    light = lighting.ambient + ((normal @ dirs.T).clamp_min(0) * power).sum(-1)
    if unlit is not None:
        light = torch.where(unlit, torch.ones_like(light), light)
    return (albedo_rgb * light[:, None]).clamp(0, 1)
