"""SfMLearner's prepared training format (the tree is in :mod:`depthnormal.synthetic.export`)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np

from depthnormal._checks import check_sequence_length
from depthnormal.synthetic.export._images import _save_image
from depthnormal.synthetic.sequence import SyntheticSequence
from depthnormal.viz import to_uint8


def sfmlearner_folder(sequence: SyntheticSequence) -> str:
    """Folder name of a sequence in the SfMLearner tree: ``<family>_<seed, 7 digits>``.

    Args:
        sequence: a rendered sequence.

    Returns:
        The name.

    Example:
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import sfmlearner_folder
        >>> sfmlearner_folder(render_sequence("room", 12, 1, height=4, width=8))
        'room_0000012'
    """
    return f"{sequence.family}_{sequence.seed:07d}"


def write_sfmlearner(
    root: str | os.PathLike,
    sequences: Sequence[SyntheticSequence],
    *,
    sequence_length: int = 3,
    val_fraction: float = 0.25,
    image_format: Literal["jpg", "png"] = "jpg",
    quality: int = 95,
) -> dict[str, list[str]]:
    """Write sequences in SfMLearner's prepared-data format (module notes).

    Args:
        root: output folder (created).
        sequences: rendered sequences, each with at least ``sequence_length`` frames and
            a distinct ``(family, seed)``.
        sequence_length: frames per snippet, odd and >= 3.
        val_fraction: share of the sequences (the last ones) listed in ``val.txt``;
            at least one sequence stays in training and, when there are two or more
            sequences and the fraction is positive, at least one goes to validation.
        image_format: ``"jpg"`` (as SfMLearner) or ``"png"`` (lossless).
        quality: JPEG quality.

    Returns:
        ``{"train": [...], "val": [...]}``, the lines written to ``train.txt`` and ``val.txt``.

    Raises:
        ValueError: on bad options, a too short sequence or repeated folder names.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_sfmlearner
        >>> seqs = [render_sequence("room", s, 3, height=8, width=16) for s in (0, 1)]
        >>> with tempfile.TemporaryDirectory() as d:
        ...     write_sfmlearner(d, seqs, val_fraction=0.5)
        {'train': ['room_0000000 000001'], 'val': ['room_0000001 000001']}
    """
    check_sequence_length(sequence_length)
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must lie in [0, 1), got {val_fraction}")
    if image_format not in ("jpg", "png"):
        raise ValueError(f"image_format must be 'jpg' or 'png', got {image_format!r}")
    if len(sequences) == 0:
        raise ValueError("sequences must not be empty")
    names = [sfmlearner_folder(s) for s in sequences]
    if len(set(names)) != len(names):
        raise ValueError(f"sequences must have distinct (family, seed), got folders {names}")
    n_val = min(
        len(sequences) - 1,
        max(1 if val_fraction > 0 and len(sequences) > 1 else 0, round(val_fraction * len(sequences))),
    )
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    half = sequence_length // 2
    lists: dict[str, list[str]] = {"train": [], "val": []}
    for k, (seq, name) in enumerate(zip(sequences, names, strict=True)):
        if len(seq) < sequence_length:
            raise ValueError(
                f"sequence {name} has {len(seq)} frames, fewer than sequence_length={sequence_length}"
            )
        folder = root / name
        folder.mkdir(exist_ok=True)
        K = seq.intrinsics.double().cpu().numpy()
        cam = ",".join(repr(float(v)) for v in K.ravel())
        frames = [to_uint8(im) for im in seq.images]
        split = "val" if k >= len(sequences) - n_val else "train"
        for t in range(half, len(seq) - half):
            strip = np.concatenate(frames[t - half : t + half + 1], axis=1)
            _save_image(folder / f"{t:06d}.{image_format}", strip, image_format, quality)
            (folder / f"{t:06d}_cam.txt").write_text(cam + "\n")
            lists[split].append(f"{name} {t:06d}")
    for split, lines in lists.items():
        (root / f"{split}.txt").write_text("".join(line + "\n" for line in lines))
    return lists
