"""Frames per second of the synthetic renderer.

Usage::

    python -m benchmarks.bench_render                 # 128x416 and 64x208, both families
    python -m benchmarks.bench_render --frames 20 --repeats 3

For each family and size, renders a ``--frames``-frame sequence ``--repeats`` times and
prints a Markdown table of the median milliseconds per frame and frames per second of

* ``render_frame`` called frame after frame in one thread (the scene built beforehand):
  the cost of one frame;
* ``render_sequence`` as users call it (scene construction included), which renders
  frames in ``torch.get_num_threads()`` threads at once;

plus the one-off scene construction time. Timings only; nothing is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from benchmarks.harness import machine, markdown_table
from depthnormal.synthetic import FAMILIES, default_intrinsics, make_scene, render_frame, render_sequence


def serial_ms(
    family: str, height: int, width: int, frames: int, repeats: int, seed: int
) -> tuple[float, float]:
    """(median ms per frame of serial render_frame, ms to build the scene)."""
    start = time.perf_counter()
    scene = make_scene(family, seed, frames).to(torch.float32)
    build_ms = 1e3 * (time.perf_counter() - start)
    poses = scene.trajectory.world_to_camera(frames).to(torch.float32)
    K = default_intrinsics(height, width, torch.float32)
    render_frame(scene, poses[0], K, height, width)  # warm-up
    per_frame = []
    for _ in range(repeats):
        start = time.perf_counter()
        for i in range(frames):
            render_frame(scene, poses[i], K, height, width)
        per_frame.append(1e3 * (time.perf_counter() - start) / frames)
    return statistics.median(per_frame), build_ms


def sequence_ms(family: str, height: int, width: int, frames: int, repeats: int, seed: int) -> float:
    """Median ms per frame of render_sequence (everything included)."""
    render_sequence(family, seed, 2, height, width)  # warm-up
    per_frame = []
    for _ in range(repeats):
        start = time.perf_counter()
        render_sequence(family, seed, frames, height, width)
        per_frame.append(1e3 * (time.perf_counter() - start) / frames)
    return statistics.median(per_frame)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rows = []
    for height, width in ((128, 416), (64, 208)):
        for family in FAMILIES:
            one, build = serial_ms(family, height, width, args.frames, args.repeats, args.seed)
            seq = sequence_ms(family, height, width, args.frames, args.repeats, args.seed)
            rows.append(
                [
                    f"{height}x{width}",
                    family,
                    f"{one:.1f}",
                    f"{1e3 / one:.1f}",
                    f"{seq:.1f}",
                    f"{1e3 / seq:.1f}",
                    f"{build:.0f}",
                ]
            )
    print(f"machine: {machine()}")
    print(f"float32, CPU, {args.frames}-frame sequences, median of {args.repeats}")
    print()
    header = [
        "size",
        "family",
        "render_frame ms",
        "render_frame fps",
        "render_sequence ms/frame",
        "render_sequence fps",
        "scene build ms",
    ]
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
