"""Image files and normal ground truth shared by the KITTI modules."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal.geometry.depth_to_normal import depth_to_normal
from depthnormal.inpaint import inpaint_depth


def _pil():
    try:
        from PIL import Image
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError("the KITTI tools need Pillow: pip install depthnormal[sfm]") from err
    return Image


def read_image(path: Path) -> Tensor:
    """``(3, H, W)`` float32 in [0, 1]."""
    with _pil().open(path) as im:
        array = np.asarray(im.convert("RGB"), dtype=np.float32) / 255.0
    return torch.from_numpy(array).permute(2, 0, 1).contiguous()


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
