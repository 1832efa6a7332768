r"""Pictures of depth and normal maps: color maps, normal RGB, panels, PNG files.

Conventions:
    Maps are torch tensors ``(B, C, H, W)`` (or ``(C, H, W)``), images float in
    ``[0, 1]``. A normal map is shown as ``RGB = (1 - N) / 2``: blue grows as the surface
    faces the camera, green as it faces up (``-y``), red as it faces left (``-x``); a
    fronto-parallel surface is ``(0.5, 0.5, 1)``. Depth is shown through a color map of
    its own (dark purple to pale yellow through red, luminance increasing
    monotonically), by default on inverse depth so that near is bright. Panels are
    ``uint8`` arrays ``(H, W, 3)`` ready for :func:`save_png`.

Only torch, numpy and the standard library are needed (:func:`save_png` encodes PNG
with ``zlib``).
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

from depthnormal._checks import check_floating, check_tensor

__all__ = [
    "DEPTH_COLORS",
    "colorize",
    "depth_to_rgb",
    "make_panel",
    "normals_to_rgb",
    "save_png",
    "to_uint8",
]

#: Anchor colors of the depth color map, from low to high values: a dark-to-light
#: ramp through purple, red, orange and yellow with strictly increasing luminance.
DEPTH_COLORS: tuple[tuple[float, float, float], ...] = (
    (0.02, 0.01, 0.08),
    (0.22, 0.05, 0.38),
    (0.52, 0.1, 0.45),
    (0.82, 0.24, 0.32),
    (0.97, 0.5, 0.18),
    (0.99, 0.78, 0.3),
    (0.99, 0.98, 0.72),
)


def _as_batch(x: Tensor, name: str, channels: int | None = None) -> tuple[Tensor, bool]:
    x = check_tensor(x, name)
    check_floating(x, name)
    squeeze = x.dim() == 3
    if squeeze:
        x = x[None]
    if x.dim() != 4 or (channels is not None and x.shape[1] != channels):
        c = "C" if channels is None else str(channels)
        raise ValueError(f"{name} must have shape (B, {c}, H, W) or ({c}, H, W), got {tuple(x.shape)}")
    return x, squeeze


def colorize(values: Tensor, colors: Sequence[Sequence[float]] = DEPTH_COLORS) -> Tensor:
    """Map values in ``[0, 1]`` to RGB by piecewise-linear interpolation of anchor colors.

    Args:
        values: any shape ``S``, clamped to ``[0, 1]``.
        colors: ``K >= 2`` RGB anchors spaced evenly over ``[0, 1]``.

    Returns:
        ``(3, *S)`` RGB in ``[0, 1]``, in the dtype of ``values`` (float32 for integers).

    Example:
        >>> colorize(torch.tensor([0.0, 0.5, 1.0]), ((0, 0, 0), (1, 1, 1))).T
        tensor([[0.0000, 0.0000, 0.0000],
                [0.5000, 0.5000, 0.5000],
                [1.0000, 1.0000, 1.0000]])
    """
    values = check_tensor(values, "values")
    if not values.dtype.is_floating_point:
        values = values.float()
    table = torch.as_tensor(colors, dtype=values.dtype, device=values.device)
    if table.dim() != 2 or table.shape[1] != 3 or table.shape[0] < 2:
        raise ValueError(f"colors must be K >= 2 RGB triples, got shape {tuple(table.shape)}")
    x = torch.nan_to_num(values, nan=0.0).clamp(0, 1) * (table.shape[0] - 1)
    lo = x.floor().long().clamp(0, table.shape[0] - 2)
    w = (x - lo)[..., None]
    rgb = table[lo] * (1 - w) + table[lo + 1] * w
    return rgb.movedim(-1, 0)


def depth_to_rgb(
    depth: Tensor,
    *,
    inverse: bool = True,
    vmin: float | None = None,
    vmax: float | None = None,
    valid: Tensor | None = None,
    colors: Sequence[Sequence[float]] = DEPTH_COLORS,
) -> Tensor:
    """Color-map a depth map (or its inverse).

    Conventions:
        Near is bright with ``inverse=True`` (the default), far is bright otherwise.

    The mapped value is ``1 / depth`` when ``inverse`` (near = bright), else ``depth``
    (far = bright). Limits default to the 2nd and 98th percentiles of the valid mapped
    values of each image; give ``vmin``/``vmax`` (in mapped units) to share a scale
    across images. Invalid pixels (``valid`` false, or non-positive / non-finite depth)
    are black.

    Args:
        depth: ``(B, 1, H, W)`` or ``(1, H, W)``.
        inverse: map inverse depth.
        vmin: value shown with the first color.
        vmax: value shown with the last color.
        valid: optional bool mask shaped like ``depth``.
        colors: color-map anchors (default :data:`DEPTH_COLORS`).

    Returns:
        RGB in ``[0, 1]``, ``(B, 3, H, W)`` or ``(3, H, W)`` like the input.

    Raises:
        ValueError: on a mis-shaped input, or ``vmax <= vmin``.

    Example:
        >>> d = torch.tensor([[[[1.0, 2.0, 4.0]]]])
        >>> rgb = depth_to_rgb(d, vmin=0.25, vmax=1.0)
        >>> rgb.shape, torch.allclose(rgb[0, :, 0, 0], torch.tensor(DEPTH_COLORS[-1]))
        (torch.Size([1, 3, 1, 3]), True)
    """
    d, squeeze = _as_batch(depth, "depth", channels=1)
    if vmin is not None and vmax is not None and not vmax > vmin:
        raise ValueError(f"vmax must be greater than vmin, got vmin={vmin}, vmax={vmax}")
    ok = torch.isfinite(d) & (d > 0)
    if valid is not None:
        valid = check_tensor(valid, "valid")
        ok = ok & valid.reshape(d.shape).bool()
    value = torch.where(ok, 1.0 / d if inverse else d, torch.zeros_like(d))
    out = []
    for b in range(d.shape[0]):
        v, m = value[b], ok[b]
        picked = v[m].double()
        lo = vmin if vmin is not None else (float(torch.quantile(picked, 0.02)) if picked.numel() else 0.0)
        hi = vmax if vmax is not None else (float(torch.quantile(picked, 0.98)) if picked.numel() else 1.0)
        scale = (v - lo) / (hi - lo if hi > lo else 1.0)
        rgb = colorize(scale[0], colors)
        out.append(torch.where(m, rgb, torch.zeros_like(rgb)))
    result = torch.stack(out)
    return result[0] if squeeze else result


def normals_to_rgb(normals: Tensor) -> Tensor:
    """Normal map to RGB by ``(1 - N) / 2``, clamped to ``[0, 1]``.

    Conventions:
        Camera-facing normals: blue faces the camera, green faces up, red faces left; a
        fronto-parallel surface ``(0, 0, -1)`` is ``(0.5, 0.5, 1)``.

    Args:
        normals: ``(B, 3, H, W)`` or ``(3, H, W)`` unit normals.

    Returns:
        RGB of the same shape.

    Example:
        >>> normals_to_rgb(torch.tensor([0.0, 0.0, -1.0]).view(3, 1, 1)).flatten().tolist()
        [0.5, 0.5, 1.0]
    """
    n, squeeze = _as_batch(normals, "normals", channels=3)
    rgb = ((1 - n) / 2).clamp(0, 1)
    return rgb[0] if squeeze else rgb


def to_uint8(image: Tensor | np.ndarray) -> np.ndarray:
    """An image in ``[0, 1]`` as an ``(H, W, 3)`` (or ``(H, W)``) ``uint8`` array.

    Args:
        image: ``(3, H, W)`` / ``(1, H, W)`` / ``(H, W)`` float tensor, or a uint8 array
            ``(H, W, 3)`` / ``(H, W)`` (returned unchanged).

    Returns:
        ``uint8`` array, channels last; one-channel images become ``(H, W, 3)`` grey.

    Example:
        >>> to_uint8(torch.tensor([1.0, 0.5, 0.0]).view(3, 1, 1)).tolist()
        [[[255, 128, 0]]]
    """
    if isinstance(image, np.ndarray):
        if image.dtype != np.uint8:
            raise TypeError(f"image must be a float tensor or a uint8 array, got an array of {image.dtype}")
        return image
    image = check_tensor(image, "image")
    check_floating(image, "image")
    x = image.detach().cpu()
    if x.dim() == 2:
        x = x[None]
    if x.dim() != 3 or x.shape[0] not in (1, 3):
        raise ValueError(f"image must have shape (3, H, W), (1, H, W) or (H, W), got {tuple(image.shape)}")
    x = x.expand(3, -1, -1)
    return (x.clamp(0, 1) * 255).round().to(torch.uint8).permute(1, 2, 0).contiguous().numpy()


def make_panel(
    images: Sequence[Tensor | np.ndarray],
    *,
    columns: int | None = None,
    padding: int = 2,
    background: int = 255,
) -> np.ndarray:
    """Tile images side by side (one row, or a grid of ``columns``) into one ``uint8`` array.

    Images may differ in size: each cell is as large as the largest image, and smaller
    images sit in its top-left corner.

    Args:
        images: float tensors in ``[0, 1]`` (``(3, H, W)``, ``(1, H, W)`` or ``(H, W)``)
            or ``uint8`` arrays ``(H, W, 3)``.
        columns: cells per row, default all in one row.
        padding: pixels between cells and around the panel.
        background: grey level of the padding.

    Returns:
        ``(H_panel, W_panel, 3)`` ``uint8``.

    Example:
        >>> make_panel([torch.zeros(3, 4, 5)] * 3, columns=2, padding=1).shape
        (11, 13, 3)
    """
    if len(images) == 0:
        raise ValueError("images must not be empty")
    tiles = [to_uint8(im) for im in images]
    tiles = [t if t.ndim == 3 else np.repeat(t[..., None], 3, axis=2) for t in tiles]
    cols = len(tiles) if columns is None else columns
    if cols < 1:
        raise ValueError(f"columns must be >= 1, got {columns}")
    if padding < 0:
        raise ValueError(f"padding must be >= 0, got {padding}")
    rows = -(-len(tiles) // cols)
    ch = max(t.shape[0] for t in tiles)
    cw = max(t.shape[1] for t in tiles)
    out = np.full(
        (rows * ch + (rows + 1) * padding, cols * cw + (cols + 1) * padding, 3), background, dtype=np.uint8
    )
    for i, t in enumerate(tiles):
        r, c = divmod(i, cols)
        y = padding + r * (ch + padding)
        x = padding + c * (cw + padding)
        out[y : y + t.shape[0], x : x + t.shape[1]] = t
    return out


def save_png(path: str | os.PathLike, image: Tensor | np.ndarray) -> None:
    r"""Write an image as an 8-bit RGB or greyscale PNG.

    The file is encoded here with the standard library (``zlib``), so the core needs no
    imaging package.

    Args:
        path: file to write.
        image: anything :func:`to_uint8` accepts.

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     save_png(pathlib.Path(d) / "x.png", torch.ones(3, 2, 2))
        ...     (pathlib.Path(d) / "x.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        True
    """
    pixels = to_uint8(image)
    height, width = pixels.shape[:2]
    color_type = 2 if pixels.ndim == 3 else 0  # PNG colour types: 2 = RGB, 0 = greyscale
    # Each scanline starts with filter byte 0 (no filtering).
    rows = np.concatenate([np.zeros((height, 1), np.uint8), pixels.reshape(height, -1)], axis=1)
    header = struct.pack(">IIBBBBB", width, height, 8, color_type, 0, 0, 0)
    with open(os.fspath(path), "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        for kind, data in ((b"IHDR", header), (b"IDAT", zlib.compress(rows.tobytes(), 6)), (b"IEND", b"")):
            f.write(struct.pack(">I", len(data)) + kind + data)
            f.write(struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))
