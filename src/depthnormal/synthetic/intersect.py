r"""Ray-primitive intersection kernels on flat lists of (primitive, ray) pairs.

A ray is :math:`X(t) = o + t\,d`; the *ray parameter* ``t`` is measured in units of
``|d|``. A renderer tests each primitive only against the rays that may meet it (see
:func:`depthnormal.synthetic.render_frame`), and
:func:`depthnormal.synthetic.raycast.cast_rays` tests all pairs: both give bit-identical
ray parameters for the same pair.

The kernels gather with ``index_select``, compute per-primitive terms once per call,
mark misses with the finite :data:`BIG` instead of branching with ``torch.where``, and
are elementwise throughout, so a pair gets bit-identical results whichever caller
computes it.
"""

from __future__ import annotations

import torch
from torch import Tensor

from depthnormal.synthetic.shapes import KIND_BOX, KIND_CYLINDER, KIND_PLANE, KIND_SPHERE, Primitives

#: Smallest ray parameter that counts as a hit (metres for camera rays).
T_MIN = 1e-3

#: Ray parameter of a miss inside the kernels (finite, so min/max arithmetic stays NaN-free).
BIG = 1e30


def _rotate_back(rows: Tensor, v: Tensor) -> Tensor:
    """``R^T v = sum_i v_i R_i`` from the rows ``R_i = rows[i]`` and components ``v_i = v[i]``.

    Both are indexed along their first axis and broadcast against each other, so one
    helper serves every layout: ``(9, M)`` rotations viewed as ``(3, 3, M)`` with ``(3, M)``
    vectors, or ``(3, M, 3)`` rows with ``(3, M, 1)`` components. ``R v`` is the same sum
    over the columns of ``R``.
    """
    return v[0] * rows[0] + v[1] * rows[1] + v[2] * rows[2]


def _rotate_to_local(rotation: Tensor, v: Tensor) -> Tensor:
    """``R^T v`` for ``(M, 3, 3)`` rotations and ``(M, 3)`` vectors."""
    return _rotate_back(rotation.transpose(0, 1), v.T[..., None])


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
        o_local = _rotate_to_local(rotation, origin - primitives.box_center)
        parts = [-half - o_local, half - o_local] + ([rotation.reshape(-1, 9)] if rotated else [])
        return torch.cat(parts, dim=1).T.contiguous()
    rotation = primitives.cylinder_rotation
    o_local = _rotate_to_local(rotation, origin - primitives.cylinder_center)
    r, h = primitives.cylinder_radius, primitives.cylinder_half_height
    return torch.cat([o_local, rotation.reshape(-1, 9), r[:, None], h[:, None]], dim=1).T.contiguous()


def _plane_kernel(g: Tensor, d: Tensor) -> Tensor:
    """Planes from terms ``(4, ...)`` and directions ``(3, ...)`` (broadcasting)."""
    t = g[3] / (g[0] * d[0] + g[1] * d[1] + g[2] * d[2])
    t = torch.nan_to_num(t, nan=BIG)
    return _miss_to_big(t, t > T_MIN)


def planes_dense(primitives: Primitives, local: Tensor, origin: Tensor, d: Tensor) -> Tensor:
    """Ray parameters ``(P, N)`` of the planes ``local`` against every ray (misses ``BIG``).

    The same elementwise arithmetic as the pair kernel, so the results are bit-identical
    to :func:`intersect` of the same pairs.

    Args:
        primitives: the set.
        local: ``(P,)`` int64 positions among the planes.
        origin: ``(3,)`` common ray origin.
        d: ``(3, N)`` ray directions, one per column.

    Returns:
        ``(P, N)`` ray parameters, :data:`BIG` for a miss.

    Example:
        >>> from depthnormal.synthetic import Plane, Primitives
        >>> ground = Primitives.from_shapes([Plane((0.0, -1.0, 0.0), -1.5)])
        >>> d = torch.tensor([[0.0, 0.0], [1.0, -1.0], [1.0, 1.0]], dtype=torch.float64)  # down, up
        >>> planes_dense(ground, torch.tensor([0]), torch.zeros(3, dtype=torch.float64), d).tolist()
        [[1.5, 1e+30]]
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
        return _slabs(g[0:3], g[3:6], _safe_inverse(_rotate_back(g[6:15].view(3, 3, -1), d)))
    if kind == KIND_CYLINDER:
        dl = _rotate_back(g[3:12].view(3, 3, -1), d)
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

    Raises:
        ValueError: on an unknown kind.

    Example:
        >>> from depthnormal.synthetic import Primitives, Sphere
        >>> from depthnormal.synthetic.shapes import KIND_SPHERE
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
        >>> from depthnormal.synthetic import Box, Primitives, Sphere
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
