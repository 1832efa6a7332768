"""What share of a training step the data pipeline takes.

Usage::

    python -m benchmarks.bench_data                                  # the paper's size, B=4, width 1
    python -m benchmarks.bench_data --height 64 --width 208 --net-width 0.25   # the quick recipe

Two sources, each feeding real training steps (eager float32, the Eq. 7 baseline
objective, :func:`depthnormal.sfm.training_step` + backward + Adam) through the
trainer's ``DataLoader`` (:class:`~depthnormal.sfm.StepBatchSampler`, its
collate function):

* **synthetic**: :class:`~depthnormal.synthetic.SyntheticSnippets`, which renders
  every sequence once, on construction (the time is reported apart), and then
  indexes tensors;
* **prepared strips**: :class:`~depthnormal.sfm.data.KittiPrepared` over
  SfMLearner-format JPEG strips (rendered here and written with
  :func:`~depthnormal.synthetic.export.write_sfmlearner`), decoded from disk for
  every snippet, as for KITTI.

For each, and for 0, 1 and 2 loader workers, the table gives the median time the
loop waits for a batch, the median step, and the wait's share of both together.
"""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time

import torch
from torch.utils.data import DataLoader

from benchmarks.harness import machine, markdown_table, size_parser
from depthnormal.losses import DepthNormalLoss
from depthnormal.sfm import QUICK, StepBatchSampler, build_models, training_step
from depthnormal.sfm.data import KittiPrepared
from depthnormal.sfm.step import collate
from depthnormal.synthetic import SyntheticSnippets, render_sequence
from depthnormal.synthetic.export import write_sfmlearner


def _loop(dataset, config, workers: int, steps: int) -> tuple[float, float]:
    """Median wait for a batch and median step, in ms, over ``steps`` steps after 2 warm-up steps."""
    disp_net, pose_net = build_models(config)
    optimizer = torch.optim.Adam([*disp_net.parameters(), *pose_net.parameters()], lr=1e-4)
    objective = DepthNormalLoss(config.stage_objective(1))
    sampler = StepBatchSampler(len(dataset), config.batch_size, seed=0, start_step=0, end_step=steps + 2)
    loader = DataLoader(dataset, batch_sampler=sampler, num_workers=workers, collate_fn=collate)
    waits, steps_ms = [], []
    iterator = iter(loader)
    for i in range(steps + 2):
        start = time.perf_counter()
        batch = next(iterator)
        fetched = time.perf_counter()
        total, _, _ = training_step(
            disp_net, pose_net, objective, batch, normalize_depth=config.normalize_depth
        )
        optimizer.zero_grad()
        total.backward()
        optimizer.step()
        if i >= 2:
            waits.append(fetched - start)
            steps_ms.append(time.perf_counter() - fetched)
    return 1e3 * statistics.median(waits), 1e3 * statistics.median(steps_ms)


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__)
    parser.add_argument("--net-width", type=float, default=1.0)
    parser.add_argument("--steps", type=int, default=12, help="timed steps per case (default: 12)")
    parser.add_argument("--sequences", type=int, default=8, help="rendered sequences per source (default: 8)")
    args = parser.parse_args(argv)
    config = dataclasses.replace(
        QUICK, height=args.height, width=args.width, net_width=args.net_width, batch_size=args.batch
    )
    started = time.perf_counter()
    synthetic = SyntheticSnippets(args.sequences, 10, 3, args.height, args.width)
    render_s = time.perf_counter() - started
    rows = []
    with tempfile.TemporaryDirectory() as root:
        sequences = [
            render_sequence("street", 1000 + i, 10, args.height, args.width) for i in range(args.sequences)
        ]
        write_sfmlearner(root, sequences, val_fraction=0.0)
        strips = KittiPrepared(root, "train", 3, (args.height, args.width))
        for name, dataset in (("synthetic", synthetic), ("prepared strips (JPEG)", strips)):
            for workers in (0, 1, 2):
                wait, step = _loop(dataset, config, workers, args.steps)
                rows.append(
                    [name, str(workers), f"{wait:.1f}", f"{step:.0f}", f"{100 * wait / (wait + step):.1f} %"]
                )
    print(
        f"B={args.batch}, {args.height}x{args.width}, net width {args.net_width}, "
        f"{args.steps} steps per case, "
        f"{machine()}; rendering {args.sequences} synthetic sequences on construction: {render_s:.1f} s\n"
    )
    print(markdown_table(["data", "workers", "wait for batch ms", "step ms", "wait share"], rows))


if __name__ == "__main__":
    main()
