"""Draw the "A distorting lens" picture of the "Your own video" tutorial.

python docs/make_lens_figure.py      # seconds

A frame of the hand-held room video recorded through the study's lens
(:data:`benchmarks.distorted.LENS`, barrel distortion), the frame as ``FrameFolder``
reads it with ``distortion`` (undistorted into the widest pinhole view it fills), and the
depth of each, written to ``docs/_static/own_video_lens.png``.
"""

from __future__ import annotations

import pathlib
import sys

import torch
from PIL import Image

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.distorted import LENS  # noqa: E402
from benchmarks.hand_held import hand_held_video  # noqa: E402
from depthnormal.sfm.lens import undistortion  # noqa: E402
from depthnormal.viz import depth_to_rgb, make_panel  # noqa: E402

STATIC = ROOT / "docs" / "_static"


def main() -> None:
    video = hand_held_video(2000, 1, 0.25, 0, distortion=LENS)
    lens = undistortion(video.intrinsics, torch.tensor(LENS), tuple(video.images.shape[-2:]))
    image, depth = video.images[0], video.depth[0]
    tiles = [image, lens.image(image), depth_to_rgb(depth), depth_to_rgb(lens.depth(depth))]
    Image.fromarray(make_panel(tiles, columns=2)).save(STATIC / "own_video_lens.png", optimize=True)
    f, f2 = float(video.intrinsics[0, 0]), float(lens.intrinsics[0, 0])
    print(f"wrote {STATIC / 'own_video_lens.png'}; focal length {f:.1f} px recorded, {f2:.1f} px undistorted")


if __name__ == "__main__":
    main()
