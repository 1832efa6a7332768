"""Cost of one training step with the full objective over one baseline step.

Usage::

    python -m benchmarks.bench_step                       # the paper's size: 128x416, B=4, width 1
    python -m benchmarks.bench_step --height 64 --width 208 --net-width 0.25   # the quick recipe

One training step is what :func:`depthnormal.sfm.train` does per batch: both
networks forward, the 4-scale objective, backward through everything, an Adam
update. The baseline step uses the Eq. 7 objective (no d-n layers, the Zhou et
al. baseline and our stage 1); the full step uses Eq. 9 (the paper's model,
stage 2). Both run in this process, interleaved, on the same synthetic batch, and
the table gives median times and the ratio full / baseline (the paper's
throughput claim, and our target of at most 1.10 at the paper's size).
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time

import torch

from benchmarks.harness import machine, markdown_table, size_parser
from depthnormal.losses import DepthNormalLoss
from depthnormal.sfm import RECIPES, build_models, count_parameters, training_step
from depthnormal.synthetic import SyntheticSnippets


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__)
    parser.add_argument("--net-width", type=float, default=1.0)
    parser.add_argument(
        "--recipe", choices=sorted(RECIPES), default="paper", help="objective of this recipe (default: paper)"
    )
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    config = dataclasses.replace(
        RECIPES[args.recipe],
        height=args.height,
        width=args.width,
        net_width=args.net_width,
        batch_size=args.batch,
    )
    data = SyntheticSnippets(1, args.batch + 2, 3, args.height, args.width)
    items = [data[i] for i in range(args.batch)]
    batch = {k: torch.stack([it[k] for it in items]) for k in ("target", "sources", "intrinsics")}
    torch.manual_seed(0)
    disp_net, pose_net = build_models(config)
    optimizer = torch.optim.Adam([*disp_net.parameters(), *pose_net.parameters()], lr=config.learning_rate)
    objectives = {
        "baseline step (Eq. 7, no d-n)": DepthNormalLoss(config.stage_objective(1)),
        "full step (Eq. 9)": DepthNormalLoss(config.stage_objective(2)),
    }

    def step(objective: DepthNormalLoss) -> float:
        start = time.perf_counter()
        total, _, _ = training_step(
            disp_net, pose_net, objective, batch, normalize_depth=config.normalize_depth
        )
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        optimizer.step()
        return time.perf_counter() - start

    for objective in objectives.values():  # warm-up
        step(objective)
    times: dict[str, list[float]] = {name: [] for name in objectives}
    for _ in range(args.repeats):
        for name, objective in objectives.items():  # interleaved, so drift hits both alike
            times[name].append(step(objective))
            print(f"  {name}: {1e3 * times[name][-1]:.0f} ms", file=sys.stderr, flush=True)
    medians = {name: 1e3 * statistics.median(t) for name, t in times.items()}
    base = medians["baseline step (Eq. 7, no d-n)"]
    rows = [[name, f"{ms:.0f}", f"{ms / base:.3f}"] for name, ms in medians.items()]
    params = count_parameters(disp_net) + count_parameters(pose_net)
    print(
        f"B={args.batch}, {args.height}x{args.width}, net width {args.net_width} ({params:,} parameters), "
        f"{args.recipe} objective, {args.repeats} interleaved repeats, float32, CPU ({machine()})\n"
    )
    print(markdown_table(["step", "median ms", "ratio to baseline"], rows))


if __name__ == "__main__":
    main()
