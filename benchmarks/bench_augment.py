"""Cost of the training augmentation: each transform against a copy of the batch and a training step.

Usage::

    python -m benchmarks.bench_augment                        # the paper's size: 128x416, B=4, width 1
    python -m benchmarks.bench_augment --height 96 --width 128 --net-width 0.25   # the hand-held recipe
    python -m benchmarks.bench_augment --device cuda

A batch of ``--batch`` 3-frame snippets; :func:`depthnormal.sfm.augment.augment_batch`
with each transform alone and all three (``flip``, ``zoom=0.15``, ``color=0.2``), a
``clone`` of the batch's tensors (the memory traffic of writing it once) and one training
step of the quick recipe's objective (both networks forward and backward, stage 1),
interleaved in rounds so that the machine's drift hits all alike. The table gives median
milliseconds and each one's ratio to the copy and to the step.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import torch

from benchmarks.harness import machine, markdown_table, size_parser
from depthnormal.losses import DepthNormalLoss
from depthnormal.sfm import TrainConfig, build_models, training_step
from depthnormal.sfm.augment import augment_batch, augmentation_generator


def _timed(fn: Callable[[], object], device: torch.device) -> float:
    if device.type == "cuda":
        torch.cuda.synchronize()
    start = time.perf_counter()
    fn()
    if device.type == "cuda":
        torch.cuda.synchronize()
    return 1e3 * (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__)
    parser.add_argument("--net-width", type=float, default=1.0)
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--device", default="cpu", help="cpu or cuda (default: cpu)")
    args = parser.parse_args(argv)
    device = torch.device(args.device)
    b, h, w = args.batch, args.height, args.width
    g = torch.Generator().manual_seed(0)
    K = torch.tensor([[0.9 * w, 0.0, (w - 1) / 2], [0.0, 0.9 * w, (h - 1) / 2], [0.0, 0.0, 1.0]])
    batch = {
        "target": torch.rand(b, 3, h, w, generator=g),
        "sources": torch.rand(b, 2, 3, h, w, generator=g),
        "intrinsics": K.expand(b, 3, 3).clone(),
    }
    batch = {k: v.to(device) for k, v in batch.items()}
    config = TrainConfig(height=h, width=w, net_width=args.net_width)
    disp_net, pose_net = (m.to(device) for m in build_models(config))
    objective = DepthNormalLoss(config.stage_objective(1))

    def step() -> None:
        total, _, _ = training_step(disp_net, pose_net, objective, batch)
        total.backward()

    step_counter = iter(range(10**9))

    def augment(**options: float | bool) -> Callable[[], object]:
        return lambda: augment_batch(batch, augmentation_generator(0, next(step_counter)), **options)

    cases: dict[str, Callable[[], object]] = {
        "copy of the batch": lambda: {k: v.clone() for k, v in batch.items()},
        "mirroring": augment(flip=True),
        "zoom 0.15": augment(zoom=0.15),
        "colour jitter 0.2": augment(color=0.2),
        "all three": augment(flip=True, zoom=0.15, color=0.2),
        "training step (stage 1)": step,
    }
    times: dict[str, list[float]] = {name: [] for name in cases}
    for fn in cases.values():  # warm-up
        fn()
    for _ in range(args.rounds):
        for name, fn in cases.items():
            times[name].append(_timed(fn, device))
    medians = {name: statistics.median(t) for name, t in times.items()}
    copy, train_step = medians["copy of the batch"], medians["training step (stage 1)"]
    rows = [
        [name, f"{ms:.3f}", f"{ms / copy:.2f}x", f"{ms / train_step:.4f}"] for name, ms in medians.items()
    ]
    print(machine())
    print(f"B={b}, 3-frame snippets at {h}x{w}, networks at width {args.net_width}, {device}; "
          f"median of {args.rounds} interleaved rounds")  # fmt: skip
    print()
    print(markdown_table(["case", "ms", "/ copy", "/ training step"], rows))


if __name__ == "__main__":
    main()
