"""Training previews: image, depth, normals and explainability mask as one PNG."""

from __future__ import annotations

import os
from typing import Any

import torch
from torch import Tensor

from depthnormal.geometry.depth_to_normal import depth_to_normal
from depthnormal.viz import depth_to_rgb, make_panel, normals_to_rgb, save_png


def training_preview(
    path: str | os.PathLike[str], batch: dict[str, Tensor], predictions: dict[str, Any], rows: int = 2
) -> None:
    """Write a panel of the first ``rows`` snippets of a batch.

    Columns: target image, predicted inverse depth, normals of the predicted depth
    (the depth-to-normal layer), and the explainability mask of the first source
    view (white = explained) when the network predicts one.

    Args:
        path: PNG file to write.
        batch: a training batch (``target``, ``intrinsics``).
        predictions: ``depths`` (list, finest first) and ``logits`` (list or None).
        rows: snippets to show.

    Example:
        >>> import tempfile, pathlib
        >>> K = torch.tensor([[20.0, 0.0, 23.5], [0.0, 20.0, 7.5], [0.0, 0.0, 1.0]]).expand(2, 3, 3)
        >>> batch = {"target": torch.rand(2, 3, 16, 48), "intrinsics": K}
        >>> predictions = {"depths": [1 + torch.rand(2, 1, 16, 48)], "logits": [torch.zeros(2, 2, 16, 48)]}
        >>> with tempfile.TemporaryDirectory() as d:
        ...     training_preview(pathlib.Path(d) / "preview.png", batch, predictions)
        ...     (pathlib.Path(d) / "preview.png").read_bytes()[1:4]
        b'PNG'
    """
    target = batch["target"].detach().float().cpu()
    depth = predictions["depths"][0].detach().float().cpu()
    intrinsics = batch["intrinsics"].detach().float().cpu()
    logits = predictions.get("logits")
    tiles = []
    n = min(rows, target.shape[0])
    with torch.no_grad():
        normals = depth_to_normal(depth[:n], intrinsics[:n], target[:n])
    for i in range(n):
        tiles += [target[i], depth_to_rgb(depth[i]), normals_to_rgb(normals[i])]
        if logits is not None:
            tiles.append(torch.sigmoid(logits[0][i, :1].detach().float().cpu()))
    save_png(path, make_panel(tiles, columns=4 if logits is not None else 3))
