r"""Analytic shapes and their packed tensor table.

Four kinds of shape live in one world frame:

* :class:`Plane` -- the infinite plane :math:`\{X : n \cdot X = o\}` (seen from both sides);
* :class:`Box` -- a box with center :math:`c`, half sizes :math:`e` and a rotation
  :math:`R` (world from box frame; identity for an axis-aligned box). A ray that starts
  inside a box meets its far side, so a box also serves as a closed room;
* :class:`Sphere` -- center and radius;
* :class:`Cylinder` -- a capped cylinder around the box-frame y axis, with center,
  radius, half height and rotation (identity: a vertical cylinder in a y-down world).

:meth:`Primitives.from_shapes` packs a list of shapes into tensors grouped by kind; the
*primitive id* of a shape is its index in that list.

Conventions:
    Every surface point has a face index and two surface coordinates ``(s, t)`` in
    metres that are fixed to the surface (they move with it, so textures do too):

    * plane: face 0; ``s = X . a_s``, ``t = X . a_t`` with in-plane axes ``a_s``, ``a_t``;
    * box: face ``2 k`` for the ``+k`` side and ``2 k + 1`` for the ``-k`` side of box
      axis ``k`` (x, y, z = 0, 1, 2); the coordinates are the two other box-frame
      coordinates measured from the box corner: ``(z, y)`` on x faces, ``(x, z)`` on y
      faces, ``(x, y)`` on z faces (y, the vertical in the scenes, is always ``t`` on
      the side faces);
    * sphere: face 0; ``s = r atan2(x, z)``, ``t = r asin(y / r)`` (box frame = world axes);
    * cylinder: face 0 is the curved side with ``s = r atan2(x, z)``, ``t = y + h``;
      faces 1 (``y = -h``) and 2 (``y = +h``) are the caps with ``(x + r, z + r)``.

    Planes, box faces and cylinder caps are planar surfaces; spheres and cylinder sides
    are not (:func:`depthnormal.synthetic.raycast.is_planar_face`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import torch
from torch import Tensor

KIND_PLANE, KIND_BOX, KIND_SPHERE, KIND_CYLINDER = 0, 1, 2, 3

Vector = Sequence[float]
#: A rotation: nested rows, or a ``(3, 3)`` tensor.
Matrix = Sequence[Sequence[float]] | Tensor


@dataclass(frozen=True)
class Plane:
    """An infinite plane ``normal . X = offset``.

    Attributes:
        normal: a normal (normalized on build); it also picks the orientation of
            the texture axes.
        offset: signed distance along the unit normal.
        s_axis: in-plane texture axis ``a_s`` (projected into the plane and
            normalized); ``None`` picks one. ``a_t = n x a_s``.

    Example:
        >>> from depthnormal.synthetic import Plane, Primitives
        >>> ground = Plane((0.0, -1.0, 0.0), -1.5, s_axis=(1.0, 0.0, 0.0))  # y = 1.5, below the camera
        >>> Primitives.from_shapes([ground]).plane_axes[0].tolist()  # a_s = x, a_t = z
        [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """

    normal: Vector
    offset: float
    s_axis: Vector | None = None


@dataclass(frozen=True)
class Box:
    """A box; with ``rotation=None`` it is axis-aligned.

    A ray from inside meets the far side, so a box seen from inside is a closed room.

    Attributes:
        center: world center.
        half_size: half extents along the box axes, all positive.
        rotation: world-from-box rotation (its columns are the box axes in the world).

    Example:
        >>> from depthnormal.geometry import euler_to_rotation_matrix
        >>> from depthnormal.synthetic import Box, Primitives
        >>> yaw = euler_to_rotation_matrix(torch.tensor([0.0, 0.2, 0.0], dtype=torch.float64))
        >>> car = Box((2.0, 1.0, 8.0), (0.9, 0.35, 2.2), yaw)
        >>> Primitives.from_shapes([car]).box_aligned.tolist()
        [False]
    """

    center: Vector
    half_size: Vector
    rotation: Matrix | None = None


@dataclass(frozen=True)
class Sphere:
    """A sphere.

    Attributes:
        center: world center.
        radius: positive radius.

    Example:
        >>> from depthnormal.synthetic import Primitives, Sphere
        >>> Primitives.from_shapes([Sphere((0.0, 0.0, 5.0), 1.0)]).sphere_radius.tolist()
        [1.0]
    """

    center: Vector
    radius: float


@dataclass(frozen=True)
class Cylinder:
    """A capped cylinder around its box-frame y axis.

    Attributes:
        center: world center (middle of the axis).
        radius: positive radius.
        half_height: half the length of the axis.
        rotation: world-from-cylinder rotation; ``None`` keeps the axis along world y.

    Example:
        >>> from depthnormal.synthetic import Cylinder, Primitives
        >>> pole = Cylinder((1.0, -1.0, 6.0), 0.1, 2.5)  # vertical, 5 m tall
        >>> Primitives.from_shapes([pole]).bounding_boxes()[3].tolist()
        [[0.1, 2.5, 0.1]]
    """

    center: Vector
    radius: float
    half_height: float
    rotation: Matrix | None = None


Shape = Plane | Box | Sphere | Cylinder


def _unit(v: Tensor) -> Tensor:
    return v / v.norm(dim=-1, keepdim=True)


@dataclass(frozen=True)
class Primitives:
    """A set of primitives as tensors, grouped by kind; ids follow the input order.

    Attributes:
        kind: ``(P,)`` int64, ``KIND_PLANE``, ``KIND_BOX``, ``KIND_SPHERE`` or ``KIND_CYLINDER``.
        index: ``(P,)`` int64, position of each primitive within the tensors of its kind.
        plane_ids: ``(Np,)`` global ids of the planes (likewise ``box_ids`` etc.).
        box_ids: ``(Nb,)``.
        sphere_ids: ``(Ns,)``.
        cylinder_ids: ``(Nc,)``.
        plane_normal: ``(Np, 3)`` unit normals.
        plane_offset: ``(Np,)``.
        plane_axes: ``(Np, 2, 3)`` texture axes ``a_s``, ``a_t``.
        box_center: ``(Nb, 3)``.
        box_rotation: ``(Nb, 3, 3)`` world from box.
        box_half_size: ``(Nb, 3)``.
        box_aligned: ``(Nb,)`` bool, the rotation is the identity.
        sphere_center: ``(Ns, 3)``.
        sphere_radius: ``(Ns,)``.
        cylinder_center: ``(Nc, 3)``.
        cylinder_rotation: ``(Nc, 3, 3)`` world from cylinder.
        cylinder_radius: ``(Nc,)``.
        cylinder_half_height: ``(Nc,)``.

    Example:
        >>> from depthnormal.synthetic import Box, Primitives, Sphere
        >>> prims = Primitives.from_shapes([Sphere((0, 0, 5), 1.0), Box((0, 0, 9), (1, 1, 1))])
        >>> len(prims), prims.kind.tolist(), prims.index.tolist()
        (2, [2, 1], [0, 0])
    """

    kind: Tensor
    index: Tensor
    plane_ids: Tensor
    box_ids: Tensor
    sphere_ids: Tensor
    cylinder_ids: Tensor
    plane_normal: Tensor
    plane_offset: Tensor
    plane_axes: Tensor
    box_center: Tensor
    box_rotation: Tensor
    box_half_size: Tensor
    box_aligned: Tensor
    sphere_center: Tensor
    sphere_radius: Tensor
    cylinder_center: Tensor
    cylinder_rotation: Tensor
    cylinder_radius: Tensor
    cylinder_half_height: Tensor

    @staticmethod
    def from_shapes(shapes: Sequence[Shape], dtype: torch.dtype = torch.float64) -> Primitives:
        """Build the tensors of ``shapes``; primitive ``i`` is ``shapes[i]``.

        Args:
            shapes: :class:`Plane`, :class:`Box`, :class:`Sphere` and :class:`Cylinder` objects.
            dtype: floating dtype of the tensors (on the CPU; see :meth:`to`).

        Returns:
            The primitive set.

        Raises:
            ValueError: on an empty list, non-positive sizes or a zero plane normal.
            TypeError: on an unknown shape.

        Example:
            >>> prims = Primitives.from_shapes([Plane((0, -1, 0), -1.5), Sphere((0, 0, 5), 1.0)])
            >>> prims.kind.tolist(), prims.sphere_ids.tolist()
            ([0, 2], [1])
        """
        if len(shapes) == 0:
            raise ValueError("shapes must not be empty")
        kinds, index = [], []
        groups: dict[int, list[Shape]] = {KIND_PLANE: [], KIND_BOX: [], KIND_SPHERE: [], KIND_CYLINDER: []}
        kind_of = {Plane: KIND_PLANE, Box: KIND_BOX, Sphere: KIND_SPHERE, Cylinder: KIND_CYLINDER}
        for i, shape in enumerate(shapes):
            k = kind_of.get(type(shape))
            if k is None:
                raise TypeError(
                    f"shapes[{i}] must be a Plane, Box, Sphere or Cylinder, got {type(shape).__name__}"
                )
            kinds.append(k)
            index.append(len(groups[k]))
            groups[k].append(shape)
            _check_shape(shape, f"shapes[{i}]")
        kind = torch.tensor(kinds, dtype=torch.int64)
        ids = {k: torch.nonzero(kind == k).flatten() for k in groups}

        def vec(values: list, width: int) -> Tensor:
            return torch.tensor(values, dtype=dtype).reshape(-1, width)

        def rot(values: list) -> Tensor:
            eye = torch.eye(3, dtype=dtype)
            rows = [torch.as_tensor(r, dtype=dtype) if r is not None else eye for r in values]
            return torch.stack(rows) if rows else torch.zeros(0, 3, 3, dtype=dtype)

        planes = groups[KIND_PLANE]
        normal = _unit(vec([p.normal for p in planes], 3))
        axes = []
        for p, n in zip(planes, normal, strict=True):
            s = torch.tensor(p.s_axis, dtype=dtype) if p.s_axis is not None else _default_axis(n)
            s = _unit(s - (s @ n) * n)
            axes.append(torch.stack([s, torch.linalg.cross(n, s)]))
        boxes, spheres, cylinders = groups[KIND_BOX], groups[KIND_SPHERE], groups[KIND_CYLINDER]
        return Primitives(
            kind=kind,
            index=torch.tensor(index, dtype=torch.int64),
            plane_ids=ids[KIND_PLANE],
            box_ids=ids[KIND_BOX],
            sphere_ids=ids[KIND_SPHERE],
            cylinder_ids=ids[KIND_CYLINDER],
            plane_normal=normal,
            plane_offset=torch.tensor([p.offset for p in planes], dtype=dtype),
            plane_axes=torch.stack(axes) if axes else torch.zeros(0, 2, 3, dtype=dtype),
            box_center=vec([b.center for b in boxes], 3),
            box_rotation=rot([b.rotation for b in boxes]),
            box_half_size=vec([b.half_size for b in boxes], 3),
            box_aligned=torch.tensor([b.rotation is None for b in boxes], dtype=torch.bool),
            sphere_center=vec([s.center for s in spheres], 3),
            sphere_radius=torch.tensor([s.radius for s in spheres], dtype=dtype),
            cylinder_center=vec([c.center for c in cylinders], 3),
            cylinder_rotation=rot([c.rotation for c in cylinders]),
            cylinder_radius=torch.tensor([c.radius for c in cylinders], dtype=dtype),
            cylinder_half_height=torch.tensor([c.half_height for c in cylinders], dtype=dtype),
        )

    def __len__(self) -> int:
        return int(self.kind.numel())

    @property
    def dtype(self) -> torch.dtype:
        """The floating dtype of the geometry."""
        return self.plane_offset.dtype

    @property
    def device(self) -> torch.device:
        """The device of the tensors."""
        return self.kind.device

    def to(self, dtype: torch.dtype | None = None, device: torch.device | str | None = None) -> Primitives:
        """A copy with floating tensors in ``dtype`` and everything on ``device``.

        Args:
            dtype: floating dtype, default unchanged.
            device: device, default unchanged.

        Returns:
            The converted set.

        Example:
            >>> Primitives.from_shapes([Sphere((0, 0, 5), 1.0)]).to(torch.float32).sphere_radius.dtype
            torch.float32
        """
        out = {}
        for f in fields(self):
            x: Tensor = getattr(self, f.name)
            out[f.name] = x.to(device=device, dtype=dtype if x.dtype.is_floating_point else None)
        return Primitives(**out)

    def bounding_boxes(self) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Oriented boxes that enclose every bounded primitive.

        Returns:
            ``(ids, center (Q, 3), rotation (Q, 3, 3), half_size (Q, 3))`` for the ``Q``
            bounded primitives (boxes, then spheres, then cylinders); planes are unbounded
            and left out.

        Example:
            >>> ids, c, R, e = Primitives.from_shapes([Sphere((0, 0, 5), 2.0)]).bounding_boxes()
            >>> ids.tolist(), e.tolist()
            ([0], [[2.0, 2.0, 2.0]])
        """
        groups = (
            (KIND_BOX, self.box_ids),
            (KIND_SPHERE, self.sphere_ids),
            (KIND_CYLINDER, self.cylinder_ids),
        )
        parts = [_bounds(self, kind, self.index.index_select(0, ids)) for kind, ids in groups]
        center, rotation, half = (torch.cat(p) for p in zip(*parts, strict=True))
        return torch.cat([ids for _, ids in groups]), center, rotation, half


def _bounds(primitives: Primitives, kind: int, local: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Oriented bounding boxes ``(center, rotation, half_size)`` of primitives of one bounded kind."""
    if kind == KIND_BOX:
        return (
            primitives.box_center.index_select(0, local),
            primitives.box_rotation.index_select(0, local),
            primitives.box_half_size.index_select(0, local),
        )
    if kind == KIND_SPHERE:
        c = primitives.sphere_center.index_select(0, local)
        eye = torch.eye(3, dtype=c.dtype, device=c.device).expand(len(c), 3, 3)
        return c, eye, primitives.sphere_radius.index_select(0, local)[:, None].expand(-1, 3)
    r = primitives.cylinder_radius.index_select(0, local)
    h = primitives.cylinder_half_height.index_select(0, local)
    return (
        primitives.cylinder_center.index_select(0, local),
        primitives.cylinder_rotation.index_select(0, local),
        torch.stack([r, h, r], dim=-1),
    )


def _default_axis(n: Tensor) -> Tensor:
    """A unit vector not parallel to ``n``: the world axis least aligned with it."""
    e = torch.zeros_like(n)
    e[int(n.abs().argmin())] = 1.0
    return e


def _check_shape(shape: Shape, name: str) -> None:
    def positive(value: float, what: str) -> None:
        if not (value > 0 and math.isfinite(value)):
            raise ValueError(f"{name}.{what} must be positive and finite, got {value!r}")

    if isinstance(shape, Plane):
        if not any(abs(v) > 0 for v in shape.normal) or len(shape.normal) != 3:
            raise ValueError(f"{name}.normal must be a non-zero 3-vector, got {shape.normal!r}")
        return
    if isinstance(shape, Sphere):
        positive(shape.radius, "radius")
        return
    if isinstance(shape, Box):
        for v in shape.half_size:
            positive(v, "half_size")
    else:
        positive(shape.radius, "radius")
        positive(shape.half_height, "half_height")
    if shape.rotation is not None and torch.as_tensor(shape.rotation).shape != (3, 3):
        raise ValueError(f"{name}.rotation must be 3x3, got {shape.rotation!r}")
