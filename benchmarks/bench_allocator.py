"""The training step with glibc's default allocator settings against :func:`keep_freed_memory`.

Usage::

    python -m benchmarks.bench_allocator                                   # the quick recipe's step
    python -m benchmarks.bench_allocator --height 128 --width 416 --net-width 1 --recipe paper

:func:`depthnormal.sfm.allocator.keep_freed_memory` changes the C library's settings
for the rest of a process, so the two settings cannot share one process: each round
runs one fresh worker process per setting (the order alternating between rounds),
and each worker times eager float32 training steps as :mod:`benchmarks.bench_step`
does (stage 1 and stage 2, after four warm-up steps), and counts the minor page
faults and the CPU time of its timed steps (``getrusage``). The table gives, per
setting and stage, the median step over all rounds, the faults and the system CPU
time per step, and the ratio of the median step to the default's.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import statistics
import subprocess
import sys

import torch

from benchmarks.harness import machine, markdown_table, size_parser

SETTINGS = ("glibc default", "keep_freed_memory")


def _worker(args: argparse.Namespace) -> None:
    if args.worker == SETTINGS[1]:
        from depthnormal.sfm.allocator import keep_freed_memory

        if not keep_freed_memory():
            raise SystemExit("keep_freed_memory() is not supported here (needs Linux with glibc)")
    from benchmarks.bench_step import Variant, snippet_batch
    from depthnormal.sfm import RECIPES

    config = dataclasses.replace(
        RECIPES[args.recipe], height=args.height, width=args.width, net_width=args.net_width
    )
    cpu = torch.device("cpu")
    variant = Variant(config, {}, snippet_batch(args.batch, args.height, args.width, cpu), cpu)
    for stage in (1, 2, 1, 2):
        variant.step(stage)
    result = {}
    for stage in (1, 2):
        before = resource.getrusage(resource.RUSAGE_SELF)
        times = [variant.step(stage) for _ in range(args.steps)]
        after = resource.getrusage(resource.RUSAGE_SELF)
        result[stage] = {
            "times": times,
            "faults": (after.ru_minflt - before.ru_minflt) / args.steps,
            "system": (after.ru_stime - before.ru_stime) / args.steps,
        }
    print(json.dumps(result))


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__, height=64, width=208)
    parser.add_argument("--net-width", type=float, default=0.25)
    parser.add_argument("--recipe", choices=("quick", "paper"), default="quick")
    parser.add_argument(
        "--steps", type=int, default=10, help="timed steps per stage and worker (default: 10)"
    )
    parser.add_argument("--rounds", type=int, default=4, help="worker pairs, order alternating (default: 4)")
    parser.add_argument("--worker", choices=SETTINGS, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker is not None:
        _worker(args)
        return
    forwarded = [
        f"--batch={args.batch}",
        f"--height={args.height}",
        f"--width={args.width}",
        f"--net-width={args.net_width}",
        f"--recipe={args.recipe}",
        f"--steps={args.steps}",
    ]
    runs: dict[str, list[dict]] = {name: [] for name in SETTINGS}
    for round_ in range(args.rounds):
        for name in SETTINGS if round_ % 2 == 0 else SETTINGS[::-1]:
            out = subprocess.run(
                [sys.executable, "-m", "benchmarks.bench_allocator", *forwarded, f"--worker={name}"],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            runs[name].append({int(k): v for k, v in json.loads(out.splitlines()[-1]).items()})
            print(f"  round {round_ + 1}: {name} done", file=sys.stderr, flush=True)
    rows = []
    reference = {}
    for name in SETTINGS:
        for stage in (1, 2):
            times = [t for run in runs[name] for t in run[stage]["times"]]
            median = 1e3 * statistics.median(times)
            reference.setdefault(stage, median)
            faults = statistics.median(run[stage]["faults"] for run in runs[name])
            system = 1e3 * statistics.median(run[stage]["system"] for run in runs[name])
            rows.append(
                [
                    name,
                    str(stage),
                    f"{median:.1f}",
                    f"{faults:.0f}",
                    f"{system:.1f}",
                    f"{median / reference[stage]:.3f}",
                ]
            )
    print(
        f"B={args.batch}, {args.height}x{args.width}, net width {args.net_width}, {args.recipe} objective, "
        f"eager float32, {args.rounds} rounds of {args.steps} timed steps per stage, cpu ({machine()})\n"
    )
    header = [
        "allocator",
        "stage",
        "step ms (median)",
        "minor faults / step",
        "system CPU ms / step",
        "step / default",
    ]
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
