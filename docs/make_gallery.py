"""Render the figures of the gallery page (docs/gallery.rst).

python docs/make_gallery.py      # writes docs/_static/gallery_*.png

Uses only the library (render_sequence, the KITTI-raw writer, depthnormal.viz) and
Pillow.
"""

from __future__ import annotations

import pathlib
import tempfile

import numpy as np
import torch
from PIL import Image

from depthnormal.formats.kitti import (
    project_velodyne,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
)
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_kitti_raw
from depthnormal.viz import depth_to_rgb, make_panel, normals_to_rgb

STATIC = pathlib.Path(__file__).parent / "_static"
FRAMES = (0, 3, 6)


def save_small_png(path: pathlib.Path, panel: np.ndarray) -> None:
    Image.fromarray(panel).save(path, optimize=True)
    print(f"{path.name}: {panel.shape[1]}x{panel.shape[0]}, {path.stat().st_size / 1024:.0f} KB")


def family_panel(family: str, seed: int) -> np.ndarray:
    seq = render_sequence(family, seed, max(FRAMES) + 1)
    inverse = 1.0 / seq.depth
    lo, hi = (float(torch.quantile(inverse.flatten().double(), q)) for q in (0.02, 0.98))
    tiles = []
    for t in FRAMES:
        tiles += [seq.images[t], depth_to_rgb(seq.depth[t], vmin=lo, vmax=hi), normals_to_rgb(seq.normals[t])]
    return make_panel(tiles, columns=3, padding=4)


def kitti_panel(seed: int) -> np.ndarray:
    """Image, rendered depth, and the depth of its Velodyne-like scan projected back (dilated)."""
    seq = render_sequence("street", seed, 1)
    height, width = seq.images.shape[-2:]
    with tempfile.TemporaryDirectory() as root:
        drive = write_kitti_raw(root, [seq])[0]
        calib = read_kitti_calibration(pathlib.Path(root) / "2011_09_26")
        scan = read_velodyne(drive.path / "velodyne_points" / "data" / "0000000000.bin")
    sparse = torch.from_numpy(project_velodyne(scan, velodyne_to_image(calib), height, width))
    # Dilate the points to 3x3 for visibility (nearest point wins).
    filled = torch.where(sparse > 0, sparse, torch.tensor(float("inf"), dtype=torch.float64))
    dilated = -torch.nn.functional.max_pool2d(-filled[None, None], 3, stride=1, padding=1)[0]
    inverse = 1.0 / seq.depth[0].double()
    lo, hi = (float(torch.quantile(inverse.flatten(), q)) for q in (0.02, 0.98))
    dense = depth_to_rgb(seq.depth[0].double(), vmin=lo, vmax=hi)
    points = depth_to_rgb(dilated, vmin=lo, vmax=hi, valid=torch.isfinite(dilated))
    return make_panel([seq.images[0], dense, points], columns=3, padding=4)


def main() -> None:
    STATIC.mkdir(exist_ok=True)
    save_small_png(STATIC / "gallery_street.png", family_panel("street", 0))
    save_small_png(STATIC / "gallery_room.png", family_panel("room", 2))
    save_small_png(STATIC / "gallery_street_more.png", family_panel("street", 7))
    save_small_png(STATIC / "gallery_room_more.png", family_panel("room", 5))
    save_small_png(STATIC / "gallery_kitti_scan.png", kitti_panel(0))


if __name__ == "__main__":
    main()
