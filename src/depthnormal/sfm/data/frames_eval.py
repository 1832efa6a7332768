"""Evaluating on your own video: a frames folder and a folder of ground-truth depth maps.

**Matching.** A depth map belongs to the frame of the same file stem
(``depth/000042.npy`` to ``frames/000042.png``); for a folder of sequence folders the
depth folder has the same sub-folders (``depth/<sequence>/000042.npy``). Every depth map
must match a frame; frames without one are not evaluated (a depth sensor may record
fewer frames than the camera).

**Depth maps.** ``.npy``: depth in metres (float or integer), the frame's ``(H, W)``.
16-bit PNG: ``depth = value / depth_scale`` (1000 for millimetres, 5000 in the TUM
RGB-D benchmark), greyscale. In both, 0 marks a pixel without depth (a sensor hole);
NaN, inf and negative values are errors. Evaluation is at the frames' resolution with
their intrinsics (see :mod:`~depthnormal.sfm.calibration`); with a lens's distortion,
on the undistorted frames and maps (:mod:`~depthnormal.sfm.lens`).

**Checks.** Matches, sizes (from the file headers) and the PNG mode are checked when
the set is built; the values of a map when its item is read. Each problem is a
:class:`~depthnormal.formats.DataFileError` naming the file.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor
from torch.utils.data import Dataset

from depthnormal._checks import check_number
from depthnormal.formats import DataFileError
from depthnormal.geometry.depth_to_normal import depth_to_normal
from depthnormal.sfm.calibration import folder_intrinsics
from depthnormal.sfm.data._io import _pil, evaluation_item, read_ground_truth, read_image
from depthnormal.sfm.data.frames import FrameSequence, list_sequences, natural_key
from depthnormal.sfm.lens import undistortions

#: Suffixes of ground-truth depth maps.
DEPTH_SUFFIXES = (".npy", ".png")
# Pillow's modes of a 16-bit greyscale PNG (an older Pillow opens them as 32-bit "I").
_PNG16_MODES = ("I;16", "I;16B", "I;16L", "I")


def _png_header(path: Path) -> tuple[tuple[int, int], str]:
    try:
        with _pil().open(path) as im:
            return (im.size[1], im.size[0]), im.mode
    except Exception as err:
        raise DataFileError(path, f"is not a readable PNG depth map ({type(err).__name__}: {err})") from err


def _npy_shape(path: Path) -> tuple[int, ...]:
    try:
        array = np.load(path, mmap_mode="r", allow_pickle=False)
    except Exception as err:  # ValueError, EOFError, OSError, UnpicklingError ...
        raise DataFileError(path, f"is not a NumPy .npy array ({type(err).__name__}: {err})") from err
    if not isinstance(array, np.ndarray):
        raise DataFileError(path, "is not a single .npy array")
    return tuple(array.shape)


def read_depth_png(path: Path, depth_scale: float, size: tuple[int, int]) -> Tensor:
    """A 16-bit PNG depth map as ``(1, H, W)`` float32 metres, ``value / depth_scale`` (0: no depth).

    Raises:
        ~depthnormal.formats.DataFileError: if it is not a 16-bit greyscale PNG of ``size``
            or holds no depth at all.
    """
    (h, w), mode = _png_header(path)
    if mode not in _PNG16_MODES:
        raise DataFileError(path, f"must be a 16-bit greyscale PNG depth map, got Pillow mode {mode!r}")
    if (h, w) != tuple(size):
        raise DataFileError(path, f"is {h}x{w} (HxW), its frame is {size[0]}x{size[1]}")
    try:
        with _pil().open(path) as im:
            values = np.asarray(im, dtype=np.float64)
    except Exception as err:
        raise DataFileError(path, f"is a corrupt or truncated PNG ({type(err).__name__}: {err})") from err
    if (values < 0).any() or (values > 65535).any():
        raise DataFileError(path, "holds values outside the 16-bit range 0-65535")
    if not (values > 0).any():
        raise DataFileError(path, "ground-truth depth is 0 everywhere: no pixel to evaluate")
    return torch.from_numpy((values / depth_scale).astype(np.float32))[None]


def _depth_maps(folder: Path) -> dict[str, Path]:
    """Depth maps of a folder by stem; two maps of one stem are an error."""
    maps: dict[str, Path] = {}
    files = [
        p
        for p in folder.iterdir()
        if p.suffix.lower() in DEPTH_SUFFIXES and not p.name.startswith(".") and p.is_file()
    ]
    for path in sorted(files, key=lambda p: natural_key(p.name)):
        if path.stem in maps:
            raise DataFileError(
                path, f"and {maps[path.stem].name} are both ground truth for frame {path.stem!r}: keep one"
            )
        maps[path.stem] = path
    return maps


def _match(sequence: FrameSequence, folder: Path) -> list[tuple[Path, Path]]:
    """``(frame, depth map)`` pairs of a sequence from its depth folder, in time order."""
    if not folder.is_dir():
        return []
    frames: dict[str, Path] = {}
    for path in sequence.frames:
        if path.stem in frames:
            raise DataFileError(
                path, f"and {frames[path.stem].name} share the stem {path.stem!r}: rename one"
            )
        frames[path.stem] = path
    pairs = []
    for stem, depth in _depth_maps(folder).items():
        if stem not in frames:
            raise DataFileError(depth, f"matches no frame: no {stem}.png, .jpg or .jpeg in {sequence.folder}")
        pairs.append((frames[stem], depth))
    order = {p: k for k, p in enumerate(sequence.frames)}
    return sorted(pairs, key=lambda pair: order[pair[0]])


class FrameFolderEvaluation(Dataset):
    """Frames with ground-truth depth maps, as an evaluation set (see the module notes).

    Args:
        root: the frames folder (one sequence, or a folder of sequence folders).
        depth_dir: the ground-truth folder (with the same sub-folders for several sequences).
        intrinsics: ``"fx,fy,cx,cy"``, four numbers or a ``(3, 3)`` matrix at the frames'
            resolution (as :class:`~depthnormal.sfm.data.frames.FrameFolder`).
        calibration: a calibration file instead; without either, ``calibration.txt``
            beside the frames.
        distortion: the lens's coefficients (as ``FrameFolder``'s): frames and depth maps
            are undistorted alike (:mod:`~depthnormal.sfm.lens`; depth at the nearest
            pixel) and ``intrinsics`` are the undistorted view's. None: pinhole frames.
        depth_scale: units per metre of 16-bit PNG maps (needed when there are any; not
            allowed when there are none).

    Item (as :func:`~depthnormal.sfm.data._io.evaluation_item` makes them): ``image``
    ``(3, H, W)``, ``depth`` ``(1, H, W)`` metres (0 without depth), ``valid``
    ``(1, H, W)``, ``normals`` ``(3, H, W)`` of the (inpainted) ground truth,
    ``intrinsics`` ``(3, 3)``, all at the frames' resolution. Sequences may differ in
    size: batch with :func:`~depthnormal.sfm.data.size_batches`.

    Attributes:
        pairs: ``(frame, depth map)`` of each item.

    Raises:
        FileNotFoundError: if ``root`` or ``depth_dir`` does not exist.
        ~depthnormal.formats.DataFileError: naming the file: a depth map matching no frame,
            two maps for one frame, a map of another size than its frame, not a ``.npy``
            array or 16-bit PNG, no map at all; bad frames as in ``FrameFolder``.
        ValueError: on missing or malformed intrinsics, a missing or needless ``depth_scale``.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_frames
        >>> with tempfile.TemporaryDirectory() as d:
        ...     written = write_frames(d, render_sequence("room", 0, 2, height=16, width=48))
        ...     data = FrameFolderEvaluation(written.frames, written.depth_png, depth_scale=1000)
        ...     item = data[0]
        >>> len(data), tuple(item["depth"].shape), tuple(item["normals"].shape)
        (2, (1, 16, 48), (3, 16, 48))
    """

    def __init__(
        self,
        root: str | os.PathLike[str],
        depth_dir: str | os.PathLike[str],
        intrinsics: str | Tensor | Sequence[float] | None = None,
        *,
        calibration: str | os.PathLike[str] | None = None,
        distortion: str | Tensor | Sequence[float] | None = None,
        depth_scale: float | None = None,
    ) -> None:
        self.root, self.depth_dir = Path(root), Path(depth_dir)
        if not self.depth_dir.exists():
            raise FileNotFoundError(f"{self.depth_dir} not found (a folder of ground-truth depth maps)")
        if not self.depth_dir.is_dir():
            raise DataFileError(self.depth_dir, "is a file, not a folder of ground-truth depth maps")
        if depth_scale is not None:
            check_number(depth_scale, "depth_scale", low=0.0, strict=True)
        sequences = list_sequences(self.root)
        nested = len(sequences) > 1 or sequences[0].folder != self.root
        if nested:
            names = {s.name for s in sequences}
            for extra in sorted(
                d for d in self.depth_dir.iterdir() if d.is_dir() and not d.name.startswith(".")
            ):
                if extra.name not in names:
                    raise DataFileError(extra, f"matches no sequence folder of {self.root}")
        self.pairs: list[tuple[Path, Path]] = []
        self._sequence: list[int] = []
        for k, sequence in enumerate(sequences):
            pairs = _match(sequence, self.depth_dir / sequence.name if nested else self.depth_dir)
            self.pairs += pairs
            self._sequence += [k] * len(pairs)
        if not self.pairs:
            where = f"{self.depth_dir}/<sequence>/" if nested else f"{self.depth_dir}/"
            raise DataFileError(
                self.depth_dir,
                f"holds no ground-truth depth maps ({where}<frame>.npy in metres or 16-bit .png)",
            )
        pngs = [d for _, d in self.pairs if d.suffix.lower() == ".png"]
        if pngs and depth_scale is None:
            raise ValueError(
                f"{pngs[0]}: a 16-bit PNG depth map needs a depth scale (depth = value / scale; "
                "1000 for millimetres)"
            )
        if depth_scale is not None and not pngs:
            raise ValueError(
                f"depth_scale applies to 16-bit PNG depth maps; {self.depth_dir} holds .npy maps (metres)"
            )
        self.depth_scale = depth_scale
        self.sequences = sequences
        for (_, depth), k in zip(self.pairs, self._sequence, strict=True):
            self._check_header(depth, sequences[k].size)
        self.intrinsics = folder_intrinsics(
            self.root, [s.folder for s in sequences], [s.size for s in sequences], intrinsics, calibration
        )
        self._lenses = undistortions(self.intrinsics, [s.size for s in sequences], distortion)
        self.intrinsics = [
            K if lens is None else lens.intrinsics
            for K, lens in zip(self.intrinsics, self._lenses, strict=True)
        ]

    @staticmethod
    def _check_header(path: Path, size: tuple[int, int]) -> None:
        if path.suffix.lower() == ".npy":
            shape = _npy_shape(path)
            if shape != tuple(size):
                raise DataFileError(
                    path, f"ground-truth depth must have its frame's shape {tuple(size)}, got {shape}"
                )
            return
        (h, w), mode = _png_header(path)
        if mode not in _PNG16_MODES:
            raise DataFileError(path, f"must be a 16-bit greyscale PNG depth map, got Pillow mode {mode!r}")
        if (h, w) != tuple(size):
            raise DataFileError(path, f"is {h}x{w} (HxW), its frame is {size[0]}x{size[1]}")

    def __len__(self) -> int:
        return len(self.pairs)

    def image_size(self, index: int) -> tuple[int, int]:
        """``(H, W)`` of item ``index``'s frame (from its header)."""
        return self.sequences[self._sequence[index]].size

    def __getitem__(self, index: int) -> dict[str, Any]:
        frame, path = self.pairs[index]
        size = self.image_size(index)
        image = read_image(frame)
        if path.suffix.lower() == ".npy":
            depth = read_ground_truth(path, size)
        else:
            assert self.depth_scale is not None
            depth = read_depth_png(path, self.depth_scale, size)
        K = self.intrinsics[self._sequence[index]].clone()
        lens = self._lenses[self._sequence[index]]
        if lens is not None:
            image, depth = lens.image(image), lens.depth(depth)
        if bool((depth > 0).all()):
            # Dense ground truth: inpainting has nothing to fill and returns it unchanged.
            normals = depth_to_normal(depth[None], K, image[None])[0]
            return {"image": image, "depth": depth, "valid": depth > 0, "normals": normals, "intrinsics": K}
        return evaluation_item(image, depth, K)
