"""Speed and memory of the depth/normal layers against Kornia and a memory copy.

Usage::

    python -m benchmarks.bench_normals            # B=4, 1x128x416, float32, CPU
    python -m benchmarks.bench_normals --no-compile --repeats 10
    python -m benchmarks.bench_normals --rounds 9 --repeats 3   # interleaved, paired ratios

Prints a Markdown table of median forward and forward+backward times (ms), the
peak memory that one forward+backward adds (MB, measured in a fresh process per
case, see ``benchmarks/harness.py``),
and ratios to Kornia's ``depth_to_normals`` run in the same process: eager rows
against Kornia eager, compiled rows against both Kornia eager and Kornia compiled.
With ``--rounds R`` every case is timed (``--repeats`` runs, their median) once per
round, the cases in turn, so that the machine's drift hits all alike; the times are
medians over rounds, and the paired column is the median over rounds of each round's
ratio to Kornia eager, with a 95 % bootstrap interval (a point for one round).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections.abc import Callable

import kornia
import torch

from benchmarks.harness import (
    machine,
    markdown_table,
    median_ms,
    paired_ratio,
    peak_memory_mb,
    peak_rise_mb,
    size_parser,
)
from depthnormal import depth_to_normal, normal_to_depth, plane_fit_normal


def make_inputs(batch: int, height: int, width: int, seed: int = 0, device: str = "cpu"):
    g = torch.Generator().manual_seed(seed)
    depth = (1.0 + 9.0 * torch.rand(batch, 1, height, width, generator=g)).to(device)
    image = torch.rand(batch, 3, height, width, generator=g).to(device)
    K = torch.tensor(
        [[0.58 * width, 0.0, width / 2 - 0.5], [0.0, 1.92 * height, height / 2 - 0.5], [0, 0, 1.0]]
    )
    K = K.expand(batch, 3, 3).contiguous().to(device)
    normals = depth_to_normal(depth, K, image)
    return depth, image, K, normals


def cases(depth, image, K, normals) -> dict[str, tuple[Callable, tuple]]:
    """name -> (function of the differentiable inputs, differentiable inputs)."""
    copy_elems = (depth.numel() + image.numel() + normals.numel()) // 2  # read + write = forward bytes
    source = torch.rand(copy_elems, device=depth.device)
    return {
        "kornia depth_to_normals": (
            lambda d: kornia.geometry.depth.depth_to_normals(d, K),
            (depth,),
        ),
        "depth_to_normal (8 nb, edge-aware)": (lambda d: depth_to_normal(d, K, image), (depth,)),
        "depth_to_normal (4 nb, no image)": (
            lambda d: depth_to_normal(d, K, neighbors=4),
            (depth,),
        ),
        "normal_to_depth (edge-aware)": (
            lambda d, n: normal_to_depth(d, n, K, image),
            (depth, normals),
        ),
        "d2n -> n2d (training path)": (
            lambda d: normal_to_depth(d, depth_to_normal(d, K, image), K, image),
            (depth,),
        ),
        "d2n -> n2d (no image)": (
            lambda d: normal_to_depth(d, depth_to_normal(d, K), K),
            (depth,),
        ),
        "plane_fit_normal (3x3)": (lambda d: plane_fit_normal(d, K, image), (depth,)),
        "memory copy of the forward's bytes": (lambda s: s.clone(), (source,)),
    }


def _synchronized(run, device: torch.device):
    """``run`` followed by a wait for the GPU, so that times measure the work, not its launch."""
    if device.type != "cuda":
        return run

    def timed():
        run()
        torch.cuda.synchronize(device)

    return timed


def _forward(fn, inputs):
    def run():
        with torch.no_grad():
            return fn(*inputs)

    return run


def _forward_backward(fn, inputs):
    leaves = [x.detach().clone().requires_grad_(True) for x in inputs]

    def run():
        for leaf in leaves:
            leaf.grad = None
        out = fn(*leaves)
        out.backward(torch.ones_like(out))

    return run


def _memory_case(name: str, mode: str, batch: int, height: int, width: int) -> None:
    """Entry point of the measuring subprocess: print the peak MB of one forward+backward."""
    fn, diff_inputs = cases(*make_inputs(batch, height, width))[name]
    if mode == "compiled":
        fn = torch.compile(fn, fullgraph=True, dynamic=False)
    print(peak_rise_mb(_forward_backward(fn, diff_inputs)))


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__)
    parser.add_argument("--repeats", type=int, default=20, help="runs per case and round (their median)")
    parser.add_argument("--rounds", type=int, default=1, help="interleaved rounds over all cases")
    parser.add_argument("--no-compile", action="store_true")
    parser.add_argument("--no-memory", action="store_true")
    parser.add_argument("--skip-plane-fit-compile", action="store_true")
    parser.add_argument("--memory-case", nargs=2, metavar=("NAME", "MODE"), help=argparse.SUPPRESS)
    parser.add_argument("--device", default="cpu", help="cpu or cuda (default: cpu; cuda: no memory column)")
    args = parser.parse_args(argv)
    device = torch.device(args.device)
    if device.type == "cuda":
        args.no_memory = True  # the memory column measures the process's resident set (CPU)
    if args.memory_case:
        _memory_case(*args.memory_case, args.batch, args.height, args.width)
        return

    inputs = make_inputs(args.batch, args.height, args.width, device=args.device)
    table = cases(*inputs)
    modes = ["eager"] if args.no_compile else ["eager", "compiled"]
    runners: dict[tuple[str, str], tuple[Callable[[], object], Callable[[], object]]] = {}
    for mode in modes:
        for name, (fn, diff_inputs) in table.items():
            if mode == "compiled" and name.startswith("plane_fit") and args.skip_plane_fit_compile:
                continue
            f = torch.compile(fn, fullgraph=True, dynamic=False) if mode == "compiled" else fn
            runners[(mode, name)] = (
                _synchronized(_forward(f, diff_inputs), device),
                _synchronized(_forward_backward(f, diff_inputs), device),
            )
    per_round: dict[tuple[str, str], list[tuple[float, float]]] = {key: [] for key in runners}
    for r in range(args.rounds):
        warmup = 3 if r == 0 else 1  # the first round also compiles
        for key, (forward, forward_backward) in runners.items():
            times = (
                median_ms(forward, args.repeats, warmup),
                median_ms(forward_backward, args.repeats, warmup),
            )
            per_round[key].append(times)
            print(f"  round {r + 1}: {key[0]:8s} {key[1]:40s} {times}", file=sys.stderr, flush=True)
    results: dict[tuple[str, str], dict[str, float]] = {
        key: {
            "fwd": statistics.median(t[0] for t in values),
            "fwd+bwd": statistics.median(t[1] for t in values),
        }
        for key, values in per_round.items()
    }
    if not args.no_memory:
        size = [
            "--batch",
            str(args.batch),
            "--height",
            str(args.height),
            "--width",
            str(args.width),
        ]
        for mode, name in results:
            memory = peak_memory_mb("benchmarks.bench_normals", ["--memory-case", name, mode, *size])
            if memory is not None:
                results[(mode, name)]["mem"] = memory

    base = {m: results[(m, "kornia depth_to_normals")] for m in modes}
    kornia_rounds = [t[1] for t in per_round[("eager", "kornia depth_to_normals")]]
    header = [
        "mode",
        "op",
        "fwd ms",
        "fwd+bwd ms",
        "peak MB",
        "fwd+bwd / kornia eager",
        "the same, paired [95 % CI]",
    ]
    if "compiled" in modes:
        header.append("fwd+bwd / kornia compiled")
    rows = []
    for (mode, name), r in results.items():
        row = [
            mode,
            name,
            f"{r['fwd']:.2f}",
            f"{r['fwd+bwd']:.2f}",
            "-" if "mem" not in r else f"{r['mem']:.1f}",
            f"{r['fwd+bwd'] / base['eager']['fwd+bwd']:.2f}",
            paired_ratio(kornia_rounds, [t[1] for t in per_round[(mode, name)]]),
        ]
        if "compiled" in modes:
            row.append(f"{r['fwd+bwd'] / base['compiled']['fwd+bwd']:.2f}" if mode == "compiled" else "")
        rows.append(row)
    where = f"CPU ({machine()})" if device.type == "cpu" else torch.cuda.get_device_name(device)
    print(f"B={args.batch}, 1x{args.height}x{args.width}, float32, {where}\n")
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
