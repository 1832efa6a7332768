"""Draw the "A real scene, re-filmed" picture of the "Your own video" tutorial.

python docs/make_real_scene_figure.py --path SEED RUN_DIR [RUN_DIR ...]      # seconds

``RUN_DIR``: runs of ``python -m benchmarks.frames_study --scene motorcycle --seed SEED``
(each holds ``checkpoint.pt`` and ``config.json``), drawn in the order given. For frame
80 of the training video (path ``SEED``): the frame, its ground-truth depth (black: none)
and each run's predicted depth, median-scaled to the ground truth and drawn on the
ground truth's colour scale, written to ``docs/_static/own_video_real_scene.png``.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import torch
from PIL import Image

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.real_scene import refilmed_video  # noqa: E402
from depthnormal.sfm.predict import predict_depth  # noqa: E402
from depthnormal.sfm.restore import read_run_checkpoint  # noqa: E402
from depthnormal.viz import depth_to_rgb, make_panel  # noqa: E402

STATIC = ROOT / "docs" / "_static"
FRAME = 80


def predicted_depth(run: pathlib.Path, image: torch.Tensor) -> torch.Tensor:
    """The depth ``(1, H, W)`` that the run's DispNet predicts for ``image`` ``(3, H, W)``, at its size."""
    restored = read_run_checkpoint(run / "checkpoint.pt", resume=False)
    return predict_depth(restored.depth_network(), image, (restored.config.height, restored.config.width))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--path", type=int, default=0, help="the training video's path seed (frames_study --seed)"
    )
    parser.add_argument("runs", nargs="+", help="run folders, drawn in this order")
    args = parser.parse_args(argv)
    video = refilmed_video(args.path, 120, 40)  # the study's training video: 120 frames, 40 at rest
    image, truth = video.images[FRAME], video.depth[FRAME]
    known = truth > 0
    inverse = 1.0 / truth[known]
    vmin, vmax = float(inverse.quantile(0.02)), float(inverse.quantile(0.98))
    tiles = [image, depth_to_rgb(truth, vmin=vmin, vmax=vmax, valid=known)]
    for run in args.runs:
        depth = predicted_depth(pathlib.Path(run), image)
        depth = depth * truth[known].median() / depth[known].median()
        tiles.append(depth_to_rgb(depth, vmin=vmin, vmax=vmax))
    out = STATIC / "own_video_real_scene.png"
    Image.fromarray(make_panel(tiles, columns=2)).save(out, optimize=True)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
