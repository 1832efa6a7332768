"""Cost of one training step: the full objective against the baseline, and the speed options.

Usage::

    python -m benchmarks.bench_step                       # the paper's size: 128x416, B=4, width 1
    python -m benchmarks.bench_step --height 64 --width 208 --net-width 0.25   # the quick recipe
    python -m benchmarks.bench_step --variants "eager fp32,bf16 autocast"    # a subset
    python -m benchmarks.bench_step --device cuda --batch 16
    python -m benchmarks.bench_step --keep-freed-memory     # memory kept as the CLI keeps it

One training step is what :func:`depthnormal.sfm.train` does per batch: both
networks forward, the 4-scale objective, backward through everything, an Adam
update. The baseline step uses the Eq. 7 objective (no d-n layers, the Zhou et
al. baseline and our stage 1); the full step uses Eq. 9 (the paper's model,
stage 2). Every variant -- a combination of the trainer's speed options
(:mod:`depthnormal.sfm.acceleration`) -- runs in this process on the same batch,
with its own copy of the same initial networks; turns of a few steps (one
untimed, then ``--steps-per-turn`` timed, as in training, where a variant's steps
follow each other) are interleaved over variants and objectives so that drift
hits all alike. The table gives median
times, each variant's ratio to the plain eager float32 baseline step (for-loop
Adam, no speed option: the step before the options; the trainer's default is now
the "fused Adam" variant), the d-n
overhead (full / baseline within the variant), the same overhead paired in time
(the median over repeats of each repeat's full / baseline turn, with a 95 % bootstrap
interval: the machine's drift between repeats cancels in it; the stage that goes first
alternates between repeats) and, for compiled variants, the compilation time of the
first steps (not in the medians).
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time

import torch

from benchmarks.harness import machine, markdown_table, paired_ratio, size_parser
from depthnormal.losses import DepthNormalLoss
from depthnormal.sfm import RECIPES, build_models, count_parameters, training_step
from depthnormal.sfm.acceleration import compiled_objective, grad_scaler, make_adam, prepare_networks
from depthnormal.sfm.allocator import keep_freed_memory
from depthnormal.synthetic import SyntheticSnippets

#: name -> TrainConfig speed options; "eager fp32" (for-loop Adam, no option) is the reference.
VARIANTS: dict[str, dict[str, object]] = {
    "eager fp32": {},
    "channels_last": {"channels_last": True},
    "foreach Adam": {"adam": "foreach"},
    "fused Adam": {"adam": "fused"},
    "bf16 autocast": {"precision": "bf16"},
    "bf16 + channels_last": {"precision": "bf16", "channels_last": True},
    "fp16 autocast + scaler": {"precision": "fp16"},
    "compiled objective": {"compile_objective": True},
    "compiled objective + fused Adam": {"compile_objective": True, "adam": "fused"},
    "compiled": {"compile": True},
    "compiled + bf16": {"compile": True, "precision": "bf16"},
    "compiled + bf16 + channels_last + fused Adam": {
        "compile": True,
        "precision": "bf16",
        "channels_last": True,
        "adam": "fused",
    },
}


def compiles(name: str) -> bool:
    """Whether the variant ``name`` compiles something (its warm-up is a compilation)."""
    return bool(VARIANTS[name].get("compile") or VARIANTS[name].get("compile_objective"))


class Variant:
    """One variant's networks, optimizer, objectives and step."""

    def __init__(self, config, options: dict[str, object], batch, device: torch.device) -> None:
        self.precision = options.get("precision", "fp32")
        channels_last = bool(options.get("channels_last", False))
        compile_ = bool(options.get("compile", False))
        compile_objective = compile_ or bool(options.get("compile_objective", False))
        torch.manual_seed(0)
        self.disp_net, self.pose_net = (net.to(device) for net in build_models(config))
        prepare_networks([self.disp_net, self.pose_net], channels_last=channels_last, compile=compile_)
        params = [*self.disp_net.parameters(), *self.pose_net.parameters()]
        self.optimizer = make_adam(
            params, options.get("adam", "for-loop"), lr=config.learning_rate, betas=(0.9, 0.999), eps=1e-8
        )
        self.scaler = grad_scaler(self.precision, device)
        self.objectives = {
            stage: compiled_objective(DepthNormalLoss(config.stage_objective(stage)), compile_objective)
            for stage in (1, 2)
        }
        self.batch = dict(batch)
        if channels_last:
            self.batch["target"] = batch["target"].contiguous(memory_format=torch.channels_last)
        self.normalize_depth = config.normalize_depth
        self.device = device

    def step(self, stage: int) -> float:
        _synchronize(self.device)
        start = time.perf_counter()
        total, _, _ = training_step(
            self.disp_net,
            self.pose_net,
            self.objectives[stage],
            self.batch,
            normalize_depth=self.normalize_depth,
            precision=self.precision,
        )
        self.optimizer.zero_grad(set_to_none=True)
        if self.scaler is None:
            total.backward()
            self.optimizer.step()
        else:
            self.scaler.scale(total).backward()
            self.scaler.step(self.optimizer)
            self.scaler.update()
        _synchronize(self.device)
        return time.perf_counter() - start


def snippet_batch(batch_size: int, height: int, width: int, device: torch.device) -> dict[str, torch.Tensor]:
    """The one batch every variant steps on: the first snippets of a synthetic street sequence."""
    data = SyntheticSnippets(1, batch_size + 2, 3, height, width)
    items = [data[i] for i in range(batch_size)]
    return {k: torch.stack([it[k] for it in items]).to(device) for k in ("target", "sources", "intrinsics")}


def _synchronize(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__)
    parser.add_argument("--net-width", type=float, default=1.0)
    parser.add_argument(
        "--recipe", choices=sorted(RECIPES), default="paper", help="objective of this recipe (default: paper)"
    )
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--steps-per-turn",
        type=int,
        default=2,
        help="timed steps per variant and stage in a repeat (default: 2)",
    )
    parser.add_argument("--device", default="cpu", help="cpu or cuda (default: cpu)")
    parser.add_argument(
        "--keep-freed-memory",
        action="store_true",
        help="call depthnormal.sfm.allocator.keep_freed_memory() first, as the depthnormal command does",
    )
    parser.add_argument(
        "--variants",
        default=",".join(VARIANTS),
        help=f"comma-separated subset of: {', '.join(VARIANTS)} (default: all)",
    )
    args = parser.parse_args(argv)
    if args.keep_freed_memory and not keep_freed_memory():
        parser.error("--keep-freed-memory needs Linux with glibc")
    device = torch.device(args.device)
    names = [name.strip() for name in args.variants.split(",") if name.strip()]
    unknown = [name for name in names if name not in VARIANTS]
    if unknown:
        parser.error(f"unknown variants {unknown}; known: {list(VARIANTS)}")
    if "eager fp32" not in names:
        names.insert(0, "eager fp32")

    config = dataclasses.replace(
        RECIPES[args.recipe],
        height=args.height,
        width=args.width,
        net_width=args.net_width,
        batch_size=args.batch,
    )
    batch = snippet_batch(args.batch, args.height, args.width, device)
    variants = {name: Variant(config, VARIANTS[name], batch, device) for name in names}
    compile_seconds: dict[str, float] = {}
    for name, variant in variants.items():  # warm-up; compiled variants compile here
        started = time.perf_counter()
        for stage in (1, 2, 1, 2):
            variant.step(stage)
        compile_seconds[name] = time.perf_counter() - started
        print(f"  warm-up {name}: {compile_seconds[name]:.1f} s", file=sys.stderr, flush=True)
    times: dict[tuple[str, int], list[float]] = {(name, stage): [] for name in names for stage in (1, 2)}
    turns: dict[tuple[str, int], list[float]] = {key: [] for key in times}  # each turn's median
    for repeat in range(args.repeats):
        for name, variant in variants.items():
            # Which stage goes first alternates, so that neither always follows another variant.
            for stage in (1, 2) if repeat % 2 == 0 else (2, 1):
                # Training runs one variant's steps back to back: the first step of a turn warms
                # the caches the other variants evicted, and only the steps after it are timed.
                turn = [variant.step(stage) for _ in range(1 + args.steps_per_turn)]
                times[(name, stage)].extend(turn[1:])
                turns[(name, stage)].append(statistics.median(turn[1:]))
        print(f"  repeat done: {[round(1e3 * t[-1]) for t in times.values()]}", file=sys.stderr, flush=True)
    medians = {key: 1e3 * statistics.median(t) for key, t in times.items()}
    reference = medians[("eager fp32", 1)]
    rows = []
    for name in names:
        base, full = medians[(name, 1)], medians[(name, 2)]
        compiled = compiles(name)
        rows.append(
            [
                name,
                f"{base:.0f}",
                f"{full:.0f}",
                f"{base / reference:.3f}",
                f"{full / reference:.3f}",
                f"{full / base:.3f}",
                paired_ratio(turns[(name, 1)], turns[(name, 2)]),
                f"{compile_seconds[name]:.0f}" if compiled else "",
            ]
        )
    params = count_parameters(variants[names[0]].disp_net) + count_parameters(variants[names[0]].pose_net)
    where = machine() if device.type == "cpu" else torch.cuda.get_device_name(device)
    print(
        f"B={args.batch}, {args.height}x{args.width}, net width {args.net_width} ({params:,} parameters), "
        f"{args.recipe} objective, {args.repeats} interleaved repeats of {args.steps_per_turn} timed steps, "
        f"{device.type} ({where})\n"
    )
    header = [
        "variant",
        "baseline step ms",
        "full step ms",
        "baseline / eager fp32 baseline",
        "full / eager fp32 baseline",
        "d-n overhead (full / baseline)",
        "d-n overhead, paired [95 % CI]",
        "warm-up s (compile)",
    ]
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
