"""Image files of the writers (Pillow, imported on first use)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _save_image(path: Path, array: np.ndarray, image_format: str, quality: int) -> None:
    """Save ``(H, W, 3)`` uint8 ``array`` as ``"jpg"`` (at ``quality``) or ``"png"``."""
    try:
        from PIL import Image
    except ImportError as error:  # pragma: no cover - depends on the environment
        raise ImportError("the writers need Pillow: pip install 'depthnormal[sfm]'") from error
    image = Image.fromarray(array)
    if image_format == "jpg":
        image.save(path, format="JPEG", quality=quality)
    else:
        image.save(path, format="PNG")
