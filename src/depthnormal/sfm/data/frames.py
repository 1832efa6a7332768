r"""Your own video as training data: a folder of sequential frames and the camera's intrinsics.

**The layout.** A folder of PNG or JPEG frames is one sequence; a folder of such folders
is several sequences (one per sub-folder; a folder holding both frames and folders of
frames is refused as ambiguous). Frames are ordered by a natural sort of their names
(``frame2.png`` before ``frame10.png``); other files and hidden files (``.*``) are
ignored. Greyscale and palette frames are read as RGB. Every frame of a sequence must
have one size; sequences may differ in size when ``size`` resizes them to one.

**Intrinsics** at the frames' resolution, as an ``fx,fy,cx,cy`` string or a calibration
file (:mod:`~depthnormal.sfm.calibration`), or a ``calibration.txt`` found in each
sequence folder or in the root. With a lens's ``distortion``, each frame is first
undistorted at its stored resolution into the widest pinhole view it fills
(:mod:`~depthnormal.sfm.lens`), whose intrinsics replace the given ones.

**Snippets.** Frames are decoded once, resized to ``size`` (bilinear, anti-aliased,
``align_corners=False``) with the intrinsics rescaled by
:func:`~depthnormal.geometry.scale_intrinsics`, and kept in memory as ``uint8`` (a
step never waits on decoding; 64 x 208 RGB is 40 KB a frame). A snippet at stride
``s`` is the frames ``t - h s, ..., t, ..., t + h s`` (``h = sequence_length // 2``)
around every frame ``t`` that has them; with several ``strides`` the snippets of each
are concatenated. A slow hand-held camera moves a fraction of a pixel per frame at the
training size, under what the photometric loss can see: a larger stride widens the
baseline, several strides mix baselines.

**Static frames** (``static_threshold``): a camera at rest gives frames that differ by
noise only; their snippets teach nothing about depth, and their pose targets are
zero. As SfMLearner drops the static frames of KITTI (from the OXTS speed), a frame is
kept only when its mean absolute difference (images in ``[0, 1]``, at
:data:`STATIC_WIDTH` pixels wide) to the last kept frame exceeds the threshold
(:func:`keyframes`); the first frame is always kept. The default keeps every frame.
Each frame is first scaled to the other's exposure (:func:`~depthnormal.losses.exposure_gain`,
per channel), so a camera at rest whose exposure or white balance drifts stays at rest.
:data:`STATIC_THRESHOLD` (0.003) is a measured choice. On rendered room video (256 x 192,
four scenes, cached at 128 x 96, ``python -m benchmarks.frames_study --measure-static
--frames 64``), a frame and a re-capture of it at rest with Gaussian sensor noise of
2/255 differ by 0.0013-0.0014 (PNG; the same under an exposure drifting 2 % a frame)
and 0.0017-0.0020 (JPEG quality 90), so 0.003 drops every frame at rest with a margin
of 1.5; noise averages out further in frames of a higher native resolution. A moving
camera changes more: the median frame-to-frame change is 0.0083 at the room family's
pace (0.66 px of flow a frame at 128 pixels wide), 0.0034 at a fifth of it (0.15 px,
the pace of real hand-held footage), 0.0023 at a tenth. A frame is compared with the
last *kept* frame, so a camera that moves less than the threshold from one frame to the
next is not dropped but thinned: a frame is kept once the accumulated change exceeds
it, a wider baseline where the motion is slow.
"""

from __future__ import annotations

import os
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor
from torch.utils.data import Dataset

from depthnormal._checks import check_number, check_positive_int, check_sequence_length, check_strides
from depthnormal.formats import DataFileError
from depthnormal.geometry.camera import scale_intrinsics
from depthnormal.losses.exposure import DEFAULT_MAX_GAIN, _exposure_gain
from depthnormal.sfm.calibration import folder_intrinsics
from depthnormal.sfm.data._io import image_size, read_image, resize
from depthnormal.sfm.lens import Undistortion, undistortions

#: File suffixes read as frames (case-insensitive).
FRAME_SUFFIXES = (".png", ".jpg", ".jpeg")
#: Width (pixels) at which :func:`keyframes` compares frames.
STATIC_WIDTH = 64
#: A static-frame threshold measured to drop frames at rest only (see the module notes).
STATIC_THRESHOLD = 0.003


def natural_key(name: str) -> list[Any]:
    """Sort key of a file name with its digit runs compared as numbers.

    Example:
        >>> sorted(["f10.png", "f9.png", "F2.png"], key=natural_key)
        ['F2.png', 'f9.png', 'f10.png']
    """
    return [
        (0, int(part), part) if part.isdigit() else (1, part.lower(), part)
        for part in re.split(r"(\d+)", name)
    ]


def list_frames(folder: Path) -> list[Path]:
    """The PNG and JPEG files of ``folder`` in natural order (hidden files skipped)."""
    frames = [
        p
        for p in folder.iterdir()
        if p.suffix.lower() in FRAME_SUFFIXES and not p.name.startswith(".") and p.is_file()
    ]
    return sorted(frames, key=lambda p: natural_key(p.name))


@dataclass(frozen=True)
class FrameSequence:
    """One sequence of a frames folder.

    Attributes:
        folder: the folder of its frames.
        frames: the frame files in time order.
        size: ``(H, W)`` of every frame, as stored.
    """

    folder: Path
    frames: tuple[Path, ...]
    size: tuple[int, int]

    @property
    def name(self) -> str:
        """The folder's name."""
        return self.folder.name


def _sequence(folder: Path, frames: list[Path]) -> FrameSequence:
    """The sequence of ``frames``, checking from their headers that they share one size."""
    sizes = [image_size(p) for p in frames]
    common, _ = Counter(sizes).most_common(1)[0]
    for path, size in zip(frames, sizes, strict=True):
        if size != common:
            example = frames[sizes.index(common)].name
            raise DataFileError(
                path,
                f"is {size[0]}x{size[1]} (HxW), but the other frames of {folder} are "
                f"{common[0]}x{common[1]} (e.g. {example}): every frame of a sequence must have one size",
            )
    return FrameSequence(folder, tuple(frames), common)


def list_sequences(root: str | os.PathLike[str]) -> list[FrameSequence]:
    """The sequences of a frames folder (see the module notes), sizes checked from the headers.

    Args:
        root: a folder of frames, or a folder of folders of frames.

    Returns:
        The sequences, sub-folders in natural order.

    Raises:
        FileNotFoundError: if ``root`` does not exist.
        ~depthnormal.formats.DataFileError: if ``root`` is not a folder, holds no frames (nor folders
            of them), holds both frames and folders of frames, or a frame is not an image or has
            another size than the other frames of its sequence.

    Example:
        >>> import tempfile
        >>> from PIL import Image
        >>> with tempfile.TemporaryDirectory() as d:
        ...     for name in ("b10.png", "b9.png"):
        ...         Image.new("L", (8, 4)).save(f"{d}/{name}")
        ...     [(len(s.frames), s.frames[0].name, s.size) for s in list_sequences(d)]
        [(2, 'b9.png', (4, 8))]
    """
    root = Path(root)
    if not root.exists():
        raise FileNotFoundError(f"{root} not found (a folder of frames)")
    if not root.is_dir():
        raise DataFileError(root, "is a file, not a folder of frames (PNG or JPEG)")
    frames = list_frames(root)
    folders = sorted(
        (d for d in root.iterdir() if d.is_dir() and not d.name.startswith(".")),
        key=lambda d: natural_key(d.name),
    )
    nested = [(d, f) for d in folders for f in [list_frames(d)] if f]
    if frames and nested:
        raise DataFileError(
            root,
            f"holds both frames and folders of frames ({nested[0][0].name}/): put each sequence in a "
            "folder of its own, or only the frames of one sequence in it",
        )
    if not frames and not nested:
        raise DataFileError(root, "holds no PNG or JPEG frames, nor folders of them")
    groups = [(root, frames)] if frames else nested
    return [_sequence(folder, files) for folder, files in groups]


def _small(frames: Tensor) -> Tensor:
    """``(N, 3, h, w)`` uint8 frames as float in [0, 1] at :data:`STATIC_WIDTH` pixels wide."""
    x = frames.float() / 255.0
    h, w = x.shape[-2:]
    if w <= STATIC_WIDTH:
        return x
    size = (max(1, round(h * STATIC_WIDTH / w)), STATIC_WIDTH)
    return F.interpolate(x, size=size, mode="bilinear", align_corners=False, antialias=True)


def frame_changes(frames: Tensor) -> Tensor:
    """Mean absolute difference of each frame to the previous one, as :func:`keyframes` measures it.

    Each frame is first scaled to the previous one's exposure (per channel, the ratio of
    their means, :func:`~depthnormal.losses.exposure_gain`): brightness alone is no change.

    Args:
        frames: ``(N, 3, H, W)`` uint8.

    Returns:
        ``(N - 1,)`` float32, images in ``[0, 1]`` at :data:`STATIC_WIDTH` pixels wide.

    Example:
        >>> frames = torch.zeros(3, 3, 4, 4, dtype=torch.uint8)
        >>> frames[:, :, :, 2:] = 100
        >>> frames[1] = frames[1] * 1.2       # brighter: the same frame at another exposure
        >>> frames[2, :, :2, :] = 0           # another view: the top half darker
        >>> [round(v, 4) for v in frame_changes(frames).tolist()]
        [0.0, 0.1961]
    """
    small = _small(frames)
    return _matched_differences(small[1:], small[:-1])


def _matched_differences(frames: Tensor, references: Tensor) -> Tensor:
    """``(N,)`` mean absolute differences of ``(N, 3, h, w)`` frames, each at its reference's exposure."""
    gains = _exposure_gain(frames, references, None, DEFAULT_MAX_GAIN)
    return (gains * frames - references).abs().flatten(1).mean(dim=1)


def keyframes(frames: Tensor, threshold: float) -> list[int]:
    """Indices of the frames kept when static ones are dropped (see the module notes).

    Args:
        frames: ``(N, 3, H, W)`` uint8, in time order.
        threshold: a frame is kept when its mean absolute difference to the last kept
            frame (as :func:`frame_changes` measures it) exceeds it.

    Returns:
        Ascending indices, starting with 0.

    Example:
        >>> frames = torch.zeros(5, 3, 4, 4, dtype=torch.uint8)
        >>> frames[:, :, :, 2:] = 100
        >>> frames[2:, :, :2, :] = 0          # the view changes at frame 2
        >>> frames[3] = frames[3] // 2        # ... frame 3 is frame 2 at half the exposure
        >>> frames[4, :, 1, :] = 200          # and frame 4 changes again
        >>> keyframes(frames, 0.01)
        [0, 2, 4]
    """
    check_number(threshold, "static_threshold", low=0.0)
    small = _small(frames)
    kept = [0]
    for i in range(1, small.shape[0]):
        if float(_matched_differences(small[i : i + 1], small[kept[-1] : kept[-1] + 1])) > threshold:
            kept.append(i)
    return kept


def _to_uint8(image: Tensor) -> Tensor:
    return (image.clamp(0, 1) * 255.0).round().to(torch.uint8)


class FrameFolder(Dataset):
    """Training snippets of a folder of sequential frames (see the module notes).

    Args:
        root: a folder of frames (one sequence) or a folder of folders of frames.
        intrinsics: ``"fx,fy,cx,cy"``, four numbers or a ``(3, 3)`` matrix, at the
            frames' resolution, for every sequence.
        calibration: a calibration file instead (4 numbers ``fx fy cx cy`` or the 9
            of ``K``). Without either, ``calibration.txt`` in each sequence folder or in
            ``root`` is read.
        distortion: the lens's coefficients ``k1,k2,p1,p2[,k3[,k4,k5,k6]]`` (OpenCV's
            order; a string, numbers or a tensor), for every sequence; None: pinhole frames.
        size: ``(H, W)`` of the items (None: as stored, which every sequence must share).
        sequence_length: frames per snippet (odd, at least 3; the target in the middle).
        strides: frames between neighbouring snippet frames; several: the snippets of
            each stride.
        static_threshold: drop static frames at this threshold before building the
            snippets (None: keep every frame); :data:`STATIC_THRESHOLD` is a measured choice.

    Item (a dict, as :class:`~depthnormal.sfm.data.KittiPrepared`'s): ``target``
    ``(3, H, W)``, ``sources`` ``(S, 3, H, W)`` (frames in time order without the
    target), ``intrinsics`` ``(3, 3)``; float32 in ``[0, 1]``, from the ``uint8`` cache.

    Attributes:
        sequences: the :class:`FrameSequence` of each sequence.
        kept: per sequence, the indices of the frames kept after static-frame dropping.
        intrinsics: per sequence, ``(3, 3)`` at the item size.
        snippets: ``(sequence, target frame, stride)`` of each item; frame indices
            count the kept frames.

    Raises:
        FileNotFoundError: if ``root`` or ``calibration`` does not exist.
        ~depthnormal.formats.DataFileError: naming the file or folder: a frame that is not a
            readable image or of another size than its sequence's, a malformed calibration
            file, a sequence with fewer (kept) frames than a snippet at the largest stride needs.
        ValueError: on bad options, missing or malformed intrinsics, or sequences of
            different sizes without ``size``.

    Example:
        >>> import tempfile
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_frames
        >>> with tempfile.TemporaryDirectory() as d:
        ...     written = write_frames(d, render_sequence("room", 0, 5, height=16, width=48))
        ...     data = FrameFolder(written.frames, size=(8, 24), strides=(1, 2))
        >>> len(data), data.snippets[-1], tuple(data[0]["sources"].shape)
        (4, (0, 2, 2), (2, 3, 8, 24))
    """

    def __init__(
        self,
        root: str | os.PathLike[str],
        intrinsics: str | Tensor | Sequence[float] | None = None,
        *,
        calibration: str | os.PathLike[str] | None = None,
        distortion: str | Tensor | Sequence[float] | None = None,
        size: tuple[int, int] | None = None,
        sequence_length: int = 3,
        strides: int | Sequence[int] = 1,
        static_threshold: float | None = None,
    ) -> None:
        check_sequence_length(sequence_length)
        self.strides = check_strides(strides)
        if static_threshold is not None:
            check_number(static_threshold, "static_threshold", low=0.0)
        if size is not None:
            size = (check_positive_int(size[0], "size[0]"), check_positive_int(size[1], "size[1]"))
        self.root = Path(root)
        self.sequences = list_sequences(self.root)
        sizes = [s.size for s in self.sequences]
        if size is None and len(set(sizes)) > 1:
            listing = ", ".join(f"{s.name}: {s.size[0]}x{s.size[1]}" for s in self.sequences)
            raise ValueError(
                f"the sequences of {self.root} differ in size ({listing}): give a size to resize them to"
            )
        stored = folder_intrinsics(
            self.root, [s.folder for s in self.sequences], sizes, intrinsics, calibration
        )
        self.sequence_length = sequence_length
        self.size = size if size is not None else sizes[0]
        half = sequence_length // 2
        needed = 2 * half * max(self.strides) + 1
        self.kept: list[list[int]] = []
        self.intrinsics: list[Tensor] = []
        self._frames: list[Tensor] = []
        lenses = undistortions(stored, sizes, distortion)
        for sequence, K, lens in zip(self.sequences, stored, lenses, strict=True):
            K = K if lens is None else lens.intrinsics
            frames = self._decode(sequence, lens)
            kept = (
                list(range(len(frames))) if static_threshold is None else keyframes(frames, static_threshold)
            )
            if len(kept) < needed:
                dropped = (
                    "" if static_threshold is None else f" ({len(kept)} of {len(frames)} kept as not static)"
                )
                raise DataFileError(
                    sequence.folder,
                    f"has {len(kept)} frame{'' if len(kept) == 1 else 's'}{dropped}; a snippet of "
                    f"{sequence_length} frames at stride {max(self.strides)} needs {needed}",
                )
            self.kept.append(kept)
            self._frames.append(frames[kept].contiguous())
            h, w = sequence.size
            self.intrinsics.append(scale_intrinsics(K, (h / self.size[0], w / self.size[1])))
        self.snippets = [
            (i, t, s)
            for s in self.strides
            for i, kept in enumerate(self.kept)
            for t in range(half * s, len(kept) - half * s)
        ]

    def _decode(self, sequence: FrameSequence, lens: Undistortion | None) -> Tensor:
        """The (undistorted) frames of a sequence at the item size, ``(N, 3, H, W)`` uint8."""
        out = torch.empty(len(sequence.frames), 3, *self.size, dtype=torch.uint8)
        for k, path in enumerate(sequence.frames):
            image = read_image(path)
            if tuple(image.shape[-2:]) != sequence.size:  # the header said otherwise: a damaged file
                raise DataFileError(
                    path, f"decodes to {tuple(image.shape[-2:])}, its header says {sequence.size}"
                )
            out[k] = _to_uint8(resize(image if lens is None else lens.image(image), self.size))
        return out

    def __len__(self) -> int:
        return len(self.snippets)

    def frame_path(self, sequence: int, frame: int) -> Path:
        """The file of kept frame ``frame`` of sequence ``sequence``."""
        return self.sequences[sequence].frames[self.kept[sequence][frame]]

    def __getitem__(self, index: int) -> dict[str, Tensor]:
        i, t, s = self.snippets[index]
        half = self.sequence_length // 2
        order = [t + k * s for k in range(-half, half + 1) if k != 0]
        frames = self._frames[i]
        return {
            "target": frames[t].float() / 255.0,
            "sources": frames[order].float() / 255.0,
            "intrinsics": self.intrinsics[i].clone(),
        }
