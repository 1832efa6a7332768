"""What ``--distortion`` adds to reading a frames folder.

Usage::

    python -m benchmarks.bench_lens                    # 720p and 1080p frames, 24 of each
    python -m benchmarks.bench_lens --frames 8 --rounds 3

A folder of JPEG frames (a rendered room upsampled to the size, so that they decode as
camera frames do) is read by :class:`~depthnormal.sfm.data.frames.FrameFolder` at the
hand-held recipe's training size (96 x 128), as it is and through the study's barrel lens
(:data:`benchmarks.distorted.LENS`); and the undistortion of one frame size is built
alone (:func:`~depthnormal.sfm.lens.undistortion`: the focal scale's bisection and the
sampling grid). The table gives the median over interleaved rounds, milliseconds a frame
for reading (the undistortion's building shared out) and milliseconds for building once,
and the ratio to reading a frame without a lens.
Reading happens once per run, before the first step.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import torch
import torch.nn.functional as F

from benchmarks.distorted import LENS
from benchmarks.hand_held import phone_intrinsics
from benchmarks.harness import machine, markdown_table
from depthnormal.sfm.data._io import save_image
from depthnormal.sfm.data.frames import FrameFolder
from depthnormal.sfm.lens import undistortion
from depthnormal.synthetic import make_scene, render_frame

SIZES = ((720, 1280), (1080, 1920))
TRAIN_SIZE = (96, 128)


def write_folder(folder: Path, size: tuple[int, int], frames: int) -> torch.Tensor:
    """``frames`` JPEG frames of ``size`` in ``folder``; returns their ``(3, 3)`` intrinsics."""
    scene = make_scene("room", 0)
    poses = scene.trajectory.world_to_camera(frames)
    small = (size[0] // 4, size[1] // 4)
    K = phone_intrinsics(*small).float()
    folder.mkdir(parents=True)
    for k in range(frames):
        image = render_frame(scene, poses[k], K, *small).image
        image = F.interpolate(image[None], size=size, mode="bilinear", align_corners=False)[0]
        save_image(folder / f"{k:06d}.jpg", image.clamp(0, 1), quality=90)
    return phone_intrinsics(*size).float()


def _seconds(work: Callable[[], object]) -> float:
    start = time.perf_counter()
    work()
    return time.perf_counter() - start


def measure(folder: Path, size: tuple[int, int], frames: int, rounds: int) -> list[list[str]]:
    """The table rows of one frame size (a folder of ``frames`` frames is written first)."""
    K = write_folder(folder, size, frames)
    intrinsics = [float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])]
    coefficients = torch.tensor(LENS)
    cases: dict[str, Callable[[], object]] = {
        "read": lambda: FrameFolder(folder, intrinsics, size=TRAIN_SIZE),
        "read --distortion": lambda: FrameFolder(
            folder, intrinsics, size=TRAIN_SIZE, distortion=coefficients
        ),
        "build the undistortion": lambda: undistortion(K, coefficients, size),
    }
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(rounds):
        for name, work in cases.items():
            times[name].append(_seconds(work))
    plain = statistics.median(times["read"]) / frames
    rows = []
    for name, values in times.items():
        per_frame = name.startswith("read")
        median = statistics.median(values) / (frames if per_frame else 1)
        unit = "ms a frame" if per_frame else "ms once"
        rows.append([f"{size[0]}x{size[1]}", name, f"{median * 1e3:.2f} {unit}", f"{median / plain:.2f}"])
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--frames", type=int, default=24, help="frames per folder")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds (median)")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for size in SIZES:
            rows += measure(Path(tmp) / f"{size[0]}p", size, args.frames, args.rounds)
    print(f"{machine()}; {args.frames} JPEG frames a folder, read at {TRAIN_SIZE[0]}x{TRAIN_SIZE[1]}, "
          f"lens {LENS}; median of {args.rounds} interleaved rounds\n")  # fmt: skip
    print(markdown_table(["frames", "case", "time", "/ reading a frame"], rows))


if __name__ == "__main__":
    main()
