"""A study with the power to see the d-n effect: long stages, many seeds, paired bootstrap intervals.

Usage::

    python -m benchmarks.power_study --out runs/power                      # street
    python -m benchmarks.power_study --out runs/power_room --data room-stride5 room-stride10
    python -m benchmarks.power_study --quick --out runs/power_smoke        # a two-minute smoke run

For each data set and seed it trains, on the same data, weights and batches, the
Eq. 7 baseline (Zhou et al.), the full model (Eq. 9) and the full model with soft
edge weights in the d-n layers (``layer_alpha = 1``). Stage 1 (Eq. 7) is one run
per seed, shared exactly by the three variants (the trainer continues a stage-1
checkpoint under any stage-2 objective); stage 2 continues it. Each variant is
tested on held-out scenes (:func:`benchmarks.reproduce.run_family_seed`), and
``results.md`` gives, per variant, the mean per-seed difference to the baseline
with its 95 % paired bootstrap interval (:func:`depthnormal.sfm.paired.paired_difference`)
for Abs Rel, δ < 1.25 and the median normal error; ``results.json`` holds every
number and validation curve, ``curves.png`` the seed-mean validation Abs Rel.

The defaults are 5 seeds, 2000 + 800 steps at the quick recipe's size and
objective with a constant learning rate (``--stage1-steps``, ``--stage2-steps``,
``--seeds`` change them): 5 x (2000 + 3 x 800) = 22 000 steps per data set, about
75 minutes on a 2-core CPU by the step times of ``docs/benchmarks.rst``.

Each finished (data set, seed) is kept as ``<out>/<data>/seed<N>.json`` and reused
by a later run with the same options, so an interrupted study resumes where it
stopped, and seeds can be trained by separate processes (``--seeds 0 100`` in one,
``--seeds 200 300 400`` in another, both with one thread) before a last run with
all seeds writes the tables from the kept results (or ``--kept``: every seed kept
for each data set, whatever ``--seeds`` says; nothing is trained). ``--fresh``
ignores them.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import torch

from benchmarks.harness import markdown_table, rst_table
from benchmarks.reproduce import plot_curves, run_family_seed
from depthnormal.sfm import ABLATIONS, BASELINE_ROW, FULL_ROW, QUICK, TrainConfig, mean_curve
from depthnormal.sfm.paired import paired_difference

SOFT_ROW = "Ours (full, d-n alpha = 1)"
VARIANTS: dict[str, dict[str, Any]] = {
    BASELINE_ROW: ABLATIONS[BASELINE_ROW],
    FULL_ROW: ABLATIONS[FULL_ROW],
    SOFT_ROW: {**ABLATIONS[FULL_ROW], "layer_alpha": 1.0},
}
#: Data sets: (family, data fields). The room camera needs a stride (see benchmarks.reproduce).
DATA: dict[str, tuple[str, dict[str, Any]]] = {
    "street": ("street", {}),
    "room-stride5": ("room", {"frame_stride": 5, "frames_per_sequence": 30}),
    "room-stride10": ("room", {"frame_stride": 10, "frames_per_sequence": 40}),
}
#: The metrics compared, and whether lower is better.
METRICS = {"abs_rel": "Abs Rel", "a1": "δ<1.25", "normal_median": "median normal error°"}


def _settings(base: TrainConfig, name: str, test_scenes: int) -> dict[str, Any]:
    """What a kept seed's results depend on, as plain JSON values."""
    settings = {"config": dataclasses.asdict(base), "data": DATA[name][1], "test_scenes": test_scenes}
    return json.loads(json.dumps(settings, default=str))


def _read_kept(path: Path, settings: dict[str, Any]) -> dict[str, Any] | None:
    """The results kept at ``path`` if they were made with these settings."""
    if not path.is_file():
        return None
    record = json.loads(path.read_text())
    return record["results"] if record.get("settings") == settings else None


def _kept(out: Path, name: str, settings: dict[str, Any]) -> dict[int, dict[str, Any]]:
    """Every seed of data set ``name`` kept under ``out`` with these settings."""
    kept = {}
    for path in sorted((out / name).glob("seed*.json")):
        if (results := _read_kept(path, settings)) is not None:
            kept[int(path.stem.removeprefix("seed"))] = results
    return kept


def _seed_result(
    base: TrainConfig, name: str, seed: int, out: Path, test_scenes: int, fresh: bool
) -> dict[str, Any]:
    """One seed's results for data set ``name``: kept ones if their options match, else trained."""
    family, options = DATA[name]
    settings = _settings(base, name, test_scenes)
    path = out / name / f"seed{seed}.json"
    if not fresh and (kept := _read_kept(path, settings)) is not None:
        print(f"  {name} seed {seed}: kept results from {path}", flush=True)
        return kept
    results = run_family_seed(base, family, seed, VARIANTS, out / name, test_scenes, options)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"settings": settings, "results": results}, indent=2, default=str))
    return results


CONSTANT_ROW = "constant (train-set mean)"


def _mean_std(values: list[float]) -> str:
    if len(values) < 2:
        return f"{values[0]:.3f}"
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f}"


def level_rows(results: dict[int, dict[str, Any]]) -> list[list[str]]:
    """Per variant (and the constant depth): each metric's mean ± sample std over the seeds."""
    seeds = sorted(results)
    return [
        [variant, *(_mean_std([results[s][variant]["test"][key] for s in seeds]) for key in METRICS)]
        for variant in (*VARIANTS, CONSTANT_ROW)
    ]


def paired_rows(results: dict[int, dict[str, Any]]) -> list[list[str]]:
    """Per variant and metric: the baseline's mean, the mean per-seed difference and its interval."""
    seeds = sorted(results)
    rows = []
    for variant in (FULL_ROW, SOFT_ROW):
        for key, label in METRICS.items():
            base = [results[s][BASELINE_ROW]["test"][key] for s in seeds]
            values = [results[s][variant]["test"][key] for s in seeds]
            d = paired_difference(values, base)
            rows.append(
                [
                    variant,
                    label,
                    f"{sum(base) / len(base):.3f}",
                    f"{d.mean:+.4f}",
                    f"[{d.low:+.4f}, {d.high:+.4f}]{' *' if d.excludes_zero() else ''}",
                    " / ".join(f"{x:+.3f}" for x in d.differences),
                ]
            )
    return rows


LEVEL_HEADER = ["variant", *METRICS.values()]
PAIRED_HEADER = ["variant", "metric", "baseline mean", "variant - baseline", "95 % interval", "per seed"]
STAR = "(*: the interval excludes 0)"


def paired_table(results: dict[int, dict[str, Any]]) -> str:
    """Markdown: the variants' levels, then the paired differences to the baseline."""
    return (
        f"{markdown_table(LEVEL_HEADER, level_rows(results))}\n\n"
        f"{markdown_table(PAIRED_HEADER, paired_rows(results))}\n\n{STAR}\n"
    )


def paired_rst(name: str, results: dict[int, dict[str, Any]]) -> str:
    """The same two tables as reStructuredText list-tables (for the docs)."""
    levels = f"{name}: test metrics, mean ± std over {len(results)} seeds"
    paired = f"{name}: paired differences to the Eq. 7 baseline"
    star = STAR.replace("*", "\\*")  # a star is markup in rst
    return (
        f"{rst_table(LEVEL_HEADER, level_rows(results), levels)}\n"
        f"{rst_table(PAIRED_HEADER, paired_rows(results), paired)}\n{star}\n"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("runs/power"))
    parser.add_argument("--data", nargs="+", choices=sorted(DATA), default=["street"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 100, 200, 300, 400])
    parser.add_argument("--stage1-steps", type=int, default=2000)
    parser.add_argument("--stage2-steps", type=int, default=800)
    parser.add_argument("--val-every", type=int, default=200)
    parser.add_argument("--test-scenes", type=int, default=16)
    parser.add_argument("--quick", action="store_true", help="a smoke run: tiny sizes, 2 seeds")
    parser.add_argument(
        "--fresh", action="store_true", help="retrain seeds whose results are kept under --out"
    )
    parser.add_argument(
        "--kept",
        action="store_true",
        help="train nothing: tabulate, per data set, every seed kept under --out (ignores --seeds)",
    )
    args = parser.parse_args(argv)
    size = {"height": 64, "width": 208, "net_width": QUICK.net_width}
    if args.quick:
        args.seeds, args.stage1_steps, args.stage2_steps, args.val_every, args.test_scenes = (
            [0, 1],
            12,
            6,
            6,
            2,
        )
        size = {"height": 32, "width": 104, "net_width": 0.125}
    base = dataclasses.replace(
        QUICK,
        **size,
        stage1_steps=args.stage1_steps,
        stage2_steps=args.stage2_steps,
        lr_decay_fraction=0.0,  # the variants differ in their stage-2 objective only
        val_every=args.val_every,
        val_sequences=8,
        preview_every=0,
        checkpoint_every=0,
        log_every=100,
    )
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    record: dict[str, Any] = {"args": vars(args) | {"out": str(args.out)}, "data": {}}
    report = []
    rst: list[str] = []
    seeds_used: dict[str, list[int]] = {}
    curves: dict[str, Any] = {}
    for name in args.data:
        if args.kept:
            results = _kept(args.out, name, _settings(base, name, args.test_scenes))
            if not results:
                parser.error(f"--kept: no results of {name} with these options under {args.out}")
        else:
            results = {
                seed: _seed_result(base, name, seed, args.out, args.test_scenes, args.fresh)
                for seed in args.seeds
            }
        seeds_used[name] = sorted(results)
        record["data"][name] = {str(s): r for s, r in results.items()}
        curves[name] = {
            "curves": {v: mean_curve([results[s][v]["curve"] for s in results]) for v in VARIANTS}
        }
        report.append(f"## {name}\n\n{paired_table(results)}")
        rst.append(paired_rst(name, results))
    minutes = (time.perf_counter() - started) / 60
    # Kept seeds were trained earlier, maybe by other processes: report their own training time.
    trained = (
        sum(
            variant["seconds"]
            for per_seed in record["data"].values()
            for r in per_seed.values()
            for variant in r.values()
        )
        / 60
    )
    header = (
        f"Command: `python -m benchmarks.power_study {' '.join(sys.argv[1:] if argv is None else argv)}`; "
        f"{base.height}x{base.width}, net width {base.net_width}, "
        f"{base.stage1_steps} + {base.stage2_steps} steps (stage 1 shared), batch {base.batch_size}, "
        f"seeds {seeds_used}, constant learning rate {base.learning_rate}, quick recipe objective; "
        f"{torch.get_num_threads()} threads; {minutes:.1f} min for this run, "
        f"{trained:.1f} min of training and testing summed over all seeds' runs.\n\n"
    )
    record["minutes"] = minutes
    record["trained_minutes"] = trained
    (args.out / "results.md").write_text(header + "\n".join(report))
    (args.out / "results.rst").write_text("\n".join(rst))
    (args.out / "results.json").write_text(json.dumps(record, indent=2, default=str))
    plot_curves(curves, args.out / "curves.png")
    print(header + "\n".join(report))


if __name__ == "__main__":
    main()
