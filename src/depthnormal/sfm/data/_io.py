"""Image files, ground-truth files and normal ground truth shared by the KITTI modules."""

from __future__ import annotations

from collections.abc import Sized
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal.formats import DataFileError
from depthnormal.geometry.depth_to_normal import depth_to_normal
from depthnormal.inpaint import inpaint_depth


def _pil():
    try:
        from PIL import Image
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError("the KITTI tools need Pillow: pip install depthnormal[sfm]") from err
    return Image


def _image_error(path: Path, err: Exception) -> DataFileError:
    if isinstance(err, _pil().UnidentifiedImageError):
        return DataFileError(path, "is not an image file (Pillow cannot identify it)")
    return DataFileError(path, f"is a corrupt or truncated image ({type(err).__name__}: {err})")


def read_image(path: Path) -> Tensor:
    """``(3, H, W)`` float32 in [0, 1].

    Raises:
        FileNotFoundError: if the file does not exist.
        ~depthnormal.formats.DataFileError: if it is not an image or is corrupt or truncated.
    """
    Image = _pil()
    try:
        with Image.open(path) as im:
            array = np.asarray(im.convert("RGB"), dtype=np.float32) / 255.0
    except FileNotFoundError:
        raise
    except IsADirectoryError:
        raise DataFileError(path, "is a folder, not an image") from None
    except Exception as err:  # Pillow raises OSError, SyntaxError, ValueError, zlib.error, ...
        raise _image_error(path, err) from err
    return torch.from_numpy(array).permute(2, 0, 1).contiguous()


def image_size(path: Path) -> tuple[int, int]:
    """``(H, W)`` of an image file from its header (no decoding).

    Raises:
        FileNotFoundError: if the file does not exist.
        ~depthnormal.formats.DataFileError: if it is not an image.
    """
    Image = _pil()
    try:
        with Image.open(path) as im:
            width, height = im.size
    except FileNotFoundError:
        raise
    except IsADirectoryError:
        raise DataFileError(path, "is a folder, not an image") from None
    except Exception as err:
        raise _image_error(path, err) from err
    return height, width


def read_ground_truth(path: Path, size: tuple[int, int]) -> Tensor:
    """Sparse ground-truth depth of a ``.npy`` file (0: no laser point) as ``(1, H, W)`` float32.

    Raises:
        FileNotFoundError: if the file does not exist.
        ~depthnormal.formats.DataFileError: if it is not a ``.npy`` array of real numbers of shape ``size``
            (the image's), holds NaN, inf or negative depths, or no depth at all.
    """
    try:
        array = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise
    except Exception as err:  # ValueError, EOFError, OSError, UnpicklingError ...
        raise DataFileError(path, f"is not a NumPy .npy array ({type(err).__name__}: {err})") from err
    if not isinstance(array, np.ndarray):
        raise DataFileError(path, "is not a single .npy array")
    h, w = size
    if array.shape != (h, w):
        raise DataFileError(
            path,
            f"ground-truth depth must have the image's shape ({h}, {w}), got {tuple(array.shape)}",
        )
    if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise DataFileError(path, f"ground-truth depth must be real numbers, got dtype {array.dtype}")
    depth = array.astype(np.float32)
    if not np.isfinite(depth).all():
        raise DataFileError(path, "ground-truth depth holds NaN or inf (0 marks a pixel without depth)")
    if (depth < 0).any():
        raise DataFileError(path, "ground-truth depth holds negative values (0 marks a pixel without depth)")
    if not (depth > 0).any():
        raise DataFileError(path, "ground-truth depth is 0 everywhere: no pixel to evaluate")
    return torch.from_numpy(depth)[None]


def size_batches(dataset: Sized, batch_size: int) -> list[list[int]]:
    """Batches of dataset indices in which every image has one size, for a ``DataLoader``.

    An evaluation set may mix image sizes (the Eigen split does: its five dates have
    five sizes); the default collation cannot stack those. A set with an
    ``image_size(index) -> (H, W)`` method (the KITTI sets: read from the file headers,
    without decoding) is grouped by size, in order of first appearance, each group cut
    into batches of ``batch_size``; any other set is cut in order. Per-image metrics do
    not depend on the order.

    Args:
        dataset: the evaluation set.
        batch_size: the largest batch.

    Returns:
        The index batches: pass them as ``DataLoader(dataset, batch_sampler=...)``.

    Raises:
        ~depthnormal.formats.DataFileError: if an image file of the set cannot be read.

    Example:
        >>> class Sizes(list):
        ...     def image_size(self, index):
        ...         return self[index]
        >>> size_batches(Sizes([(2, 4), (3, 6), (2, 4), (2, 4)]), 2)
        [[0, 2], [3], [1]]
        >>> size_batches([None] * 5, 2)
        [[0, 1], [2, 3], [4]]
    """
    if batch_size < 1:
        raise ValueError(f"batch_size must be positive, got {batch_size}")
    count = len(dataset)
    sizer: Any = getattr(dataset, "image_size", None)
    if sizer is None:
        groups = [list(range(count))]
    else:
        by_size: dict[tuple[int, int], list[int]] = {}
        for index in range(count):
            by_size.setdefault(tuple(sizer(index)), []).append(index)
        groups = list(by_size.values())
    return [group[i : i + batch_size] for group in groups for i in range(0, len(group), batch_size)]


def resize(images: Tensor, size: tuple[int, int]) -> Tensor:
    """``(..., 3, H, W)`` images resized to ``size``: bilinear, anti-aliased, ``align_corners=False``."""
    if tuple(images.shape[-2:]) == tuple(size):
        return images
    flat = images.reshape(-1, *images.shape[-3:])
    out = F.interpolate(flat, size=size, mode="bilinear", align_corners=False, antialias=True)
    return out.reshape(*images.shape[:-2], *size)


def save_image(path: Path, image: Tensor, quality: int = 95) -> None:
    """Write ``(3, H, W)`` in [0, 1] as 8-bit JPEG or PNG (by the suffix)."""
    array = (image.clamp(0, 1).permute(1, 2, 0).numpy() * 255.0 + 0.5).astype(np.uint8)
    options = {"quality": quality} if path.suffix == ".jpg" else {}
    _pil().fromarray(array).save(path, **options)


def _normals_from_sparse(depth: Tensor, intrinsics: Tensor, image: Tensor) -> Tensor:
    """Normals of inpainted sparse depth (the paper's normal ground truth), ``(3, H, W)``."""
    known = depth > 0
    if not bool(known.any()):
        return torch.zeros(3, *depth.shape[-2:])
    filled = inpaint_depth(depth[None], known[None], image[None])
    return depth_to_normal(filled, intrinsics, image[None])[0]


def evaluation_item(image: Tensor, depth: Tensor, intrinsics: Tensor) -> dict[str, Tensor]:
    """An evaluation item from an image and its sparse laser depth ``(1, H, W)`` (0: no point).

    ``valid`` marks the laser pixels; ``normals`` are those of the inpainted depth.
    """
    return {
        "image": image,
        "depth": depth,
        "valid": depth > 0,
        "normals": _normals_from_sparse(depth, intrinsics, image),
        "intrinsics": intrinsics,
    }
