"""KITTI in SfMLearner's prepared format: training snippets and validation ground truth.

**The format** (SfMLearner, Zhou et al. 2017), written by
:func:`~depthnormal.sfm.data.prepare_kitti` (and, from synthetic scenes, by
:func:`~depthnormal.synthetic.export.write_sfmlearner`): one folder per drive and
camera (``2011_09_26_drive_0001_sync_02``), in it one horizontal strip per snippet
(``0000000042.jpg``: the ``L`` frames side by side in time order, the target in
the middle) and its intrinsics (``0000000042_cam.txt``: the 9 entries of K,
row-major, comma-separated, at the strip's frame size), plus ``train.txt`` and
``val.txt`` at the root listing ``folder frame`` lines. Validation snippets may
have the Velodyne ground truth at the strip's frame size (``0000000042_depth.npy``,
0 without a laser point).

Frames of another size than requested are resized bilinearly with anti-aliasing
and ``align_corners=False``, their intrinsics with the library's one rule,
:func:`~depthnormal.geometry.scale_intrinsics`.

**Checks.** Opening a split reads its list and every ``cam.txt`` it names, and checks
that every strip exists, before any work: a line that is not ``folder frame``, a
``cam.txt`` that is not 9 numbers or not pinhole intrinsics (finite, positive focal
lengths, zero skew, last row ``0, 0, 1``), a missing strip or ``cam.txt`` stop there.
An item whose strip is not a readable image, is not ``L`` frames wide, or whose
ground truth is not a ``.npy`` depth map of the frame's shape stops when it is read.
Each raises :class:`~depthnormal.formats.DataFileError` (a :class:`ValueError`) or
:class:`FileNotFoundError` with a one-line message naming the file (and the line of
the list).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from torch import Tensor
from torch.utils.data import Dataset

from depthnormal._checks import check_sequence_length
from depthnormal.formats import DataFileError
from depthnormal.formats._files import pinhole_problem, read_text
from depthnormal.geometry.camera import scale_intrinsics
from depthnormal.sfm.data._io import evaluation_item, image_size, read_ground_truth, read_image, resize


class _NoItemsError(ValueError):
    """A split that lists nothing usable (empty, or no ground truth): not a malformed file."""


def _read_cam(path: Path) -> Tensor:
    """The ``(3, 3)`` intrinsics of a ``cam.txt``: 9 comma-separated numbers, row-major."""
    text = read_text(path)
    fields = [v.strip() for v in text.replace("\n", ",").split(",") if v.strip()]
    try:
        values = [float(v) for v in fields]
    except ValueError:
        raise DataFileError(
            path, f"must hold 9 comma-separated numbers (the intrinsics), got {text.strip()[:80]!r}"
        ) from None
    if len(values) != 9:
        raise DataFileError(path, f"must hold 9 comma-separated intrinsics, got {len(values)} values")
    K = np.array(values, dtype=np.float64).reshape(3, 3)
    problem = pinhole_problem(K)
    if problem is not None:
        raise DataFileError(path, f"the intrinsics {problem}")
    return torch.tensor(values, dtype=torch.float32).view(3, 3)


def _read_list(listing: Path) -> list[tuple[int, str, str]]:
    """``(line number, folder, frame)`` of each non-blank line of a split list."""
    items = []
    for number, line in enumerate(read_text(listing).splitlines(), 1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != 2:
            raise DataFileError(
                listing, f"a line must be 'folder frame' (2 fields), got {line.strip()[:80]!r}", line=number
            )
        if any(f in (".", "..") or "/" in f or "\\" in f for f in fields):
            raise DataFileError(
                listing, f"folder and frame must be names, not paths, got {line.strip()[:80]!r}", line=number
            )
        items.append((number, fields[0], fields[1]))
    return items


class KittiPrepared(Dataset):
    """Training snippets in SfMLearner's prepared format (see the module notes).

    Args:
        root: the prepared root (holds ``train.txt`` / ``val.txt``).
        split: ``"train"`` or ``"val"``.
        sequence_length: frames per strip (odd, at least 3).
        size: ``(H, W)`` to return; strips of another frame size are resized and
            their intrinsics rescaled.

    Item (a dict): ``target`` ``(3, H, W)``, ``sources`` ``(S, 3, H, W)`` (frames in
    time order without the target), ``intrinsics`` ``(3, 3)``.

    Raises:
        FileNotFoundError: if the split list, a strip or a ``cam.txt`` it names is missing.
        ~depthnormal.formats.DataFileError: if a line of the list or a ``cam.txt`` is malformed (here), or a
            strip is not a readable image ``sequence_length`` frames wide (when read).
        ValueError: if the split is empty.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_sfmlearner
        >>> with tempfile.TemporaryDirectory() as d:
        ...     sequence = render_sequence("street", 0, 4, height=16, width=48)
        ...     _ = write_sfmlearner(d, [sequence], val_fraction=0)
        ...     item = KittiPrepared(d, "train", size=(8, 24))[0]
        >>> tuple(item["target"].shape), tuple(item["sources"].shape), tuple(item["intrinsics"].shape)
        ((3, 8, 24), (2, 3, 8, 24), (3, 3))
    """

    def __init__(
        self,
        root: str | os.PathLike[str],
        split: Literal["train", "val"] = "train",
        sequence_length: int = 3,
        size: tuple[int, int] | None = None,
    ) -> None:
        self.root = Path(root)
        if split not in ("train", "val"):
            raise ValueError(f"split must be 'train' or 'val', got {split!r}")
        check_sequence_length(sequence_length)
        listing = self.root / f"{split}.txt"
        if not listing.is_file():
            raise FileNotFoundError(f"{listing} not found: run depthnormal prepare-kitti first")
        listed = _read_list(listing)
        if not listed:
            raise _NoItemsError(f"{listing} lists no snippets")
        self.items = [(folder, frame) for _, folder, frame in listed]
        self._strips: list[Path] = []
        self._intrinsics: list[Tensor] = []
        for number, folder, frame in listed:
            self._strips.append(self._find_strip(listing, number, folder, frame))
            cam = self.root / folder / f"{frame}_cam.txt"
            if not cam.is_file():
                raise FileNotFoundError(
                    f"{listing}, line {number}: {cam} not found (the snippet's intrinsics)"
                )
            self._intrinsics.append(_read_cam(cam))
        self.sequence_length = sequence_length
        self.size = size

    def __len__(self) -> int:
        return len(self.items)

    def _find_strip(self, listing: Path, number: int, folder: str, frame: str) -> Path:
        for ext in ("jpg", "png"):
            path = self.root / folder / f"{frame}.{ext}"
            if path.is_file():
                return path
        raise FileNotFoundError(
            f"{listing}, line {number}: no strip {folder}/{frame}.jpg or .png under {self.root}"
        )

    def _frame_width(self, path: Path, total_w: int) -> int:
        if total_w % self.sequence_length:
            raise DataFileError(
                path,
                f"strip width {total_w} is not a multiple of sequence_length {self.sequence_length}",
            )
        return total_w // self.sequence_length

    def image_size(self, index: int) -> tuple[int, int]:
        """``(h, w)`` of the frames of snippet ``index`` as stored, from the strip's header."""
        path = self._strips[index]
        h, total_w = image_size(path)
        return h, self._frame_width(path, total_w)

    def strip_path(self, index: int) -> Path:
        """The strip file of snippet ``index``."""
        return self._strips[index]

    def frames(self, index: int) -> tuple[Tensor, Tensor]:
        """All frames ``(L, 3, h, w)`` of snippet ``index`` at the stored size, and its K."""
        path = self._strips[index]
        strip = read_image(path)
        h, total_w = strip.shape[-2:]
        w = self._frame_width(path, total_w)
        frames = strip.view(3, h, self.sequence_length, w).permute(2, 0, 1, 3).contiguous()
        return frames, self._intrinsics[index].clone()

    def __getitem__(self, index: int) -> dict[str, Any]:
        frames, K = self.frames(index)
        h, w = frames.shape[-2:]
        if self.size is not None and (h, w) != tuple(self.size):
            frames = resize(frames, self.size)
            K = scale_intrinsics(K, (h / self.size[0], w / self.size[1]))
        half = self.sequence_length // 2
        order = [i for i in range(self.sequence_length) if i != half]
        return {"target": frames[half], "sources": frames[order], "intrinsics": K}


class KittiPreparedEvaluation(Dataset):
    """Snippets of a prepared split that have Velodyne ground truth, as an evaluation set.

    Args:
        root: the prepared root.
        split: the split whose snippets with ``*_depth.npy`` are used.
        sequence_length: frames per strip.

    Item: ``image`` (the target) ``(3, H, W)``, ``depth`` ``(1, H, W)`` (0 without a
    laser point), ``valid`` ``(1, H, W)``, ``normals`` ``(3, H, W)`` (of the inpainted
    ground truth), ``intrinsics``. Snippets may differ in size; batch them with
    :func:`~depthnormal.sfm.data.size_batches` (``image_size(index)`` gives each).

    Raises:
        ValueError: if no snippet of the split has ground truth.
        ~depthnormal.formats.DataFileError: as :class:`KittiPrepared`, and when an item's ground truth is
            not a ``.npy`` depth map of its frame's shape (when read).

    Example:
        >>> import tempfile
        >>> from depthnormal.sfm.data import prepare_kitti
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_kitti_raw
        >>> with tempfile.TemporaryDirectory() as d:
        ...     _ = write_kitti_raw(f"{d}/raw", [render_sequence("street", 0, 4, height=16, width=48)])
        ...     _ = prepare_kitti(f"{d}/raw", f"{d}/prepared", height=16, width=48, val_fraction=0.99)
        ...     item = KittiPreparedEvaluation(f"{d}/prepared", "val")[0]
        >>> tuple(item["depth"].shape), tuple(item["normals"].shape), bool(item["valid"].any())
        ((1, 16, 48), (3, 16, 48), True)
    """

    def __init__(
        self, root: str | os.PathLike[str], split: Literal["train", "val"] = "val", sequence_length: int = 3
    ) -> None:
        self.snippets = KittiPrepared(root, split, sequence_length)
        self.indices = [
            i
            for i, (folder, frame) in enumerate(self.snippets.items)
            if (self.snippets.root / folder / f"{frame}_depth.npy").is_file()
        ]
        if not self.indices:
            raise _NoItemsError(f"no {split} snippet under {root} has ground-truth depth (*_depth.npy)")

    def __len__(self) -> int:
        return len(self.indices)

    def image_size(self, index: int) -> tuple[int, int]:
        """``(H, W)`` of item ``index``'s image, from its strip's header."""
        return self.snippets.image_size(self.indices[index])

    def __getitem__(self, index: int) -> dict[str, Any]:
        i = self.indices[index]
        frames, K = self.snippets.frames(i)
        folder, frame = self.snippets.items[i]
        h, w = frames.shape[-2:]
        depth = read_ground_truth(self.snippets.root / folder / f"{frame}_depth.npy", (h, w))
        image = frames[self.snippets.sequence_length // 2]
        return evaluation_item(image, depth, K)
