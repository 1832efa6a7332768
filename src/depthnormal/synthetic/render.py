r"""Ray-cast one view of a scene: the first hit per pixel, its shading and ground truth.

Conventions:
    Those of :func:`depthnormal.synthetic.render_sequence`. Pixel ``(u, v)`` casts the
    ray :math:`d = R^T K^{-1}[u, v, 1]^T` (:func:`depthnormal.geometry.pixel_rays`) from
    the camera center; its camera z is 1, so the ray parameter of the first hit *is* the
    depth.

**Culling.** Planes are tested against every pixel; each bounded primitive only against
the pixels of its screen rectangle (the projection of its bounding box clipped to the
near plane, one pixel wider, with :func:`depthnormal.geometry.project`), all pairs in
one flat vectorised batch whose minimum per pixel is taken with ``scatter_reduce``. The
result equals brute-force casting against every primitive
(:func:`depthnormal.synthetic.cast_rays`); ties go to the smaller primitive id. The
texture at the hit is filtered by the pixel footprint
``w = t |d| / (sqrt(fx fy) max(|n . d| / |d|, 0.1))``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from depthnormal._checks import check_intrinsics, check_positive_int, check_tensor
from depthnormal.geometry import pixel_rays, project
from depthnormal.synthetic.intersect import (
    BIG,
    T_MIN,
    _intersect,
    _rotate_back,
    _safe_inverse,
    kind_groups,
    planes_dense,
)
from depthnormal.synthetic.raycast import is_planar_face, surface_at
from depthnormal.synthetic.scene import Scene
from depthnormal.synthetic.shapes import KIND_PLANE, Primitives, _bounds
from depthnormal.synthetic.textures import albedo, shade

_NEAR = 0.5 * T_MIN


@dataclass(frozen=True)
class RenderedFrame:
    """One rendered view (conventions of :func:`depthnormal.synthetic.render_sequence`).

    Attributes:
        image: ``(3, H, W)`` RGB in ``[0, 1]``.
        depth: ``(1, H, W)`` camera z, positive.
        normals: ``(3, H, W)`` unit, camera frame, facing the camera.
        labels: ``(1, H, W)`` int64 ``primitive * 8 + face``.
        planar: ``(1, H, W)`` bool.
        albedo: ``(3, H, W)`` the unshaded texture.

    Example:
        >>> from depthnormal.synthetic import default_intrinsics, make_scene
        >>> scene = make_scene("street", 0)
        >>> pose = scene.trajectory.world_to_camera(1)[0]
        >>> frame = render_frame(scene, pose, default_intrinsics(8, 26), 8, 26)
        >>> frame.labels[0, -1, 13].item() // 8 == scene.ids_named("ground")[0]  # bottom center: the road
        True
    """

    image: Tensor
    depth: Tensor
    normals: Tensor
    labels: Tensor
    planar: Tensor
    albedo: Tensor


# Corners of the unit cube (signs) and its 12 edges (pairs of corners differing in one sign).
_SIGNS = torch.tensor([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=torch.float64)
_EDGES = torch.tensor(
    [(i, j) for i in range(8) for j in range(i + 1, 8) if int((_SIGNS[i] != _SIGNS[j]).sum()) == 1]
)


def _screen_rects(
    center: Tensor, rotation: Tensor, half: Tensor, R: Tensor, t: Tensor, K: Tensor, height: int, width: int
) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Inclusive pixel rectangles ``(u0, u1, v0, v1)`` (int64) containing each box's projection.

    The part of an oriented box in front of the near plane is a convex polytope whose
    vertices are the box corners in front and the crossings of its edges with the near
    plane; its projection is the hull of theirs. Empty rectangles have ``u0 > u1``.
    """
    signs = _SIGNS.to(center)
    corners = center[:, None, :] + (signs[None] * half[:, None, :]) @ rotation.transpose(-1, -2)
    cam = corners @ R.T + t  # (Q, 8, 3)
    a, b = cam[:, _EDGES[:, 0]], cam[:, _EDGES[:, 1]]
    za, zb = a[..., 2], b[..., 2]
    cross = (za > _NEAR) != (zb > _NEAR)
    lam = (_NEAR - za) / torch.where(cross, zb - za, torch.ones_like(za))
    points = torch.cat([cam, a + lam[..., None] * (b - a)], dim=1)
    ok = torch.cat([cam[..., 2] > _NEAR, cross], dim=1)
    # The library's pinhole projection, dividing by at least the near-plane depth.
    z = torch.where(ok, points[..., 2], torch.ones_like(za[:, :1]))
    uv = project(torch.cat([points[..., :2], z[..., None]], dim=-1).transpose(1, 2), K, eps=_NEAR)
    u, v = uv[:, 0], uv[:, 1]
    inf = torch.tensor(torch.inf, dtype=u.dtype, device=u.device)
    u_lo = torch.where(ok, u, inf).amin(1).clamp(-2, width + 1)
    u_hi = torch.where(ok, u, -inf).amax(1).clamp(-2, width + 1)
    v_lo = torch.where(ok, v, inf).amin(1).clamp(-2, height + 1)
    v_hi = torch.where(ok, v, -inf).amax(1).clamp(-2, height + 1)
    u0 = torch.ceil(u_lo - 1).long().clamp_min(0)
    u1 = torch.floor(u_hi + 1).long().clamp_max(width - 1)
    v0 = torch.ceil(v_lo - 1).long().clamp_min(0)
    v1 = torch.floor(v_hi + 1).long().clamp_max(height - 1)
    empty = ~ok.any(1)
    u1 = torch.where(empty, u0 - 1, u1)
    return u0, u1, v0, v1


def _rect_pairs(u0: Tensor, u1: Tensor, v0: Tensor, v1: Tensor, width: int) -> tuple[Tensor, Tensor]:
    """Flat ``(owner, pixel)`` pairs covering each rectangle (owner = rectangle index).

    Built from the rectangles' rows (few), so that the per-pair work is two
    ``repeat_interleave`` and one addition.
    """
    device = u0.device
    w = (u1 - u0 + 1).clamp_min(0)
    h = (v1 - v0 + 1).clamp_min(0) * (w > 0)
    row_owner = torch.repeat_interleave(torch.arange(h.numel(), device=device), h)
    row_start = torch.cumsum(h, 0) - h
    row_v = (
        v0.index_select(0, row_owner)
        + torch.arange(row_owner.numel(), device=device)
        - row_start.index_select(0, row_owner)
    )
    row_w = w.index_select(0, row_owner)
    first_pixel = row_v * width + u0.index_select(0, row_owner)
    # Pair j of a row starting at pair offset o has pixel first_pixel + (j - o).
    pair_offset = torch.cumsum(row_w, 0) - row_w
    owner = torch.repeat_interleave(row_owner, row_w)
    pixel = torch.repeat_interleave(first_pixel - pair_offset, row_w) + torch.arange(
        owner.numel(), device=device
    )
    return owner, pixel


def _first_hits(
    primitives: Primitives,
    origin: Tensor,
    d3: Tensor,
    R: Tensor,
    t: Tensor,
    K: Tensor,
    height: int,
    width: int,
) -> tuple[Tensor, Tensor]:
    """Per pixel ``(t, primitive)`` of the first hit (``BIG`` and ``len(primitives)`` for none).

    ``d3`` holds the ray directions as ``(3, N)``.

    Planes are tested against every pixel, the other primitives against their screen
    rectangles; ties go to the smaller id.
    """
    n = d3.shape[1]
    none = len(primitives)
    device = d3.device
    best_t = torch.full((n,), BIG, dtype=d3.dtype, device=device)
    best_id = torch.full((n,), none, dtype=torch.int64, device=device)
    groups = kind_groups(primitives)
    if groups and groups[0][0] == KIND_PLANE:
        ids = groups.pop(0)[1]
        tp = planes_dense(primitives, primitives.index.index_select(0, ids), origin, d3)
        best_t, arg = tp.min(dim=0)
        best_id = torch.where(best_t < BIG, ids.index_select(0, arg), none)
    ts, pixels, owners = [], [], []
    if groups:
        # One rectangle per bounded primitive, all groups at once; pairs come out grouped.
        locals_ = [primitives.index.index_select(0, ids) for _, ids in groups]
        bounds = [_bounds(primitives, kind, local) for (kind, _), local in zip(groups, locals_, strict=True)]
        rects = _screen_rects(
            *(torch.cat(parts) for parts in zip(*bounds, strict=True)), R, t, K, height, width
        )
        owner, pixel = _rect_pairs(*rects, width)
        u0, u1, v0, v1 = rects
        area = (u1 - u0 + 1).clamp_min(0) * (v1 - v0 + 1).clamp_min(0)
        sizes = [len(local) for local in locals_]
        pairs_per_group = [int(a.sum()) for a in area.split(sizes)]
        inverse = _safe_inverse(d3)
        start, first = 0, 0
        for (kind, ids), local, size, m in zip(groups, locals_, sizes, pairs_per_group, strict=True):
            own = owner[start : start + m] - first
            pix = pixel[start : start + m]
            start, first = start + m, first + size
            if m == 0:
                continue
            ts.append(_intersect(primitives, kind, local.index_select(0, own), origin, d3, inverse, rays=pix))
            pixels.append(pix)
            owners.append(ids.index_select(0, own))
    if ts:
        t_all, pix, own = torch.cat(ts), torch.cat(pixels), torch.cat(owners)
        plane_t, plane_id = best_t, best_id
        best_t = plane_t.scatter_reduce(0, pix, t_all, reduce="amin", include_self=True)
        winner = own.masked_fill(t_all != best_t.index_select(0, pix), none)
        best_id = torch.full_like(plane_id, none).scatter_reduce(
            0, pix, winner, reduce="amin", include_self=True
        )
        # A plane keeps the pixel where its t is still the minimum (ties: the smaller id).
        best_id = torch.minimum(best_id, plane_id.masked_fill(plane_t != best_t, none))
    best_id = best_id.masked_fill(best_t >= BIG, none)
    return best_t, best_id


def render_frame(
    scene: Scene, world_to_camera: Tensor, intrinsics: Tensor, height: int, width: int
) -> RenderedFrame:
    """Render one view of ``scene``.

    Conventions:
        Those of :func:`depthnormal.synthetic.render_sequence`; pixel centers at integer coordinates, each
        pixel's ray ``R^T K^-1 [u, v, 1]^T`` from the camera center.

    Args:
        scene: a scene (its dtype and device are the render's; see :meth:`Scene.to`).
        world_to_camera: ``(4, 4)`` rigid transform ``X_c = R X_w + t``.
        intrinsics: ``(3, 3)`` pinhole matrix.
        height: image height.
        width: image width.

    Returns:
        The frame.

    Raises:
        ValueError: on mis-shaped inputs, or if a pixel sees no surface (a scene with a hole).

    Example:
        >>> from depthnormal.synthetic import default_intrinsics, make_scene
        >>> scene = make_scene("room", 0)
        >>> pose = scene.trajectory.world_to_camera(1)[0]
        >>> frame = render_frame(scene, pose, default_intrinsics(8, 16), 8, 16)
        >>> frame.image.shape, bool((frame.depth > 0).all())
        (torch.Size([3, 8, 16]), True)
    """
    check_positive_int(height, "height")
    check_positive_int(width, "width")
    prims = scene.primitives
    dtype, device = prims.dtype, prims.device
    world_to_camera = check_tensor(world_to_camera, "world_to_camera")
    if world_to_camera.shape != (4, 4):
        raise ValueError(f"world_to_camera must have shape (4, 4), got {tuple(world_to_camera.shape)}")
    T = world_to_camera.to(dtype=dtype, device=device)
    K = check_intrinsics(intrinsics.to(dtype=dtype, device=device), 1, T, reference_name="the scene")[0]
    R, t = T[:3, :3], T[:3, 3]
    origin = -(R.T @ t)  # the camera center
    r = pixel_rays(K, height, width)[0].reshape(3, -1)  # (3, N), camera z = 1
    d3 = _rotate_back(R[:, :, None], r)  # world directions R^T r
    d = d3.T
    best_t, best_id = _first_hits(prims, origin, d3, R, t, K, height, width)
    if not bool((best_t < BIG).all()):
        missing = int((best_t >= BIG).sum())
        raise ValueError(f"scene has a hole: {missing} pixels see no surface")
    face, normal_w, uv = surface_at(prims, best_id, origin, d, best_t)
    n3 = normal_w.T
    d_norm = (d3 * d3).sum(0).sqrt()
    cos = (n3[0] * d3[0] + n3[1] * d3[1] + n3[2] * d3[2]).abs() / d_norm
    focal = torch.sqrt(K[0, 0] * K[1, 1])
    footprint = best_t * d_norm / (focal * cos.clamp_min(0.1))
    alb = albedo(scene.materials, best_id, face, uv, footprint)
    rgb = shade(alb, normal_w, scene.lighting, scene.materials.unlit.index_select(0, best_id))
    normal_c = _rotate_back(R.T[:, :, None], n3).T  # R n_w: the sum over the columns of R

    def image(x: Tensor) -> Tensor:
        return x.T.reshape(-1, height, width)

    labels = best_id * 8 + face
    return RenderedFrame(
        image=image(rgb),
        depth=best_t.reshape(1, height, width),
        normals=image(normal_c),
        labels=labels.reshape(1, height, width),
        planar=is_planar_face(prims, best_id, face).reshape(1, height, width),
        albedo=image(alb),
    )
