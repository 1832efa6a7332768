"""Run the commands of the "Your own video" tutorial and draw its pictures.

python docs/make_own_video_figures.py      # a few minutes on a 2-core CPU

Renders the phone-like video of the tutorial, writes it as a frames folder, runs
``depthnormal train``, ``evaluate`` and ``predict`` exactly as the tutorial shows
them (in a temporary folder), then the same training on a hand-held room video, and
writes to ``docs/_static/``:

* ``own_video_frames.png`` -- every 10th frame of the video;
* ``own_video_predicted.png`` -- for three frames: the frame, the predicted depth
  (``predict``'s colour PNG), the predicted normals, and the true depth and normals;
* ``own_video_metrics.inc`` -- ``evaluate``'s table (model and constant depth) as reST;
* ``own_video_room.inc`` -- the same for the hand-held room video.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import sys
import tempfile
import time

import numpy as np
import torch
from PIL import Image

from depthnormal.sfm.cli import main as depthnormal
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames
from depthnormal.viz import depth_to_rgb, make_panel, normals_to_rgb

STATIC = pathlib.Path(__file__).parent / "_static"

# The tutorial's commands, run from the folder that holds my_video/ (keep them in step with own_video.rst).
TRAIN = (
    "train --data frames --data-dir my_video/frames --height 96 --width 128 --static-threshold 0.003 "
    "--stage1-steps 300 --stage2-steps 100 --out-dir runs/my_video"
)
EVALUATE = (
    "evaluate runs/my_video/checkpoint.pt --data frames --data-dir my_video/frames --depth-dir my_video/depth"
)
PREDICT = "predict runs/my_video/checkpoint.pt --data-dir my_video/frames --out my_video/predicted"
# The hand-held room video of the tutorial's last section, at the same budget.
ROOM_TRAIN = (
    "train --data frames --data-dir room_video/frames --height 96 --width 128 --frame-strides 1 2 4 "
    "--stage1-steps 300 --stage2-steps 100 --out-dir runs/room_video"
)
ROOM_EVALUATE = (
    "evaluate runs/room_video/checkpoint.pt --data frames --data-dir room_video/frames "
    "--depth-dir room_video/depth_png --depth-scale 1000 --max-depth 10"
)
LABELS = {
    "abs_rel": "Abs Rel",
    "sq_rel": "Sq Rel",
    "rmse": "RMSE",
    "a1": "δ<1.25",
    "normal_median": "normal median°",
    "depth_order": "depth order ρ",
}
FORMATS = {"normal_median": "{:.1f}", "depth_order": "{:+.2f}"}


def phone_video(family: str = "street"):
    """The tutorial's video: 60 frames of 256 x 192 through a phone-like 65-degree lens.

    ``street``: a phone on the dashboard of a car that waits 10 frames, then drives on;
    ``room``: a hand-held phone in a room.
    """
    height, width = 192, 256
    f = (width / 2) / math.tan(math.radians(65) / 2)
    K = torch.tensor([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])
    if family == "room":
        return render_sequence("room", 0, 60, height, width, intrinsics=K)
    video = render_sequence("street", 0, 50, height, width, intrinsics=K)
    order = [0] * 10 + list(range(50))  # the car waits 10 frames, then drives
    fields = ("images", "depth", "normals", "labels", "planar", "world_to_camera")
    return dataclasses.replace(video, **{name: getattr(video, name)[order] for name in fields})


def _save(path: pathlib.Path, panel: np.ndarray) -> None:
    Image.fromarray(panel).save(path, optimize=True)  # Pillow's filtered PNG: a third of the size


def run(command: str) -> None:
    started = time.perf_counter()
    status = depthnormal(command.split() + (["--no-progress"] if command.startswith("train") else []))
    print(f"depthnormal {command.split()[0]}: status {status}, {time.perf_counter() - started:.0f} s")
    if status != 0:
        sys.exit(status)


def metrics_include(path: pathlib.Path) -> str:
    results = json.loads(path.read_text())["results"]
    lines = [".. list-table::", "   :header-rows: 1", "", "   * - method"]
    lines += [f"     - {label}" for label in LABELS.values()]
    for name, metrics in results.items():
        lines.append(f"   * - {name}")
        lines += ["     - " + FORMATS.get(key, "{:.3f}").format(metrics[key]) for key in LABELS]
    return "\n".join(lines) + "\n"


def main() -> None:
    STATIC.mkdir(exist_ok=True)
    video = phone_video()
    with tempfile.TemporaryDirectory() as folder:
        os.chdir(folder)
        write_frames("my_video", video, image_format="jpg")
        run(TRAIN)
        run(EVALUATE)
        run(PREDICT)
        frames = [np.asarray(Image.open(f"my_video/frames/{t:06d}.jpg")) for t in range(0, len(video), 10)]
        _save(STATIC / "own_video_frames.png", make_panel(frames, columns=3))
        tiles = []
        for t in (10, 30, 50):
            name = f"{t:06d}"
            tiles += [
                np.asarray(Image.open(f"my_video/frames/{name}.jpg")),
                np.asarray(Image.open(f"my_video/predicted/depth_color/{name}.png")),
                np.asarray(Image.open(f"my_video/predicted/normals/{name}.png")),
                depth_to_rgb(video.depth[t]),
                normals_to_rgb(video.normals[t]),
            ]
        _save(STATIC / "own_video_predicted.png", make_panel(tiles, columns=5))
        metrics = pathlib.Path("runs/my_video/eval_frames/metrics.json")
        (STATIC / "own_video_metrics.inc").write_text(metrics_include(metrics))
        write_frames("room_video", phone_video("room"), image_format="jpg")
        run(ROOM_TRAIN)
        run(ROOM_EVALUATE)
        metrics = pathlib.Path("runs/room_video/eval_frames/metrics.json")
        (STATIC / "own_video_room.inc").write_text(metrics_include(metrics))
    print(
        f"wrote {STATIC}/own_video_frames.png, own_video_predicted.png, own_video_metrics.inc, "
        "own_video_room.inc"
    )


if __name__ == "__main__":
    main()
