r"""Torch datasets of synthetic video: training snippets and a held-out evaluation set.

Both pre-render their sequences once, in memory, with
:func:`depthnormal.synthetic.render_sequence`.

**Seeds.** Sequence ``i`` of a training set uses seed ``base_seed + i``
(:func:`train_seeds`); scene ``i`` of an evaluation set uses
``EVAL_SEED_OFFSET + base_seed + i`` (:func:`eval_seeds`), with
``EVAL_SEED_OFFSET = 10**6``. Training seeds must stay below ``10**6`` and evaluation
seeds below ``2 * 10**6``, so the two ranges never overlap and no evaluation scene is
ever a training scene, whatever ``base_seed`` and sizes are chosen. Families alternate
over the sequences in the order given (``families[i % len(families)]``).

**Poses.** ``poses`` are ``T_target_to_source`` ``(S, 4, 4)``, one per source frame, the
pose :func:`depthnormal.geometry.inverse_warp` takes: ``inverse_warp(sources[k], depth,
poses[k], intrinsics)`` reproduces ``target`` where valid and unoccluded.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch.utils.data import Dataset

from depthnormal._checks import check_positive_int, check_sequence_length
from depthnormal.synthetic.scene import FAMILIES
from depthnormal.synthetic.sequence import SyntheticSequence, relative_pose, render_sequence

#: Offset of the evaluation seeds; training seeds lie below it.
EVAL_SEED_OFFSET: int = 10**6


def _check_seed_range(base_seed: int, count: int, name: str) -> None:
    if isinstance(base_seed, bool) or not isinstance(base_seed, int):
        raise TypeError(f"base_seed must be an int, got {type(base_seed).__name__}")
    if base_seed < 0:
        raise ValueError(f"base_seed must be >= 0, got {base_seed}")
    if base_seed + count > EVAL_SEED_OFFSET:
        raise ValueError(
            f"base_seed + {name} must be <= {EVAL_SEED_OFFSET} so that training and evaluation seeds "
            f"stay disjoint, got {base_seed} + {count}"
        )


def train_seeds(count: int, base_seed: int = 0) -> list[int]:
    """Seeds of the training sequences: ``base_seed, base_seed + 1, ...`` (below ``10**6``).

    Args:
        count: number of sequences.
        base_seed: first seed.

    Returns:
        The seeds.

    Raises:
        ValueError: if the range would reach the evaluation seeds.

    Example:
        >>> from depthnormal.synthetic import train_seeds
        >>> train_seeds(3, base_seed=5)
        [5, 6, 7]
    """
    check_positive_int(count, "count")
    _check_seed_range(base_seed, count, "count")
    return [base_seed + i for i in range(count)]


def eval_seeds(count: int, base_seed: int = 0) -> list[int]:
    """Seeds of the held-out evaluation scenes: ``10**6 + base_seed + i``.

    Args:
        count: number of scenes.
        base_seed: offset within the evaluation range.

    Returns:
        The seeds, all in ``[10**6, 2 * 10**6)``.

    Example:
        >>> from depthnormal.synthetic import eval_seeds
        >>> eval_seeds(2)
        [1000000, 1000001]
    """
    check_positive_int(count, "count")
    _check_seed_range(base_seed, count, "count")
    return [EVAL_SEED_OFFSET + base_seed + i for i in range(count)]


def _check_families(families: Sequence[str]) -> tuple[str, ...]:
    if isinstance(families, str):
        families = (families,)
    families = tuple(families)
    if not families:
        raise ValueError("families must not be empty")
    for f in families:
        if f not in FAMILIES:
            raise ValueError(f"families must contain only {list(FAMILIES)}, got {f!r}")
    return families


def _render_all(
    seeds: list[int],
    families: tuple[str, ...],
    frames: int,
    height: int,
    width: int,
    dtype: torch.dtype,
    progress: bool,
    what: str,
) -> list[SyntheticSequence]:
    jobs = [(families[i % len(families)], seed) for i, seed in enumerate(seeds)]
    if progress:
        from tqdm.auto import tqdm  # optional: pip install depthnormal[sfm]

        jobs = tqdm(jobs, desc=f"rendering {what}", unit="seq")
    return [render_sequence(f, s, frames, height, width, dtype=dtype) for f, s in jobs]


class SyntheticSnippets(Dataset):
    """Training snippets: a target frame, its neighbors as sources, and exact ground truth.

    Conventions:
        ``poses[k]`` is ``T_target_to_source`` for ``sources[k]``; images in ``[0, 1]``;
        depth is camera z; normals unit and camera-facing.

    Renders ``num_sequences`` sequences of ``frames_per_sequence`` frames on
    construction. Item ``j`` is the snippet of sequence ``j // k`` centered on frame
    ``half + j % k``, with ``half = (sequence_length // 2) * frame_stride`` and
    ``k = frames_per_sequence - 2 * half`` snippets per sequence. Sources are the
    frames ``t - half, ..., t - frame_stride, t + frame_stride, ..., t + half`` in
    that order (SfMLearner's order).

    Args:
        num_sequences: sequences to render.
        frames_per_sequence: frames per sequence, at least ``sequence_length``.
        sequence_length: frames per snippet, odd and >= 3 (target in the middle).
        height: image height (e.g. 64 or 128).
        width: image width (e.g. 208 or 416).
        families: scene families, cycled over the sequences.
        base_seed: seed of sequence 0 (see the module notes).
        frame_stride: frames between neighboring snippet frames. The ``room``
            camera moves a few centimetres per frame, under a pixel of parallax at
            64x208; a stride widens the baseline, as NYUv2 training subsamples frames.
        dtype: floating dtype of the tensors.
        progress: show a tqdm progress bar while rendering.

    Item (a dict):
        ``target`` ``(3, H, W)``; ``sources`` ``(S, 3, H, W)``; ``intrinsics`` ``(3, 3)``;
        ``depth`` ``(1, H, W)`` and ``normals`` ``(3, H, W)`` of the target;
        ``poses`` ``(S, 4, 4)`` ``T_target_to_source``; ``seed`` and ``frame`` (ints).

    Example:
        >>> from depthnormal.synthetic import SyntheticSnippets
        >>> data = SyntheticSnippets(1, 4, height=8, width=26)
        >>> len(data), data[0]["sources"].shape, data[0]["poses"].shape
        (2, torch.Size([2, 3, 8, 26]), torch.Size([2, 4, 4]))
    """

    def __init__(
        self,
        num_sequences: int = 4,
        frames_per_sequence: int = 10,
        sequence_length: int = 3,
        height: int = 128,
        width: int = 416,
        *,
        families: Sequence[str] = FAMILIES,
        base_seed: int = 0,
        frame_stride: int = 1,
        dtype: torch.dtype = torch.float32,
        progress: bool = False,
    ) -> None:
        check_positive_int(num_sequences, "num_sequences")
        check_positive_int(frames_per_sequence, "frames_per_sequence")
        check_positive_int(sequence_length, "sequence_length")
        check_positive_int(frame_stride, "frame_stride")
        check_sequence_length(sequence_length)
        span = (sequence_length - 1) * frame_stride + 1
        if frames_per_sequence < span:
            raise ValueError(
                f"frames_per_sequence must be >= (sequence_length - 1) * frame_stride + 1 ({span}), "
                f"got {frames_per_sequence}"
            )
        self.families = _check_families(families)
        self.seeds = train_seeds(num_sequences, base_seed)
        self.sequence_length = sequence_length
        self.frame_stride = frame_stride
        self.half = (sequence_length // 2) * frame_stride
        self.per_sequence = frames_per_sequence - 2 * self.half
        self.sequences = _render_all(
            self.seeds,
            self.families,
            frames_per_sequence,
            height,
            width,
            dtype,
            progress,
            "training sequences",
        )
        offsets = [o for o in range(-self.half, self.half + 1, frame_stride) if o != 0]
        self._offsets = torch.tensor(offsets)

    def __len__(self) -> int:
        return len(self.sequences) * self.per_sequence

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not -len(self) <= index < len(self):
            raise IndexError(f"index must be in [-{len(self)}, {len(self)}), got {index}")
        index %= len(self)
        seq = self.sequences[index // self.per_sequence]
        t = self.half + index % self.per_sequence
        sources = t + self._offsets
        return {
            "target": seq.images[t],
            "sources": seq.images[sources],
            "intrinsics": seq.intrinsics,
            "depth": seq.depth[t],
            "normals": seq.normals[t],
            "poses": relative_pose(seq.world_to_camera, torch.full_like(sources, t), sources),
            "seed": seq.seed,
            "frame": t,
        }


class SyntheticEvaluation(Dataset):
    """Held-out frames with exact depth and normals, from seeds disjoint from training.

    Args:
        num_scenes: scenes to render (seeds :func:`eval_seeds`).
        frames_per_scene: consecutive frames rendered per scene.
        height: image height.
        width: image width.
        families: scene families, cycled over the scenes.
        base_seed: offset within the evaluation seed range.
        dtype: floating dtype.
        progress: show a tqdm progress bar while rendering.

    Item (a dict):
        ``image`` ``(3, H, W)``; ``depth`` ``(1, H, W)`` (positive everywhere);
        ``normals`` ``(3, H, W)`` (unit, camera-facing); ``planar`` ``(1, H, W)`` bool
        (planar surface); ``intrinsics`` ``(3, 3)``; ``seed`` and ``frame`` (ints).

    Example:
        >>> from depthnormal.synthetic import SyntheticEvaluation
        >>> data = SyntheticEvaluation(2, height=8, width=26, families=("room",))
        >>> len(data), data[1]["seed"], data[0]["depth"].shape
        (2, 1000001, torch.Size([1, 8, 26]))
    """

    def __init__(
        self,
        num_scenes: int = 8,
        frames_per_scene: int = 1,
        height: int = 128,
        width: int = 416,
        *,
        families: Sequence[str] = FAMILIES,
        base_seed: int = 0,
        dtype: torch.dtype = torch.float32,
        progress: bool = False,
    ) -> None:
        check_positive_int(num_scenes, "num_scenes")
        check_positive_int(frames_per_scene, "frames_per_scene")
        self.families = _check_families(families)
        self.seeds = eval_seeds(num_scenes, base_seed)
        self.frames_per_scene = frames_per_scene
        self.sequences = _render_all(
            self.seeds, self.families, frames_per_scene, height, width, dtype, progress, "evaluation scenes"
        )

    def __len__(self) -> int:
        return len(self.sequences) * self.frames_per_scene

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not -len(self) <= index < len(self):
            raise IndexError(f"index must be in [-{len(self)}, {len(self)}), got {index}")
        index %= len(self)
        seq = self.sequences[index // self.frames_per_scene]
        t = index % self.frames_per_scene
        return {
            "image": seq.images[t],
            "depth": seq.depth[t],
            "normals": seq.normals[t],
            "planar": seq.planar[t],
            "intrinsics": seq.intrinsics,
            "seed": seq.seed,
            "frame": t,
        }
