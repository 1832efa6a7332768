r"""Render synthetic monocular video with exact depth, normals, poses and intrinsics.

:func:`render_sequence` draws a scene of a family (``"street"`` or ``"room"``, see
:mod:`depthnormal.synthetic.scenes`) from a seed and ray-casts its frames in pure torch.

**Ground truth and conventions** (those of :doc:`/conventions`):

* ``images`` ``(T, 3, H, W)`` RGB in ``[0, 1]``; Lambertian, view-independent shading,
  so a surface point has the same color in every frame;
* ``depth`` ``(T, 1, H, W)``: camera z of the first surface hit (not the ray length),
  finite and positive at every pixel (the scenes are closed);
* ``normals`` ``(T, 3, H, W)``: unit normals in the camera frame, facing the camera
  (:math:`N \cdot K^{-1}[u, v, 1]^T < 0`); a fronto-parallel wall is ``(0, 0, -1)``;
* ``labels`` ``(T, 1, H, W)`` int64 surface ids, ``primitive * 8 + face`` (see
  :mod:`depthnormal.synthetic.primitives` for the faces), and ``planar`` ``(T, 1, H, W)``
  bool: whether the surface hit is planar. A pixel whose 3x3 neighborhood has one
  planar label is a planar interior (:func:`planar_interior`);
* ``world_to_camera`` ``(T, 4, 4)``: :math:`X_c = R X_w + t`; the pose the library's
  warping takes is :math:`T_{t \to s} = T_{cw}[s]\, T_{cw}[t]^{-1}`
  (:func:`relative_pose`);
* ``intrinsics`` ``(3, 3)``: by default KITTI's camera 2
  (``fx = fy = 721.5377``, ``cx = 609.5593``, ``cy = 172.854`` at 1242 x 375) rescaled to
  ``H x W`` with :func:`depthnormal.geometry.scale_intrinsics`
  (:func:`default_intrinsics`); any pinhole matrix may be given.

**How it renders.** Pixel ``(u, v)`` casts the ray :math:`d = R^T K^{-1}[u, v, 1]^T`
from the camera center; its camera z is 1, so the ray parameter of the first hit *is*
the depth. Planes are tested against every pixel; each bounded primitive only against
the pixels of its screen rectangle (the projection of its bounding box clipped to the
near plane, one pixel wider), all pairs in one flat vectorised batch whose minimum per
pixel is taken with ``scatter_reduce``. The result equals brute-force casting against
every primitive (:func:`depthnormal.synthetic.primitives.cast_rays`); ties go to the
smaller primitive id. The texture at the hit is filtered by the pixel footprint
``w = t |d| / (sqrt(fx fy) max(|n . d| / |d|, 0.1))``.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal._checks import check_intrinsics, check_positive_int, check_tensor
from depthnormal.geometry.camera import pixel_rays, scale_intrinsics
from depthnormal.geometry.pose import invert_pose
from depthnormal.synthetic.primitives import (
    BIG,
    KIND_BOX,
    KIND_PLANE,
    KIND_SPHERE,
    T_MIN,
    Primitives,
    _intersect,
    _safe_inverse,
    is_planar_face,
    kind_groups,
    planes_dense,
    surface_at,
)
from depthnormal.synthetic.scenes import FAMILIES, Scene, make_scene
from depthnormal.synthetic.textures import albedo, shade

__all__ = [
    "KITTI_IMAGE_SIZE",
    "KITTI_INTRINSICS",
    "RenderedFrame",
    "SyntheticSequence",
    "default_intrinsics",
    "planar_interior",
    "relative_pose",
    "render_frame",
    "render_sequence",
]

#: KITTI raw camera 2 (``P_rect_02`` of 2011_09_26) at its full size.
KITTI_INTRINSICS: tuple[tuple[float, float, float], ...] = (
    (721.5377, 0.0, 609.5593),
    (0.0, 721.5377, 172.854),
    (0.0, 0.0, 1.0),
)
#: ``(H, W)`` of KITTI's rectified images.
KITTI_IMAGE_SIZE: tuple[int, int] = (375, 1242)

_NEAR = 0.5 * T_MIN


def default_intrinsics(height: int = 128, width: int = 416, dtype: torch.dtype = torch.float64) -> Tensor:
    """KITTI camera 2 intrinsics rescaled to ``height x width``.

    Conventions:
        Pinhole ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, pixel centers at integers.

    Uses the library's one multi-scale rule,
    ``scale_intrinsics(K, (375 / height, 1242 / width))``.

    Args:
        height: image height.
        width: image width.
        dtype: floating dtype.

    Returns:
        ``(3, 3)`` intrinsics.

    Example:
        >>> K = default_intrinsics(128, 416)
        >>> [round(float(v), 3) for v in (K[0, 0], K[1, 1], K[0, 2], K[1, 2])]
        [241.674, 246.285, 203.835, 58.671]
    """
    check_positive_int(height, "height")
    check_positive_int(width, "width")
    K = torch.tensor(KITTI_INTRINSICS, dtype=dtype)
    return scale_intrinsics(K, (KITTI_IMAGE_SIZE[0] / height, KITTI_IMAGE_SIZE[1] / width))


@dataclass(frozen=True)
class RenderedFrame:
    """One rendered view (see the module notes for the conventions).

    Attributes:
        image: ``(3, H, W)`` RGB in ``[0, 1]``.
        depth: ``(1, H, W)`` camera z, positive.
        normals: ``(3, H, W)`` unit, camera frame, facing the camera.
        labels: ``(1, H, W)`` int64 ``primitive * 8 + face``.
        planar: ``(1, H, W)`` bool.
        albedo: ``(3, H, W)`` the unshaded texture.

    Example:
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


@dataclass(frozen=True)
class SyntheticSequence:
    """A rendered sequence with its exact ground truth.

    Attributes:
        images: ``(T, 3, H, W)`` RGB in ``[0, 1]``.
        depth: ``(T, 1, H, W)`` camera z.
        normals: ``(T, 3, H, W)`` unit camera-frame normals facing the camera.
        labels: ``(T, 1, H, W)`` int64 surface ids ``primitive * 8 + face``.
        planar: ``(T, 1, H, W)`` bool, planar surface hit.
        world_to_camera: ``(T, 4, 4)``.
        intrinsics: ``(3, 3)``.
        family: scene family.
        seed: scene seed.

    Example:
        >>> seq = render_sequence("street", 0, 2, height=16, width=52)
        >>> len(seq), seq.family, bool((seq.depth > 0).all())
        (2, 'street', True)
    """

    images: Tensor
    depth: Tensor
    normals: Tensor
    labels: Tensor
    planar: Tensor
    world_to_camera: Tensor
    intrinsics: Tensor
    family: str
    seed: int

    def __len__(self) -> int:
        return int(self.images.shape[0])

    def relative_pose(self, target: int, source: int) -> Tensor:
        """``T_target_to_source`` ``(4, 4)`` between two frames of the sequence.

        Args:
            target: target frame index.
            source: source frame index.

        Returns:
            The pose that :func:`depthnormal.geometry.inverse_warp` takes.

        Example:
            >>> seq = render_sequence("room", 0, 2, height=8, width=16)
            >>> torch.allclose(seq.relative_pose(1, 1), torch.eye(4), atol=1e-6)
            True
        """
        return relative_pose(self.world_to_camera, target, source)


def relative_pose(world_to_camera: Tensor, target: int | Tensor, source: int | Tensor) -> Tensor:
    r"""``T_target_to_source = T_cw[source] @ T_cw[target]^-1``.

    Conventions:
        The library's pose: it maps target-camera points into the source camera, as
        :func:`depthnormal.geometry.inverse_warp` expects.

    Args:
        world_to_camera: ``(T, 4, 4)`` world-to-camera transforms.
        target: an index or an int64 tensor of indices.
        source: an index or indices broadcasting with ``target``.

    Returns:
        ``(4, 4)`` for scalar indices, else ``(*shape, 4, 4)``.

    Example:
        >>> T = torch.eye(4).repeat(2, 1, 1)
        >>> T[1, 2, 3] = -1.0  # camera 1 is 1 m further forward
        >>> relative_pose(T, 0, 1)[2, 3].item()  # a target point is 1 m closer to the source
        -1.0
    """
    world_to_camera = check_tensor(world_to_camera, "world_to_camera")
    if world_to_camera.dim() != 3 or world_to_camera.shape[-2:] != (4, 4):
        raise ValueError(f"world_to_camera must have shape (T, 4, 4), got {tuple(world_to_camera.shape)}")
    t_idx = torch.as_tensor(target, device=world_to_camera.device)
    s_idx = torch.as_tensor(source, device=world_to_camera.device)
    t_idx, s_idx = torch.broadcast_tensors(t_idx, s_idx)
    shape = t_idx.shape
    out = world_to_camera[s_idx.reshape(-1)] @ invert_pose(world_to_camera[t_idx.reshape(-1)])
    return out.reshape(*shape, 4, 4)


def planar_interior(labels: Tensor, planar: Tensor) -> Tensor:
    """Pixels whose whole 3x3 neighborhood lies on one planar surface.

    Border pixels (with an incomplete neighborhood) are excluded.

    Args:
        labels: ``(B, 1, H, W)`` int64 surface ids.
        planar: ``(B, 1, H, W)`` bool planar flags.

    Returns:
        ``(B, 1, H, W)`` bool.

    Example:
        >>> labels = torch.zeros(1, 1, 4, 5, dtype=torch.int64)
        >>> labels[..., 4:] = 1
        >>> planar_interior(labels, torch.ones(1, 1, 4, 5, dtype=torch.bool))[0, 0].int()
        tensor([[0, 0, 0, 0, 0],
                [0, 1, 1, 0, 0],
                [0, 1, 1, 0, 0],
                [0, 0, 0, 0, 0]], dtype=torch.int32)
    """
    lab = labels.double()
    hi = F.max_pool2d(lab, 3, stride=1, padding=0)
    lo = -F.max_pool2d(-lab, 3, stride=1, padding=0)
    flat = F.pad((hi == lo).double(), (1, 1, 1, 1)) > 0
    all_planar = F.pad(-F.max_pool2d(-planar.double(), 3, stride=1, padding=0), (1, 1, 1, 1)) > 0
    return flat & all_planar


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
    z = torch.where(ok, points[..., 2], torch.ones_like(za[:, :1]))
    z = z.clamp_min(_NEAR)
    u = K[0, 0] * points[..., 0] / z + K[0, 2]
    v = K[1, 1] * points[..., 1] / z + K[1, 2]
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


def _bounds(primitives: Primitives, kind: int, local: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Oriented bounding boxes ``(center, rotation, half_size)`` of primitives of one kind."""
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
        Those of :func:`render_sequence`; pixel centers at integer coordinates, each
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
    origin = -(R.T @ t)
    r = pixel_rays(K, height, width)[0].reshape(3, -1)  # (3, N), camera z = 1
    d3 = r[0:1] * R[0][:, None] + r[1:2] * R[1][:, None] + R[2][:, None]  # world directions R^T r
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
    normal_c = (R[:, 0:1] * n3[0] + R[:, 1:2] * n3[1] + R[:, 2:3] * n3[2]).T  # R n_w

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


def render_sequence(
    family: str,
    seed: int,
    frames: int,
    height: int = 128,
    width: int = 416,
    *,
    intrinsics: Tensor | None = None,
    dtype: torch.dtype = torch.float32,
    device: torch.device | str | None = None,
    workers: int | None = None,
) -> SyntheticSequence:
    """Render ``frames`` frames of the ``family`` scene drawn from ``seed``.

    Conventions:
        OpenCV camera frame (x right, y down, z forward); depth is camera z, positive at
        every pixel; normals are unit, in the camera frame and face the camera; images
        in ``[0, 1]``; ``world_to_camera`` maps world points into each camera
        (:func:`relative_pose` gives the ``T_target_to_source`` the warping takes);
        labels are ``primitive * 8 + face``.

    Deterministic: equal arguments give identical tensors (no global random state is
    read, and the number of workers does not change any value); the scene is drawn in
    float64 and rendered in ``dtype``.

    Frames are independent, so on the CPU they are rendered by ``workers`` threads at
    once (torch releases the GIL inside its kernels). Most of the renderer's operations
    are too small for torch's own intra-op threads to help, so this is what uses several
    cores (on this project's 2-core machine about 1.6 times as many frames per second).

    Args:
        family: ``"street"`` or ``"room"``.
        seed: non-negative scene seed.
        frames: number of frames ``T``.
        height: image height ``H``.
        width: image width ``W``.
        intrinsics: ``(3, 3)`` camera, default :func:`default_intrinsics` ``(H, W)``.
        dtype: ``torch.float32`` or ``torch.float64``.
        device: where to render, default CPU.
        workers: threads rendering frames concurrently; default ``torch.get_num_threads()``
            (so ``torch.set_num_threads(1)`` renders serially); always 1 off the CPU.

    Returns:
        A :class:`SyntheticSequence`.

    Raises:
        ValueError: on an unknown family, negative seed, non-positive sizes or bad intrinsics.
        TypeError: on wrongly typed arguments.

    Example:
        >>> seq = render_sequence("street", 0, 3, height=16, width=52)
        >>> seq.images.shape, seq.depth.shape, seq.world_to_camera.shape
        (torch.Size([3, 3, 16, 52]), torch.Size([3, 1, 16, 52]), torch.Size([3, 4, 4]))
    """
    if family not in FAMILIES:
        raise ValueError(f"family must be one of {list(FAMILIES)}, got {family!r}")
    check_positive_int(frames, "frames")
    check_positive_int(height, "height")
    check_positive_int(width, "width")
    if dtype not in (torch.float32, torch.float64):
        raise TypeError(f"dtype must be torch.float32 or torch.float64, got {dtype}")
    scene = make_scene(family, seed, frames).to(dtype, device)
    if intrinsics is None:
        K = default_intrinsics(height, width, dtype).to(scene.primitives.device)
    else:
        K = check_tensor(intrinsics, "intrinsics").to(dtype=dtype, device=scene.primitives.device)
        if K.shape != (3, 3):
            raise ValueError(f"intrinsics must have shape (3, 3), got {tuple(K.shape)}")
    poses = scene.trajectory.world_to_camera(frames).to(dtype=dtype, device=scene.primitives.device)
    if workers is None:
        workers = torch.get_num_threads()
    check_positive_int(workers, "workers")
    workers = min(workers, frames) if scene.primitives.device.type == "cpu" else 1
    if workers > 1:
        with ThreadPoolExecutor(workers) as pool:
            rendered = list(
                pool.map(lambda i: render_frame(scene, poses[i], K, height, width), range(frames))
            )
    else:
        rendered = [render_frame(scene, poses[i], K, height, width) for i in range(frames)]
    return SyntheticSequence(
        images=torch.stack([f.image for f in rendered]),
        depth=torch.stack([f.depth for f in rendered]),
        normals=torch.stack([f.normals for f in rendered]),
        labels=torch.stack([f.labels for f in rendered]),
        planar=torch.stack([f.planar for f in rendered]),
        world_to_camera=poses,
        intrinsics=K,
        family=family,
        seed=seed,
    )
