"""Synthetic scenes trained beside a video: a prior that tells near from far.

A slow hand-held video admits a depth with near and far swapped, which its frames
cannot tell from the true one (the small-motion ambiguity: a slightly different
rotation with the opposite translation explains the same flow). Snippets of synthetic
scenes whose camera moves forward break the tie: a camera that advances sees near
points flow outward faster than far ones, which no rotation imitates.
:func:`with_synthetic_prior` shuffles such snippets in with the video's: synthetic
street sequences (a car driving about a metre a frame), synthetic rooms walked
through (:func:`walked_rooms`), or both.
"""

from __future__ import annotations

import dataclasses
import typing
from typing import TYPE_CHECKING

import torch
from torch import Tensor
from torch.utils.data import ConcatDataset, Dataset

from depthnormal._checks import check_positive_int, check_sequence_length
from depthnormal.sfm.config import PriorScenes

if TYPE_CHECKING:
    from depthnormal.synthetic import Scene

__all__ = ["PRIOR_FRAMES", "PRIOR_ROOM_SEEDS", "WALK_STEP", "walked_rooms", "with_synthetic_prior"]

#: Frames per sequence of the synthetic prior.
PRIOR_FRAMES = 10

#: How far the camera of :func:`walked_rooms` advances each frame, in metres: over
#: :data:`PRIOR_FRAMES` frames it stays inside the 1.4 m that every room keeps free in
#: front of its starting point.
WALK_STEP = 0.12

#: The first seed of the rooms of :func:`walked_rooms`, far from the seeds a user or
#: the benchmarks render rooms from.
PRIOR_ROOM_SEEDS = 500_000

#: Room seeds advance by a prime, so that runs with neighbouring seeds draw different rooms.
_ROOM_SEED_STRIDE = 7919

#: What a training item needs; the synthetic scenes also carry ground truth, which
#: frames have not, and a batch holds the keys its items share.
_SNIPPET_KEYS = ("target", "sources", "intrinsics")


class _Snippets(Dataset):
    """The training keys of another dataset's items."""

    def __init__(self, data: Dataset) -> None:
        self.data = data

    def __len__(self) -> int:
        return len(self.data)  # type: ignore[arg-type]

    def __getitem__(self, index: int) -> dict[str, Tensor]:
        item = self.data[index]
        return {key: item[key] for key in _SNIPPET_KEYS}


def _walked_room(seed: int) -> Scene:
    """The room of ``seed``, its hand-held camera walking :data:`WALK_STEP` a frame to the far wall."""
    from depthnormal.synthetic import make_scene

    scene = make_scene("room", seed)
    walking = dataclasses.replace(scene.trajectory, velocity=(0.0, 0.0, WALK_STEP))
    return dataclasses.replace(scene, trajectory=walking)


def walked_rooms(
    count: int,
    size: tuple[int, int],
    intrinsics: Tensor,
    *,
    sequence_length: int = 3,
    seed: int = 0,
) -> list[dict[str, Tensor]]:
    """Snippets of ``count`` synthetic rooms, each seen by a camera walking into it.

    Each room is the ``room`` family's scene of seed
    ``PRIOR_ROOM_SEEDS + seed + 7919 * i`` (:func:`~depthnormal.synthetic.make_scene`)
    with its hand-held camera, which sways but stays put, advancing
    :data:`WALK_STEP` metres a frame towards the far wall; :data:`PRIOR_FRAMES`
    frames are rendered in float32 at ``size`` through ``intrinsics`` (a video's
    camera at the training size, say), without noise. A room prior at the room
    camera's own pace did not order depth on slow hand-held video; the forward
    motion does (the *A prior from other scenes* section of the own-video tutorial).

    Args:
        count: rooms to render.
        size: ``(H, W)`` of the frames.
        intrinsics: ``(3, 3)`` camera at ``size``.
        sequence_length: frames per snippet, odd and >= 3; the sources of target ``t``
            are ``t - half, ..., t - 1, t + 1, ..., t + half`` (``half =
            sequence_length // 2``), as :class:`~depthnormal.synthetic.SyntheticSnippets`
            orders them.
        seed: moves every room's seed.

    Returns:
        ``count * (PRIOR_FRAMES - sequence_length + 1)`` items with ``target``
        ``(3, H, W)``, ``sources`` ``(sequence_length - 1, 3, H, W)`` and
        ``intrinsics`` ``(3, 3)``, room by room.

    Raises:
        ValueError: on a non-positive count or size, an even or short
            ``sequence_length``, one longer than :data:`PRIOR_FRAMES`, intrinsics not
            ``(3, 3)``, or a negative seed.

    Example:
        >>> import torch
        >>> from depthnormal.sfm.data import walked_rooms
        >>> K = torch.tensor([[20.0, 0.0, 15.5], [0.0, 20.0, 11.5], [0.0, 0.0, 1.0]])
        >>> rooms = walked_rooms(1, (24, 32), K)
        >>> len(rooms), tuple(rooms[0]["sources"].shape)
        (8, (2, 3, 24, 32))
    """
    from depthnormal.synthetic import render_frame

    check_positive_int(count, "count")
    check_sequence_length(sequence_length)
    for name, value in zip(("height", "width"), size, strict=True):
        check_positive_int(value, name)
    if sequence_length > PRIOR_FRAMES:
        raise ValueError(f"sequence_length must be <= {PRIOR_FRAMES}, got {sequence_length}")
    if tuple(intrinsics.shape) != (3, 3):
        raise ValueError(f"intrinsics must have shape (3, 3), got {tuple(intrinsics.shape)}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    K = intrinsics.detach().to("cpu", torch.float32)
    half = sequence_length // 2
    items = []
    for i in range(count):
        scene = _walked_room(PRIOR_ROOM_SEEDS + seed + _ROOM_SEED_STRIDE * i).to(torch.float32)
        poses = scene.trajectory.world_to_camera(PRIOR_FRAMES).to(torch.float32)
        images = [render_frame(scene, poses[k], K, *size).image for k in range(PRIOR_FRAMES)]
        for t in range(half, PRIOR_FRAMES - half):
            before = [images[t - d] for d in range(half, 0, -1)]
            sources = before + [images[t + d] for d in range(1, half + 1)]
            items.append({"target": images[t], "sources": torch.stack(sources), "intrinsics": K})
    return items


def with_synthetic_prior(
    frames: Dataset,
    sequences: int,
    size: tuple[int, int],
    *,
    sequence_length: int = 3,
    seed: int = 0,
    scenes: PriorScenes = "street",
) -> Dataset:
    """A video's snippets, then those of ``sequences`` synthetic sequences of each kind.

    ``scenes="street"``: street sequences of :data:`PRIOR_FRAMES` frames rendered at
    ``size`` ``(H, W)`` through the renderer's default camera, with snippets of
    ``sequence_length`` frames at frame stride 1 (the street camera moves about a
    metre a frame), seeds from ``seed``. ``"rooms"``: :func:`walked_rooms`, through
    the camera of the video's first snippet. ``"street+rooms"``: ``sequences`` of
    each, the street's first. Items keep ``target``, ``sources`` and ``intrinsics``
    only. The training sampler shuffles over all, so batches mix them in proportion
    to their numbers of snippets. :func:`build_datasets` calls it for
    ``TrainConfig.prior_sequences`` and ``prior_scenes``.

    Example:
        >>> video = [{"target": 0, "sources": 0, "intrinsics": 0, "name": "000001"}]
        >>> data = with_synthetic_prior(video, 2, (16, 48))
        >>> len(data), sorted(data[0]), tuple(data[1]["sources"].shape)
        (17, ['intrinsics', 'sources', 'target'], (2, 3, 16, 48))
    """
    from depthnormal.synthetic import SyntheticSnippets

    if scenes not in typing.get_args(PriorScenes):
        raise ValueError(f"scenes must be one of {typing.get_args(PriorScenes)}, got {scenes!r}")
    parts: list[Dataset] = [_Snippets(frames)]
    if scenes in ("street", "street+rooms"):
        street = SyntheticSnippets(
            sequences,
            PRIOR_FRAMES,
            sequence_length,
            size[0],
            size[1],
            families=("street",),
            base_seed=seed,
        )
        parts.append(_Snippets(street))
    if scenes in ("rooms", "street+rooms"):
        camera = frames[0]["intrinsics"]
        rooms = walked_rooms(sequences, size, camera, sequence_length=sequence_length, seed=seed)
        parts.append(rooms)  # type: ignore[arg-type]
    return ConcatDataset(parts)
