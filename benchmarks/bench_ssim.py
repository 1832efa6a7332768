"""The photometric term's SSIM map against Kornia's, forward + backward, at the objective's four scales.

Usage::

    python -m benchmarks.bench_ssim                          # 128x416 and its scales, B=4
    python -m benchmarks.bench_ssim --height 64 --width 208  # the quick recipe

Both compute the same map (the 3x3 Gaussian-window SSIM of
``kornia.metrics.ssim(x, y, window_size=3)``; ``tests/losses/test_ssim.py``
compares them to 1e-12): Kornia filters the five local moments with five
separable convolutions under autograd, :mod:`depthnormal.losses._ssim` filters the
stacked moments in one separable pass and has a closed-form backward. Times are
medians of forward+backward of the map's mean with respect to both images, in this
process, interleaved.
"""

from __future__ import annotations

import statistics
import time

import kornia
import torch

from benchmarks.harness import machine, markdown_table, size_parser
from depthnormal.losses._ssim import ssim_map


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__)
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args(argv)
    functions = {"kornia": lambda x, y: kornia.metrics.ssim(x, y, window_size=3), "fused": ssim_map}
    rows = []
    for level in range(4):
        h, w = args.height >> level, args.width >> level
        torch.manual_seed(level)
        x = torch.rand(args.batch, 3, h, w, requires_grad=True)
        y = torch.rand(args.batch, 3, h, w, requires_grad=True)
        times: dict[str, list[float]] = {name: [] for name in functions}
        for repeat in range(args.repeats + 3):
            for name, fn in functions.items():
                start = time.perf_counter()
                fn(x, y).mean().backward()
                if repeat >= 3:
                    times[name].append(time.perf_counter() - start)
        kornia_ms, fused_ms = (1e3 * statistics.median(times[name]) for name in functions)
        ratio = fused_ms / kornia_ms
        rows.append([f"{args.batch}x3x{h}x{w}", f"{kornia_ms:.2f}", f"{fused_ms:.2f}", f"{ratio:.2f}"])
    print(f"forward + backward, {args.repeats} repeats, {machine()}\n")
    print(markdown_table(["images", "Kornia ms", "fused ms", "fused / Kornia"], rows))


if __name__ == "__main__":
    main()
