"""Timing and memory helpers shared by the benchmark scripts.

Times are medians over repeated runs after warm-up, in the same process as the
baseline they are compared with. Peak memory is measured in a fresh process per
case (Linux only): glibc is told to return every block of 64 KiB or more to the
system when freed, the case runs once to warm up, the resident-set high-water
mark is reset through ``/proc/self/clear_refs``, and the case runs again; the
rise of the mark over the resident set before the run is the peak of live
memory the case adds. (Those allocator settings slow code down, which is why
they are confined to the measuring process.)
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

import torch


def size_parser(description: str | None, *, height: int = 128, width: int = 416) -> argparse.ArgumentParser:
    """An argument parser with the ``--batch``, ``--height`` and ``--width`` every benchmark takes.

    Defaults are the paper's training size (batch 4, 128 x 416).
    """
    parser = argparse.ArgumentParser(
        description=description, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--height", type=int, default=height)
    parser.add_argument("--width", type=int, default=width)
    return parser


def machine() -> str:
    return (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, Python {platform.python_version()}"
    )


def median_ms(fn: Callable[[], object], repeats: int = 20, warmup: int = 3) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def _status_mb(key: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1]) / 1024.0
    raise KeyError(key)


def peak_rise_mb(fn: Callable[[], object]) -> float:
    """Inside a memory subprocess: resident-set peak that one call of ``fn`` adds (MB)."""
    fn()  # warm-up: lazy initialization, compilation, allocator state
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")  # reset the high-water mark VmHWM to the current resident set
    before = _status_mb("VmRSS")
    fn()
    return _status_mb("VmHWM") - before


def peak_memory_mb(module: str, argv: list[str]) -> float | None:
    """Run ``python -m module *argv`` in a fresh process tuned for measuring; parse its MB.

    ``None`` where the measurement is unsupported (not Linux).
    """
    if not sys.platform.startswith("linux"):
        return None
    env = dict(os.environ, MALLOC_MMAP_THRESHOLD_="65536", MALLOC_TRIM_THRESHOLD_="0")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run(
        [sys.executable, "-m", module, *argv],
        capture_output=True,
        text=True,
        env=env,
        check=True,
        cwd=root,
    )
    return float(out.stdout.strip().splitlines()[-1])


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"  # noqa: E731
    sep = "| " + " | ".join("-" * w for w in widths) + " |"
    return "\n".join([line(header), sep, *(line(r) for r in rows)])


def rst_table(header: list[str], rows: list[list[str]], caption: str = "") -> str:
    """A reStructuredText list-table (for the docs); stars are escaped, empty cells kept."""
    lines = [f".. list-table:: {caption}".rstrip(), "   :header-rows: 1", ""]
    for row in [header, *rows]:
        cells = [cell.replace("*", "\\*") if cell else chr(160) for cell in row]
        lines += [f"   {'*' if i == 0 else ' '} - {cell}" for i, cell in enumerate(cells)]
    return "\n".join(lines) + "\n"


def paired_ratio(before: list[float], after: list[float], resamples: int = 2000) -> str:
    """The median over rounds of ``after / before`` of the same round, with a 95 % bootstrap interval.

    Rounds pair the two versions in time, so their ratio cancels the drift that moves
    both; the interval is the percentile bootstrap of that median (fixed seed).
    """
    ratios = [a / b for b, a in zip(before, after, strict=True) if b > 0]
    if not ratios:
        return ""
    draw = random.Random(0)
    medians = sorted(statistics.median(draw.choices(ratios, k=len(ratios))) for _ in range(resamples))
    low, high = medians[int(0.025 * resamples)], medians[int(0.975 * resamples) - 1]
    return f"{statistics.median(ratios):.3f} [{low:.3f}, {high:.3f}]"
