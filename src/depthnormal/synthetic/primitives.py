r"""Analytic primitives and vectorised ray intersection.

Four kinds of primitive live in one world frame:

* :class:`Plane` -- the infinite plane :math:`\{X : n \cdot X = o\}` (seen from both sides);
* :class:`Box` -- a box with center :math:`c`, half sizes :math:`e` and a rotation
  :math:`R` (world from box frame; identity for an axis-aligned box). A ray that starts
  inside a box meets its far side, so a box also serves as a closed room;
* :class:`Sphere` -- center and radius;
* :class:`Cylinder` -- a capped cylinder around the box-frame y axis, with center,
  radius, half height and rotation (identity: a vertical cylinder in a y-down world).

A ray is :math:`X(t) = o + t\,d`; the *ray parameter* ``t`` is measured in units of
``|d|``. The renderer uses camera rays :math:`d = R_{cw} K^{-1}[u, v, 1]^T`, whose
camera-frame z is 1, so ``t`` is the z-depth directly.

Every hit reports the primitive id (the index of the shape in the list given to
:meth:`Primitives.from_shapes`), a face index, a unit normal facing the ray origin
(:math:`n \cdot d < 0`), and two surface coordinates ``(s, t)`` in metres that are fixed
to the surface (they move with it, so textures do too). Faces and coordinates:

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
are not (:func:`is_planar_face`).

Intersections are computed for flat lists of (primitive, ray) pairs, so a renderer can
test each primitive only against the rays that may meet it (see
:func:`depthnormal.synthetic.render.render_frame`), and :func:`cast_rays` tests all
pairs: both give bit-identical ray parameters for the same pair.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import torch
from torch import Tensor

from depthnormal._checks import check_floating, check_tensor

__all__ = [
    "KIND_BOX",
    "KIND_CYLINDER",
    "KIND_PLANE",
    "KIND_SPHERE",
    "Box",
    "Cylinder",
    "Plane",
    "Primitives",
    "RayHit",
    "Sphere",
    "cast_rays",
    "intersect",
    "is_planar_face",
    "kind_groups",
    "rotation_about_y",
    "surface_at",
]

KIND_PLANE, KIND_BOX, KIND_SPHERE, KIND_CYLINDER = 0, 1, 2, 3

#: Smallest ray parameter that counts as a hit (metres for camera rays).
T_MIN = 1e-3

Vector = Sequence[float]
Matrix = Sequence[Sequence[float]]


def rotation_about_y(angle: float) -> tuple[tuple[float, float, float], ...]:
    r"""The rotation by ``angle`` radians about the y axis, as nested tuples.

    In the scenes' y-down world a positive angle turns the +z axis towards +x
    (a yaw to the right seen from above).

    Args:
        angle: radians.

    Returns:
        A 3x3 rotation matrix (rows).

    Example:
        >>> R = rotation_about_y(math.pi / 2)
        >>> [round(v, 6) + 0.0 for v in (R[0][2], R[2][0])]
        [1.0, -1.0]
    """
    c, s = math.cos(angle), math.sin(angle)
    return ((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c))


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

    Attributes:
        center: world center.
        half_size: half extents along the box axes, all positive.
        rotation: world-from-box rotation (its columns are the box axes in the world).

    Example:
        >>> car = Box((2.0, 1.0, 8.0), (0.9, 0.35, 2.2), rotation_about_y(0.2))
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
        >>> ahead = torch.tensor([[0.0, 0.0, 1.0]], dtype=torch.float64)
        >>> ball = Primitives.from_shapes([Sphere((0.0, 0.0, 5.0), 1.0)])
        >>> hit = cast_rays(ball, torch.zeros(3).double(), ahead)
        >>> hit.t.tolist(), hit.normal.tolist()
        ([4.0], [[0.0, 0.0, -1.0]])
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
            return torch.tensor(
                [r if r is not None else ((1, 0, 0), (0, 1, 0), (0, 0, 1)) for r in values], dtype=dtype
            ).reshape(-1, 3, 3)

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
        eye = torch.eye(3, dtype=self.dtype, device=self.device).expand(len(self.sphere_ids), 3, 3)
        r, h = self.cylinder_radius, self.cylinder_half_height
        return (
            torch.cat([self.box_ids, self.sphere_ids, self.cylinder_ids]),
            torch.cat([self.box_center, self.sphere_center, self.cylinder_center]),
            torch.cat([self.box_rotation, eye, self.cylinder_rotation]),
            torch.cat(
                [
                    self.box_half_size,
                    self.sphere_radius[:, None].expand(-1, 3),
                    torch.stack([r, h, r], dim=-1),
                ]
            ),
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
    elif isinstance(shape, Box):
        for v in shape.half_size:
            positive(v, "half_size")
    elif isinstance(shape, Sphere):
        positive(shape.radius, "radius")
    else:
        positive(shape.radius, "radius")
        positive(shape.half_height, "half_height")


# ---------------------------------------------------------------------------------------------
# Intersection kernels on flat lists of (primitive, ray) pairs.
#
# Written for torch's CPU kernels: gathers use index_select, per-primitive terms are
# computed once per call and gathered, misses are marked with the finite BIG instead of
# branching with torch.where (several times slower than arithmetic there), and every
# path is elementwise, so a pair gets bit-identical results whichever caller computes it.
# ---------------------------------------------------------------------------------------------

#: Ray parameter of a miss inside the kernels (finite, so min/max arithmetic stays NaN-free).
BIG = 1e30


def _safe_inverse(d: Tensor) -> Tensor:
    """``1 / d`` with components of magnitude below a tiny floor replaced by the signed floor."""
    tiny = 1e-30 if d.dtype == torch.float64 else 1e-18
    return 1.0 / torch.copysign(d.abs().clamp_min(tiny), d)


def _miss_to_big(t: Tensor, hit: Tensor) -> Tensor:
    """``t`` where ``hit``, ``BIG`` elsewhere (``t`` positive where hit)."""
    return torch.maximum(t.clamp_min(0), hit.logical_not().to(t.dtype) * BIG)


def _slabs(lo: Tensor, hi: Tensor, inv: Tensor) -> Tensor:
    """First hit of a box from ``lo = -e - o``, ``hi = e - o`` and ``1 / d``, each ``(3, M)``."""
    a, b = lo * inv, hi * inv
    near, far = torch.minimum(a, b), torch.maximum(a, b)
    t_near = torch.maximum(torch.maximum(near[0], near[1]), near[2])
    t_far = torch.minimum(torch.minimum(far[0], far[1]), far[2])
    hit = (t_far >= t_near) & (t_far > T_MIN)
    # From outside the first hit is t_near; from inside (a room) the exit t_far.
    use_near = (t_near > T_MIN).to(t_near.dtype)
    return _miss_to_big(t_far - use_near * (t_far - t_near), hit)


def _roots(a: Tensor, b: Tensor, c: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Roots ``t0 <= t1`` of ``a t^2 + 2 b t + c`` (``a >= 0``), computed stably, and ``real``."""
    disc = b * b - a * c
    real = (disc >= 0) & (a > 0)
    q = -(b + torch.copysign(disc.clamp_min(0).sqrt(), b))
    q = torch.copysign(q.abs().clamp_min(1e-30), q)
    r0, r1 = q / a.clamp_min(1e-30), c / q
    return torch.minimum(r0, r1), torch.maximum(r0, r1), real


def _rotate(r9: Tensor, d: Tensor) -> Tensor:
    """``R^T d`` per column from row-major rotations ``(9, M)`` and vectors ``(3, M)``."""
    return d[0:1] * r9[0:3] + d[1:2] * r9[3:6] + d[2:3] * r9[6:9]


def _local_origin(rotation: Tensor, center: Tensor, origin: Tensor) -> Tensor:
    """``R^T (o - c)`` per primitive, ``(P, 3)``."""
    v = origin - center
    return v[:, 0:1] * rotation[:, 0, :] + v[:, 1:2] * rotation[:, 1, :] + v[:, 2:3] * rotation[:, 2, :]


def _terms(primitives: Primitives, kind: int, origin: Tensor, rotated: bool = True) -> Tensor:
    """Per-primitive terms of a kind for rays from ``origin``, as rows ``(F, P)``."""
    if kind == KIND_PLANE:
        n = primitives.plane_normal
        along = primitives.plane_offset - (n[:, 0] * origin[0] + n[:, 1] * origin[1] + n[:, 2] * origin[2])
        return torch.cat([n, along[:, None]], dim=1).T.contiguous()
    if kind == KIND_SPHERE:
        oc = origin - primitives.sphere_center
        c = (oc * oc).sum(-1) - primitives.sphere_radius**2
        return torch.cat([oc, c[:, None]], dim=1).T.contiguous()
    if kind == KIND_BOX:
        rotation, half = primitives.box_rotation, primitives.box_half_size
        o_local = _local_origin(rotation, primitives.box_center, origin)
        parts = [-half - o_local, half - o_local] + ([rotation.reshape(-1, 9)] if rotated else [])
        return torch.cat(parts, dim=1).T.contiguous()
    rotation = primitives.cylinder_rotation
    o_local = _local_origin(rotation, primitives.cylinder_center, origin)
    r, h = primitives.cylinder_radius, primitives.cylinder_half_height
    return torch.cat([o_local, rotation.reshape(-1, 9), r[:, None], h[:, None]], dim=1).T.contiguous()


def _plane_kernel(g: Tensor, d: Tensor) -> Tensor:
    """Planes from terms ``(4, ...)`` and directions ``(3, ...)`` (broadcasting)."""
    t = g[3] / (g[0] * d[0] + g[1] * d[1] + g[2] * d[2])
    t = torch.nan_to_num(t, nan=BIG)
    return _miss_to_big(t, t > T_MIN)


def planes_dense(primitives: Primitives, local: Tensor, origin: Tensor, d: Tensor) -> Tensor:
    """Ray parameters ``(P, N)`` of the planes ``local`` against every ray (misses ``BIG``).

    ``d`` is ``(3, N)``. The same elementwise arithmetic as the pair kernel, so the
    results are bit-identical to it.
    """
    g = _terms(primitives, KIND_PLANE, origin).index_select(1, local)
    return _plane_kernel(g[:, :, None], d[:, None, :])


def _intersect(
    primitives: Primitives,
    kind: int,
    local: Tensor,
    origin: Tensor,
    d: Tensor,
    inverse: Tensor | None = None,
    rays: Tensor | None = None,
) -> Tensor:
    """Kernel of :func:`intersect` on ``(3, M)`` directions; misses are ``BIG``.

    With ``rays`` given, ``d`` (and ``inverse = _safe_inverse(d)``, if given) are
    ``(3, N)`` per-ray tables and pair ``i`` uses ray ``rays[i]``; only what the kind
    needs is gathered (axis-aligned boxes need only the inverse).
    """
    aligned = kind == KIND_BOX and bool(primitives.box_aligned.index_select(0, local).all())
    if rays is not None:
        if aligned and inverse is not None:
            inverse = inverse.index_select(1, rays)
        else:
            inverse, d = None, d.index_select(1, rays)
    g = _terms(primitives, kind, origin, rotated=not aligned).index_select(1, local)
    if kind == KIND_PLANE:
        return _plane_kernel(g, d)
    if kind == KIND_SPHERE:
        a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        b = d[0] * g[0] + d[1] * g[1] + d[2] * g[2]
        t0, t1, real = _roots(a, b, g[3])
        use_t0 = (t0 > T_MIN).to(t0.dtype)
        t = t1 - use_t0 * (t1 - t0)
        return _miss_to_big(t, real & (t > T_MIN))
    if kind == KIND_BOX:
        if aligned:
            return _slabs(g[0:3], g[3:6], _safe_inverse(d) if inverse is None else inverse)
        return _slabs(g[0:3], g[3:6], _safe_inverse(_rotate(g[6:15], d)))
    if kind == KIND_CYLINDER:
        dl = _rotate(g[3:12], d)
        ox, oy, oz = g[0], g[1], g[2]
        dx, dy, dz = dl[0], dl[1], dl[2]
        r, h = g[12], g[13]
        r2 = r * r
        t0, _, real = _roots(dx * dx + dz * dz, ox * dx + oz * dz, ox * ox + oz * oz - r2)
        t_side = _miss_to_big(t0, real & (t0 > T_MIN) & ((oy + t0 * dy).abs() <= h))
        # The cap met first from outside: y = -h going down (+y), y = +h going up.
        inv = _safe_inverse(dy)
        t_cap = (-h * torch.sign(inv) - oy) * inv
        cx, cz = ox + t_cap * dx, oz + t_cap * dz
        t_cap = _miss_to_big(t_cap, (t_cap > T_MIN) & (cx * cx + cz * cz <= r2))
        return torch.minimum(t_side, t_cap)
    raise ValueError(f"kind must be one of 0, 1, 2, 3, got {kind!r}")


def intersect(primitives: Primitives, kind: int, local: Tensor, origin: Tensor, directions: Tensor) -> Tensor:
    """Ray parameters of pairs of primitives of one kind and rays.

    Args:
        primitives: the set.
        kind: ``KIND_PLANE``, ``KIND_BOX``, ``KIND_SPHERE`` or ``KIND_CYLINDER``.
        local: ``(M,)`` int64 positions within that kind (``Primitives.index`` of the ids).
        origin: ``(3,)`` common ray origin.
        directions: ``(M, 3)`` the ray direction of each pair.

    Returns:
        ``(M,)`` ray parameter ``t > T_MIN`` of the first hit, ``inf`` for a miss. A ray
        from inside a box returns its exit point.

    Example:
        >>> prims = Primitives.from_shapes([Sphere((0.0, 0.0, 5.0), 1.0)])
        >>> intersect(prims, KIND_SPHERE, torch.tensor([0, 0]), torch.zeros(3, dtype=torch.float64),
        ...           torch.tensor([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]], dtype=torch.float64))
        tensor([4., inf], dtype=torch.float64)
    """
    if kind not in (KIND_PLANE, KIND_BOX, KIND_SPHERE, KIND_CYLINDER):
        raise ValueError(f"kind must be one of 0, 1, 2, 3, got {kind!r}")
    t = _intersect(primitives, kind, local, origin, directions.T.contiguous())
    return torch.where(t >= BIG, torch.inf, t)


def kind_groups(primitives: Primitives) -> list[tuple[int, Tensor]]:
    """The groups ``(kind, ids)`` that intersection runs on, in increasing-kind order.

    Boxes are split into axis-aligned and rotated ones (the aligned ones skip the
    rotation of the rays). Empty groups are left out.

    Args:
        primitives: the set.

    Returns:
        ``[(kind, ids), ...]``.

    Example:
        >>> prims = Primitives.from_shapes([Box((0, 0, 5), (1, 1, 1)), Sphere((0, 0, 9), 1.0)])
        >>> [(k, ids.tolist()) for k, ids in kind_groups(prims)]
        [(1, [0]), (2, [1])]
    """
    aligned = primitives.box_aligned
    groups = [
        (KIND_PLANE, primitives.plane_ids),
        (KIND_BOX, primitives.box_ids[aligned]),
        (KIND_BOX, primitives.box_ids[~aligned]),
        (KIND_SPHERE, primitives.sphere_ids),
        (KIND_CYLINDER, primitives.cylinder_ids),
    ]
    return [(k, ids) for k, ids in groups if ids.numel()]


@dataclass(frozen=True)
class RayHit:
    """The first hit of each ray.

    Attributes:
        t: ``(N,)`` ray parameter (``inf`` where nothing was hit).
        primitive: ``(N,)`` int64 primitive id (``-1`` where nothing was hit).
        face: ``(N,)`` int64 face index (see the module notes).
        normal: ``(N, 3)`` unit world normal facing the ray origin.
        uv: ``(N, 2)`` surface coordinates ``(s, t)`` in metres.

    Example:
        >>> ahead = torch.tensor([[0.0, 0.0, 1.0]], dtype=torch.float64)
        >>> cube = Primitives.from_shapes([Box((0.0, 0.0, 5.0), (1.0, 1.0, 1.0))])
        >>> hit = cast_rays(cube, torch.zeros(3).double(), ahead)
        >>> hit.primitive.tolist(), hit.face.tolist(), hit.uv.tolist()
        ([0], [5], [[1.0, 1.0]])
    """

    t: Tensor
    primitive: Tensor
    face: Tensor
    normal: Tensor
    uv: Tensor


def surface_at(
    primitives: Primitives, primitive: Tensor, origin: Tensor, directions: Tensor, t: Tensor
) -> tuple[Tensor, Tensor, Tensor]:
    """Face, normal and surface coordinates at the hits ``origin + t * directions``.

    Args:
        primitives: the set.
        primitive: ``(N,)`` int64 ids of the primitives hit, all valid.
        origin: ``(3,)`` ray origin.
        directions: ``(N, 3)`` ray directions.
        t: ``(N,)`` finite ray parameters.

    Returns:
        ``(face (N,), normal (N, 3), uv (N, 2))``; the normal is unit and faces the origin.

    Example:
        >>> prims = Primitives.from_shapes([Box((0.0, 0.0, 5.0), (1.0, 1.0, 1.0))])
        >>> d = torch.tensor([[0.0, 0.0, 1.0]], dtype=torch.float64)
        >>> face, n, uv = surface_at(prims, torch.tensor([0]), torch.zeros(3, dtype=torch.float64),
        ...                          d, torch.tensor([4.0], dtype=torch.float64))
        >>> face.tolist(), n.tolist(), uv.tolist()
        ([5], [[0.0, 0.0, -1.0]], [[1.0, 1.0]])
    """
    n = primitive.numel()
    dtype, device = directions.dtype, directions.device
    face = torch.zeros(n, dtype=torch.int64, device=device)
    normal = torch.zeros(n, 3, dtype=dtype, device=device)
    uv = torch.zeros(n, 2, dtype=dtype, device=device)
    kind = primitives.kind.index_select(0, primitive)
    local_all = primitives.index.index_select(0, primitive)
    points = origin + t[:, None] * directions
    for k in (KIND_PLANE, KIND_BOX, KIND_SPHERE, KIND_CYLINDER):
        sel = torch.nonzero(kind == k).flatten()
        if sel.numel() == 0:
            continue
        local = local_all.index_select(0, sel)
        p = points.index_select(0, sel)
        if k == KIND_PLANE:
            nk = primitives.plane_normal.index_select(0, local)
            axes = primitives.plane_axes.index_select(0, local)
            fk = torch.zeros_like(local)
            uvk = torch.stack([_dot3(p, axes[:, 0]), _dot3(p, axes[:, 1])], dim=-1)
        elif k == KIND_SPHERE:
            r = primitives.sphere_radius.index_select(0, local)
            q = p - primitives.sphere_center.index_select(0, local)
            nk = q / q.norm(dim=-1, keepdim=True)
            fk = torch.zeros_like(local)
            uvk = torch.stack(
                [r * torch.atan2(nk[:, 0], nk[:, 2]), r * torch.asin(nk[:, 1].clamp(-1, 1))], dim=-1
            )
        elif k == KIND_BOX:
            rotation = primitives.box_rotation.index_select(0, local)
            half = primitives.box_half_size.index_select(0, local)
            q = _rotate_to_local(rotation, p - primitives.box_center.index_select(0, local))
            axis = (q.abs() / half).argmax(-1)
            coordinate = q.gather(-1, axis[:, None])
            sign = torch.where(coordinate >= 0, 1.0, -1.0).to(dtype)
            fk = 2 * axis + (coordinate[:, 0] < 0).long()
            nk = rotation.gather(-1, axis[:, None, None].expand(-1, 3, 1))[..., 0] * sign
            c = q + half
            # (z, y) on x faces, (x, z) on y faces, (x, y) on z faces.
            first = torch.where(axis == 0, c[:, 2], c[:, 0])
            second = torch.where(axis == 1, c[:, 2], c[:, 1])
            uvk = torch.stack([first, second], dim=-1)
        else:
            rotation = primitives.cylinder_rotation.index_select(0, local)
            r = primitives.cylinder_radius.index_select(0, local)
            h = primitives.cylinder_half_height.index_select(0, local)
            q = _rotate_to_local(rotation, p - primitives.cylinder_center.index_select(0, local))
            radial = torch.sqrt(q[:, 0] ** 2 + q[:, 2] ** 2)
            on_cap = ((q[:, 1].abs() - h).abs() / h) < ((radial - r).abs() / r)
            up = q[:, 1] < 0
            fk = torch.where(on_cap, torch.where(up, 1, 2), 0)
            side_n = (
                torch.stack([q[:, 0], torch.zeros_like(r), q[:, 2]], dim=-1)
                / radial.clamp_min(1e-12)[:, None]
            )
            cap_n = torch.zeros_like(q)
            cap_n[:, 1] = torch.where(up, -1.0, 1.0).to(dtype)
            n_local = torch.where(on_cap[:, None], cap_n, side_n)
            nk = (rotation @ n_local.unsqueeze(-1))[..., 0]
            uvk = torch.where(
                on_cap[:, None],
                torch.stack([q[:, 0] + r, q[:, 2] + r], dim=-1),
                torch.stack([r * torch.atan2(q[:, 0], q[:, 2]), q[:, 1] + h], dim=-1),
            )
        face.index_copy_(0, sel, fk)
        normal.index_copy_(0, sel, nk.to(dtype))
        uv.index_copy_(0, sel, uvk.to(dtype))
    # Unit length, facing the ray origin.
    flip = _dot3(normal, directions) > 0
    normal = normal * (1 - 2 * flip.to(dtype))[:, None]
    normal = normal / normal.norm(dim=-1, keepdim=True)
    return face, normal, uv


def _dot3(a: Tensor, b: Tensor) -> Tensor:
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def _rotate_to_local(rotation: Tensor, v: Tensor) -> Tensor:
    """``R^T v`` for ``(M, 3, 3)`` rotations and ``(M, 3)`` vectors."""
    return v[:, 0:1] * rotation[:, 0, :] + v[:, 1:2] * rotation[:, 1, :] + v[:, 2:3] * rotation[:, 2, :]


def cast_rays(primitives: Primitives, origin: Tensor, directions: Tensor, *, chunk: int = 8192) -> RayHit:
    """First hit of every ray against every primitive (brute force over all pairs).

    Conventions:
        World frame; ``t`` in units of ``|d|`` (for camera rays with unit camera z it is
        the depth); normals unit and facing the ray origin.

    Ties (two primitives at the same ``t``) go to the smaller primitive id, as in the
    renderer. Cost is ``O(P N)``; the renderer restricts each primitive to its screen
    rectangle instead but returns the same hits.

    Args:
        primitives: the set.
        origin: ``(3,)`` ray origin, in the dtype and on the device of ``primitives``.
        directions: ``(N, 3)`` ray directions (any non-zero length).
        chunk: rays per batch (bounds memory at ``P * chunk`` pairs).

    Returns:
        A :class:`RayHit`; misses have ``t = inf`` and ``primitive = -1``.

    Raises:
        ValueError: if ``origin`` or ``directions`` are mis-shaped.
        TypeError: if they are not floating tensors.

    Example:
        >>> prims = Primitives.from_shapes([Plane((0.0, -1.0, 0.0), -1.5), Sphere((0.0, 0.0, 5.0), 1.0)])
        >>> d = torch.tensor([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]], dtype=torch.float64)
        >>> hit = cast_rays(prims, torch.zeros(3, dtype=torch.float64), d)
        >>> hit.t.tolist(), hit.primitive.tolist(), hit.normal[1].tolist()
        ([4.0, 1.5, inf], [1, 0, -1], [0.0, -1.0, 0.0])
    """
    origin = check_tensor(origin, "origin")
    directions = check_tensor(directions, "directions")
    check_floating(directions, "directions")
    if origin.shape != (3,):
        raise ValueError(f"origin must have shape (3,), got {tuple(origin.shape)}")
    if directions.dim() != 2 or directions.shape[1] != 3:
        raise ValueError(f"directions must have shape (N, 3), got {tuple(directions.shape)}")
    origin = origin.to(directions.dtype)
    ts, ids = [], []
    for start in range(0, directions.shape[0], chunk):
        d = directions[start : start + chunk]
        # Every pair's t in a (P, n) table; min over dim 0 keeps the first (smallest) id on ties.
        d3 = d.T.contiguous()
        t_all = torch.full((len(primitives), d.shape[0]), BIG, dtype=d.dtype, device=d.device)
        for k, kind_ids in kind_groups(primitives):
            local = primitives.index[kind_ids]
            if k == KIND_PLANE:
                t_all[kind_ids] = planes_dense(primitives, local, origin, d3)
                continue
            pk = local.repeat_interleave(d.shape[0])
            rays = torch.arange(d.shape[0], device=d.device).repeat(kind_ids.numel())
            t_all[kind_ids] = _intersect(primitives, k, pk, origin, d3, _safe_inverse(d3), rays).view(
                kind_ids.numel(), -1
            )
        best, arg = t_all.min(dim=0)
        best_id = torch.where(best < BIG, arg, -1)
        best = torch.where(best < BIG, best, torch.inf)
        ts.append(best)
        ids.append(best_id)
    t = torch.cat(ts)
    primitive = torch.cat(ids)
    hit = primitive >= 0
    face = torch.zeros_like(primitive)
    normal = torch.zeros_like(directions)
    uv = torch.zeros(directions.shape[0], 2, dtype=directions.dtype, device=directions.device)
    if bool(hit.any()):
        sel = torch.nonzero(hit).flatten()
        f, n, c = surface_at(primitives, primitive[sel], origin, directions[sel], t[sel])
        face[sel], normal[sel], uv[sel] = f, n, c
    return RayHit(t, primitive, face, normal, uv)


def is_planar_face(primitives: Primitives, primitive: Tensor, face: Tensor) -> Tensor:
    """Whether each (primitive, face) is a planar surface.

    Planes, box faces and cylinder caps are planar; spheres and cylinder sides are not.

    Args:
        primitives: the set.
        primitive: int64 ids, any shape.
        face: int64 face indices, same shape.

    Returns:
        Bool tensor of that shape.

    Example:
        >>> prims = Primitives.from_shapes([Sphere((0, 0, 5), 1.0), Cylinder((0, 0, 5), 1.0, 1.0)])
        >>> is_planar_face(prims, torch.tensor([0, 1, 1]), torch.tensor([0, 0, 1])).tolist()
        [False, False, True]
    """
    kind = primitives.kind[primitive]
    return (kind == KIND_PLANE) | (kind == KIND_BOX) | ((kind == KIND_CYLINDER) & (face > 0))
