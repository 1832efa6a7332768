"""Speed of inverse warping and of the full 4-scale objective against its Eq. 7 baseline.

Usage::

    python -m benchmarks.bench_objective              # B=4, 128x416, 2 sources, 4 scales
    python -m benchmarks.bench_objective --no-compile
    python -m benchmarks.bench_objective --no-compile --keep-freed-memory  # memory kept as the CLI keeps it
    python -m benchmarks.bench_objective --no-compile --extensions --ssim-weight 0.85 --height 96 --width 128

Prints median forward and forward+backward times (ms) of ``inverse_warp`` and of
``DepthNormalLoss`` with the d-n layers on (Eq. 9, the paper's full model) and off
(Eq. 7, the Zhou et al. baseline), eager and under ``torch.compile``, all in one
process, the ratio full / baseline and the time the d-n terms add. Two more rows
switch off one Eq. 9 term each (gradient matching, normal smoothness) and a third
both, so that the layers' own share is their difference to the baseline. The eager
full model runs once more with the value checks off
(``depthnormal.disable_checks()``: no host reads; under ``torch.compile`` they are
always skipped). Gradients flow to the depths, the pose vectors and the
explainability logits, as in training.

Every case is warmed up (compiled) first; then ``--repeats`` rounds each time every
case a few times in turn, so that the machine's drift hits all cases alike. The
table gives the median over rounds of each round's median, and the added time is the
median over rounds of the paired difference to the baseline of the same round.
``--extensions`` adds the automask, the automask with the per-pixel minimum and the
matched exposure (``ObjectiveConfig.automask``, ``min_reprojection``,
``match_exposure``) to both objectives, and
``--ssim-weight`` sets the photometric term's SSIM share in every case.
Compiled cases are timed with gradients only (a forward under ``torch.no_grad``
would compile a second graph; training runs forward+backward).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import sys
import time
from collections.abc import Callable

import torch

from benchmarks.harness import machine, markdown_table, median_ms, size_parser
from depthnormal import disable_checks, inverse_warp, pose_vec_to_matrix
from depthnormal.losses import DepthNormalLoss, ObjectiveConfig
from depthnormal.sfm.allocator import keep_freed_memory


def make_inputs(batch: int, height: int, width: int, scales: int, sources: int, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    target = torch.rand(batch, 3, height, width, generator=g)
    src = torch.rand(batch, sources, 3, height, width, generator=g)
    depths = [
        1.0 + 9.0 * torch.rand(batch, 1, height // 2**s, width // 2**s, generator=g) for s in range(scales)
    ]
    vec = 0.01 * torch.randn(batch, sources, 6, generator=g)
    logits = [torch.randn(batch, sources, height // 2**s, width // 2**s, generator=g) for s in range(scales)]
    K = torch.tensor(
        [[0.58 * width, 0.0, width / 2 - 0.5], [0.0, 1.92 * height, height / 2 - 0.5], [0, 0, 1.0]]
    )
    return target, src, depths, vec, logits, K


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__)
    parser.add_argument("--scales", type=int, default=4)
    parser.add_argument("--sources", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--no-compile", action="store_true")
    parser.add_argument(
        "--ssim-weight", type=float, default=0.0, help="SSIM share of the photometric term (quick: 0.85)"
    )
    parser.add_argument(
        "--extensions",
        action="store_true",
        help="also time Eq. 7 and Eq. 9 with the automask, with the automask and the per-pixel minimum, "
        "and with the matched exposure",
    )
    parser.add_argument(
        "--keep-freed-memory",
        action="store_true",
        help="call depthnormal.sfm.allocator.keep_freed_memory() first, as the depthnormal command does",
    )
    args = parser.parse_args(argv)
    if args.keep_freed_memory and not keep_freed_memory():
        parser.error("--keep-freed-memory needs Linux with glibc")

    target, src, depths, vec, logits, K = make_inputs(
        args.batch, args.height, args.width, args.scales, args.sources
    )
    leaves = [*depths, vec, *logits]

    def objective(config: ObjectiveConfig):
        loss = DepthNormalLoss(dataclasses.replace(config, ssim_weight=args.ssim_weight))

        def run(*xs):
            ds, v, ls = xs[: args.scales], xs[args.scales], xs[args.scales + 1 :]
            total, _ = loss(target, src, list(ds), pose_vec_to_matrix(v, "euler"), K, list(ls))
            return total

        return run

    def warp(d, v):
        warped, _ = inverse_warp(src[:, 0], d, pose_vec_to_matrix(v[:, 0], "euler"), K)
        return warped

    def without_checks(fn):
        def run(*xs):
            with disable_checks():
                return fn(*xs)

        return run

    baseline = "objective, Eq. 7 baseline (no d-n)"
    full = "objective, Eq. 9 full model"
    checks_off = "objective, Eq. 9 full model, checks off"
    cases = {
        "inverse_warp (1 source, full scale)": (warp, [depths[0], vec]),
        baseline: (objective(ObjectiveConfig(depth_normal=False)), leaves),
        full: (objective(ObjectiveConfig()), leaves),
        "Eq. 9 without gradient matching": (objective(ObjectiveConfig(gradient_weight=0.0)), leaves),
        "Eq. 9 without normal smoothness": (objective(ObjectiveConfig(normal_smoothness=False)), leaves),
        "Eq. 9, the layers only (neither)": (
            objective(ObjectiveConfig(gradient_weight=0.0, normal_smoothness=False)),
            leaves,
        ),
        checks_off: (without_checks(objective(ObjectiveConfig())), leaves),
    }
    if args.extensions:
        for label, depth_normal in (("Eq. 7", False), ("Eq. 9", True)):
            for extra, options in (
                ("automask", {"automask": True}),
                ("automask + minimum", {"automask": True, "min_reprojection": True}),
                ("matched exposure", {"match_exposure": True}),
            ):
                config = ObjectiveConfig(depth_normal=depth_normal, **options)
                cases[f"{label} + {extra}"] = (objective(config), leaves)
    modes = ["eager"] if args.no_compile else ["eager", "compiled"]
    runners: dict[tuple[str, str], tuple[Callable[[], None] | None, Callable[[], None]]] = {}
    for mode in modes:
        for name, (fn, inputs) in cases.items():
            if mode == "compiled" and name == checks_off:
                continue
            f = torch.compile(fn, fullgraph=True, dynamic=False) if mode == "compiled" else fn
            grads = [x.detach().clone().requires_grad_(True) for x in inputs]

            def forward(f=f, xs=inputs):
                with torch.no_grad():
                    f(*xs)

            def forward_backward(f=f, xs=grads):
                for x in xs:
                    x.grad = None
                out = f(*xs)
                out.backward(torch.ones_like(out))

            started = time.perf_counter()
            forward_backward()
            forward_backward()
            warm_up = time.perf_counter() - started
            print(f"  warm-up {mode:8s} {name}: {warm_up:.1f} s", file=sys.stderr, flush=True)
            runners[(mode, name)] = (forward if mode == "eager" else None, forward_backward)
    rounds: dict[tuple[str, str], list[tuple[float, float]]] = {key: [] for key in runners}
    for r in range(args.repeats):
        for key, (fwd, fb) in runners.items():
            rounds[key].append((median_ms(fwd, 3, warmup=1) if fwd else math.nan, median_ms(fb, 3, warmup=1)))
        print(f"  round {r + 1} of {args.repeats} done", file=sys.stderr, flush=True)
    rows = []
    for (mode, name), values in rounds.items():
        fwd = statistics.median(v[0] for v in values)
        fb = statistics.median(v[1] for v in values)
        ratio = added = ""
        if name.startswith(("objective", "Eq.")):
            base = rounds[(mode, baseline)]
            ratio = f"{fb / statistics.median(v[1] for v in base):.2f}"
            added = f"{statistics.median(v[1] - b[1] for v, b in zip(values, base, strict=True)):.1f}"
        rows.append([mode, name, "" if math.isnan(fwd) else f"{fwd:.1f}", f"{fb:.1f}", ratio, added])
    print(
        f"B={args.batch}, {args.height}x{args.width}, {args.sources} sources, {args.scales} scales, "
        f"float32, {args.repeats} interleaved rounds, CPU ({machine()})\n"
    )
    header = ["mode", "case", "fwd ms", "fwd+bwd ms", "fwd+bwd / baseline", "fwd+bwd ms added"]
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
