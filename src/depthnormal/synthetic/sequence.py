r"""Synthetic monocular video: a scene family's frames along its camera path, with ground truth.

:func:`render_sequence` draws a scene of a family (``"street"`` or ``"room"``, see
:func:`depthnormal.synthetic.make_scene`) from a seed and ray-casts its frames in pure
torch (:func:`depthnormal.synthetic.render_frame`).

Conventions:
    Those of :doc:`/conventions`:

    * ``images`` ``(T, 3, H, W)`` RGB in ``[0, 1]``; Lambertian, view-independent
      shading, so a surface point has the same color in every frame;
    * ``depth`` ``(T, 1, H, W)``: camera z of the first surface hit (not the ray length),
      finite and positive at every pixel (the scenes are closed);
    * ``normals`` ``(T, 3, H, W)``: unit normals in the camera frame, facing the camera
      (:math:`N \cdot K^{-1}[u, v, 1]^T < 0`); a fronto-parallel wall is ``(0, 0, -1)``;
    * ``labels`` ``(T, 1, H, W)`` int64 surface ids, ``primitive * 8 + face`` (see
      :mod:`depthnormal.synthetic.shapes` for the faces), and ``planar``
      ``(T, 1, H, W)`` bool: whether the surface hit is planar. A pixel whose 3x3
      neighborhood has one planar label is a planar interior (:func:`planar_interior`);
    * ``world_to_camera`` ``(T, 4, 4)``: :math:`X_c = R X_w + t`; the pose the library's
      warping takes is :math:`T_{t \to s} = T_{cw}[s]\, T_{cw}[t]^{-1}`
      (:func:`relative_pose`);
    * ``intrinsics`` ``(3, 3)``: by default KITTI's camera 2 (``fx = fy = 721.5377``,
      ``cx = 609.5593``, ``cy = 172.854`` at 1242 x 375) rescaled to ``H x W`` with
      :func:`depthnormal.geometry.scale_intrinsics` (:func:`default_intrinsics`); any
      pinhole matrix may be given.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal._checks import check_positive_int, check_tensor
from depthnormal.geometry import invert_pose, scale_intrinsics
from depthnormal.synthetic.families import FAMILIES, make_scene
from depthnormal.synthetic.render import render_frame

#: KITTI raw camera 2 (``P_rect_02`` of 2011_09_26) at its full size.
KITTI_INTRINSICS: tuple[tuple[float, float, float], ...] = (
    (721.5377, 0.0, 609.5593),
    (0.0, 721.5377, 172.854),
    (0.0, 0.0, 1.0),
)
#: ``(H, W)`` of KITTI's rectified images.
KITTI_IMAGE_SIZE: tuple[int, int] = (375, 1242)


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
        >>> from depthnormal.synthetic import default_intrinsics
        >>> K = default_intrinsics(128, 416)
        >>> [round(float(v), 3) for v in (K[0, 0], K[1, 1], K[0, 2], K[1, 2])]
        [241.674, 246.285, 203.835, 58.671]
    """
    check_positive_int(height, "height")
    check_positive_int(width, "width")
    K = torch.tensor(KITTI_INTRINSICS, dtype=dtype)
    return scale_intrinsics(K, (KITTI_IMAGE_SIZE[0] / height, KITTI_IMAGE_SIZE[1] / width))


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
        >>> from depthnormal.synthetic import render_sequence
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
        >>> from depthnormal.synthetic import relative_pose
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
        >>> from depthnormal.synthetic import planar_interior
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
    once (torch releases the GIL inside its kernels); most of the renderer's operations
    are too small for torch's own intra-op threads to help.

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
        >>> from depthnormal.synthetic import render_sequence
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
