r"""A static scene with its camera path, and the builder the scene families share.

Conventions:
    **World frame.** y points down (gravity), and the first camera of a trajectory sits
    near the origin looking along +z, so the world is the OpenCV camera frame of a level
    camera at the start: x right, y down, z forward. Lights are fixed in this frame.
    Primitive ``i`` of a scene has material ``i`` and name ``names[i]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

from depthnormal.geometry import euler_to_rotation_matrix
from depthnormal.synthetic.materials import Lighting, Material
from depthnormal.synthetic.shapes import Primitives, Shape
from depthnormal.synthetic.textures import MaterialTable
from depthnormal.synthetic.trajectory import Trajectory

#: The scene families (see :func:`depthnormal.synthetic.make_scene`).
FAMILIES: tuple[str, ...] = ("street", "room")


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
        >>> from depthnormal.synthetic import make_scene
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
            >>> from depthnormal.synthetic import make_scene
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
            >>> from depthnormal.synthetic import make_scene
            >>> make_scene("street", 0).ids_named("ground")
            [0]
        """
        return [i for i, n in enumerate(self.names) if n == name]


def _rotation(angles: Sequence[float]) -> Tensor:
    """``R_x R_y R_z`` of ``(r_x, r_y, r_z)`` radians, float64: a yaw is ``(0, yaw, 0)``."""
    return euler_to_rotation_matrix(torch.tensor(angles, dtype=torch.float64))


class _Builder:
    """Collects shapes, their materials and names, in primitive-id order."""

    def __init__(self) -> None:
        self.shapes: list[Shape] = []
        self.materials: list[Material] = []
        self.names: list[str] = []

    def add(self, name: str, shape: Shape, material: Material) -> None:
        self.shapes.append(shape)
        self.materials.append(material)
        self.names.append(name)

    def scene(self, family: str, seed: int, lighting: Lighting, trajectory: Trajectory) -> Scene:
        return Scene(
            family=family,
            seed=seed,
            primitives=Primitives.from_shapes(self.shapes),
            materials=MaterialTable.from_materials(self.materials),
            lighting=lighting,
            trajectory=trajectory,
            names=tuple(self.names),
        )
