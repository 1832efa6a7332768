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
from depthnormal.geometry.camera import scale_intrinsics
from depthnormal.sfm.data._io import evaluation_item, read_image, resize


def _read_cam(path: Path) -> Tensor:
    values = [float(v) for v in path.read_text().replace("\n", ",").split(",") if v.strip()]
    if len(values) != 9:
        raise ValueError(f"{path} must hold 9 comma-separated intrinsics, got {len(values)} values")
    return torch.tensor(values, dtype=torch.float32).view(3, 3)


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
        FileNotFoundError: if the split list is missing.
        ValueError: if the split is empty or a strip has the wrong width.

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
        self.items = [line.split() for line in listing.read_text().splitlines() if line.strip()]
        if not self.items:
            raise ValueError(f"{listing} lists no snippets")
        self.sequence_length = sequence_length
        self.size = size

    def __len__(self) -> int:
        return len(self.items)

    def _strip(self, folder: str, frame: str) -> Path:
        for ext in ("jpg", "png"):
            path = self.root / folder / f"{frame}.{ext}"
            if path.is_file():
                return path
        raise FileNotFoundError(f"no strip {folder}/{frame}.jpg or .png under {self.root}")

    def frames(self, index: int) -> tuple[Tensor, Tensor]:
        """All frames ``(L, 3, h, w)`` of snippet ``index`` at the stored size, and its K."""
        folder, frame = self.items[index]
        strip = read_image(self._strip(folder, frame))
        h, total_w = strip.shape[-2:]
        if total_w % self.sequence_length:
            raise ValueError(
                f"{folder}/{frame}: strip width {total_w} is not a multiple of "
                f"sequence_length {self.sequence_length}"
            )
        w = total_w // self.sequence_length
        frames = strip.view(3, h, self.sequence_length, w).permute(2, 0, 1, 3).contiguous()
        return frames, _read_cam(self.root / folder / f"{frame}_cam.txt")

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
    ground truth), ``intrinsics``.

    Raises:
        ValueError: if no snippet of the split has ground truth.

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
            raise ValueError(f"no {split} snippet under {root} has ground-truth depth (*_depth.npy)")

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, index: int) -> dict[str, Any]:
        i = self.indices[index]
        frames, K = self.snippets.frames(i)
        folder, frame = self.snippets.items[i]
        depth = torch.from_numpy(np.load(self.snippets.root / folder / f"{frame}_depth.npy")).float()[None]
        image = frames[self.snippets.sequence_length // 2]
        return evaluation_item(image, depth, K)
