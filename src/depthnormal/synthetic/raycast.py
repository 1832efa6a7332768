r"""Casting rays against a set of primitives: the first hit and the surface there.

Conventions:
    World frame. A ray is :math:`X(t) = o + t\,d`, with the ray parameter ``t`` in units
    of ``|d|``; for camera rays :math:`d = R_{cw}^T K^{-1}[u, v, 1]^T`, whose camera-frame
    z is 1, ``t`` is the z-depth. Every hit reports the primitive id, a face index, a unit
    normal facing the ray origin (:math:`n \cdot d < 0`) and the surface coordinates
    ``(s, t)`` of :mod:`depthnormal.synthetic.shapes`.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from depthnormal._checks import check_floating, check_tensor
from depthnormal.synthetic.intersect import (
    BIG,
    _intersect,
    _rotate_to_local,
    _safe_inverse,
    kind_groups,
    planes_dense,
)
from depthnormal.synthetic.shapes import KIND_BOX, KIND_CYLINDER, KIND_PLANE, KIND_SPHERE, Primitives


@dataclass(frozen=True)
class RayHit:
    """The first hit of each ray.

    Attributes:
        t: ``(N,)`` ray parameter (``inf`` where nothing was hit).
        primitive: ``(N,)`` int64 primitive id (``-1`` where nothing was hit).
        face: ``(N,)`` int64 face index (see :mod:`depthnormal.synthetic.shapes`).
        normal: ``(N, 3)`` unit world normal facing the ray origin.
        uv: ``(N, 2)`` surface coordinates ``(s, t)`` in metres.

    Example:
        >>> from depthnormal.synthetic import Box, Primitives, cast_rays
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
        >>> from depthnormal.synthetic import Box, Primitives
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
        >>> from depthnormal.synthetic import Plane, Primitives, Sphere, cast_rays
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
        >>> from depthnormal.synthetic import Cylinder, Primitives, Sphere
        >>> prims = Primitives.from_shapes([Sphere((0, 0, 5), 1.0), Cylinder((0, 0, 5), 1.0, 1.0)])
        >>> is_planar_face(prims, torch.tensor([0, 1, 1]), torch.tensor([0, 0, 1])).tolist()
        [False, False, True]
    """
    kind = primitives.kind[primitive]
    return (kind == KIND_PLANE) | (kind == KIND_BOX) | ((kind == KIND_CYLINDER) & (face > 0))
