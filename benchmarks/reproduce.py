"""Reproduce the paper's ablation (Table 1) and normal (Table 3) tables on synthetic scenes.

Trains, on the same data, budget and seeds, the Eq. 7 baseline ("no d-n", Zhou et
al.'s objective), each ablation row of the paper's Table 1 and the full model, on
the ``street`` and ``room`` families, then evaluates each on held-out scenes with
exact ground truth (16 per family, disjoint from training and validation) and
writes, to ``--out``:

* ``results.md``: Table 1-style depth and Table 3-style normal tables (mean ± std
  over seeds), steps for the full model to reach the baseline's final validation
  Abs Rel, and the edge-weight ``alpha`` sweep of the d-n layers;
* ``results.json``: every number behind them;
* ``abs_rel_vs_steps.png``: validation Abs Rel against steps for each variant.

Runs that differ only in their stage-2 objective share their stage-1 checkpoint:
the trainer continues a stage-1 checkpoint under any stage-2 options, and the
result equals an uninterrupted run's loss for loss (``tests/sfm/test_checkpoint.py``),
so sharing is exact and saves most of the time. The tables come from
:func:`depthnormal.sfm.summarize_ablations`.

The defaults fit in about an hour on a 2-core CPU::

    python benchmarks/reproduce.py --out runs/reproduce

``--quick`` is a two-minute smoke version (tiny sizes, one seed, one family).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import torch

from depthnormal import DEFAULT_ALPHA
from depthnormal.sfm import (
    ABLATIONS,
    BASELINE_ROW,
    FULL_ROW,
    QUICK,
    TrainConfig,
    constant_predictor,
    evaluate_dataset,
    evaluate_predictor,
    results_from_summary,
    summarize_ablations,
    train,
)
from depthnormal.sfm.data import build_datasets
from depthnormal.synthetic import SyntheticEvaluation

# The alpha sweep of the d-n layers; 0 and the default are rows of ABLATIONS.
SWEEP_ALPHAS = (0.0, 1.0, 10.0, DEFAULT_ALPHA)
# The room camera moves ~1.7 cm per frame: at 64x208 the ground-truth depth lowers the
# photometric loss only 3 % below a constant depth's (street: 52 %), so depth is
# barely observable from neighboring frames. Every 5th frame gives 21 %
# (``python -m benchmarks.observability``), as NYUv2 training subsamples its video.
FAMILY_DATA: dict[str, dict[str, Any]] = {
    "street": {},
    "room": {"frame_stride": 5, "frames_per_sequence": 30},
}
TEST_BASE_SEED = 500_000  # test scenes: evaluation seeds 10**6 + 500000 + i, disjoint from validation


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name.lower()).strip("_")


def _read_curve(path: Path) -> list[tuple[int, float]]:
    if not path.is_file():
        return []
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    step, abs_rel = header.index("step"), header.index("abs_rel")
    return [(int(r.split(",")[step]), float(r.split(",")[abs_rel])) for r in lines[1:] if r]


def _stage1_key(config: TrainConfig) -> str:
    return json.dumps(dataclasses.asdict(config.stage_objective(1).effective()), sort_keys=True, default=str)


def run_family_seed(
    base: TrainConfig,
    family: str,
    seed: int,
    variants: dict[str, dict[str, Any]],
    out: Path,
    test_scenes: int,
    data_options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Train every variant for one family and seed; returns test metrics and curves.

    ``data_options``: the family's data fields (default ``FAMILY_DATA[family]``).
    """
    results: dict[str, Any] = {}
    stage1: dict[str, Path] = {}
    data = None
    test_set = SyntheticEvaluation(
        test_scenes, 1, base.height, base.width, families=(family,), base_seed=TEST_BASE_SEED
    )
    for name, options in variants.items():
        config = dataclasses.replace(
            base,
            family=family,
            seed=seed,
            objective=dataclasses.replace(base.objective, **options),
            **(FAMILY_DATA[family] if data_options is None else data_options),
            out_dir=str(out / family / f"seed{seed}" / _slug(name)),
        )
        key = _stage1_key(config)
        started = time.perf_counter()
        if data is None:  # rendered once per family and seed, shared by every variant
            data = build_datasets(config)
        if key not in stage1:
            shared = dataclasses.replace(
                config, stage2_steps=0, out_dir=str(out / family / f"seed{seed}" / f"stage1_{len(stage1)}")
            )
            stage1[key] = train(shared, progress=False, datasets=data, overwrite=True).checkpoint  # type: ignore[assignment]
        first = Path(stage1[key]).parent
        result = train(config, resume=stage1[key], progress=False, datasets=data, overwrite=True)
        result.disp_net.eval()
        metrics = evaluate_dataset(result.disp_net, test_set)
        curve = _read_curve(first / "val.csv") + _read_curve(Path(config.out_dir) / "val.csv")
        results[name] = {"test": metrics, "curve": curve, "seconds": time.perf_counter() - started}
        seconds = results[name]["seconds"]
        print(
            f"  {family} seed {seed} {name}: abs_rel {metrics['abs_rel']:.4f} "
            f"normal median {metrics['normal_median']:.1f}° ({seconds:.0f} s)",
            flush=True,
        )
    constant = evaluate_predictor(constant_predictor(), test_set)
    results["constant (train-set mean)"] = {"test": constant, "curve": [], "seconds": 0.0}
    return results


def plot_curves(summary: dict[str, Any], path: Path) -> None:
    """Validation Abs Rel against steps, one panel per family, one line per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families = list(summary)
    fig, axes = plt.subplots(1, len(families), figsize=(6 * len(families), 4), squeeze=False)
    for ax, family in zip(axes[0], families, strict=True):
        for name, curve in summary[family]["curves"].items():
            if curve:
                ax.plot(
                    *zip(*curve, strict=True), label=name, lw=1.5 if name in (BASELINE_ROW, FULL_ROW) else 1.0
                )
        ax.set_title(f"{family} (validation, mean over seeds)")
        ax.set_xlabel("training step")
        ax.set_ylabel("Abs Rel")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def alpha_sweep() -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    """The sweep's extra variants, and the variant name of each alpha (0 and the default reuse rows)."""
    variants: dict[str, dict[str, Any]] = {}
    names: dict[str, str] = {}
    for alpha in SWEEP_ALPHAS:
        if alpha == 0.0:
            names[str(alpha)] = "Ours (no img grad for d-n)"
        elif math.isclose(alpha, DEFAULT_ALPHA):
            names[str(alpha)] = FULL_ROW
        else:
            name = f"Ours (d-n alpha = {alpha:g})"
            variants[name] = {"layer_alpha": alpha}
            names[str(alpha)] = name
    return variants, names


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=None, help="default: runs/reproduce")
    parser.add_argument("--families", nargs="+", default=["street", "room"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 100, 200])
    parser.add_argument("--height", type=int, default=64)
    parser.add_argument("--width", type=int, default=208)
    parser.add_argument("--net-width", type=float, default=0.25)
    parser.add_argument("--stage1-steps", type=int, default=500)
    parser.add_argument("--stage2-steps", type=int, default=200)
    parser.add_argument("--val-every", type=int, default=50)
    parser.add_argument("--test-scenes", type=int, default=16)
    parser.add_argument("--sweep-families", nargs="*", default=["street"], help="families of the alpha sweep")
    parser.add_argument("--quick", action="store_true", help="a two-minute smoke version")
    parser.add_argument(
        "--tables-from",
        type=Path,
        nargs="+",
        help="only rewrite tables and plot from results.json files (several: merged into --out)",
    )
    args = parser.parse_args(argv)
    if args.tables_from is not None:
        if args.out is None and len(args.tables_from) > 1:
            parser.error("--tables-from with several files needs --out")
        tables_from(args.tables_from, args.out)
        return
    args.out = args.out or Path("runs/reproduce")
    if args.quick:
        args.families, args.seeds, args.height, args.width, args.net_width = ["street"], [0], 32, 104, 0.125
        args.stage1_steps, args.stage2_steps, args.val_every, args.test_scenes = 20, 10, 10, 2
        args.sweep_families = ["street"]
    base = dataclasses.replace(
        QUICK,
        height=args.height,
        width=args.width,
        net_width=args.net_width,
        stage1_steps=args.stage1_steps,
        stage2_steps=args.stage2_steps,
        # A constant learning rate, as in every earlier version of these tables: the
        # variants differ in their stage-2 objective only, trained at the same rate.
        lr_decay_fraction=0.0,
        val_every=args.val_every,
        val_sequences=8,
        preview_every=0,
        checkpoint_every=0,
        log_every=100,
    )
    sweep_variants, sweep = alpha_sweep()
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    all_results: dict[str, dict[int, dict[str, Any]]] = {}
    for family in args.families:
        all_results[family] = {}
        for seed in args.seeds:
            variants = {**ABLATIONS, **(sweep_variants if family in args.sweep_families else {})}
            all_results[family][seed] = run_family_seed(
                base, family, seed, variants, args.out, args.test_scenes
            )
    minutes = (time.perf_counter() - started) / 60
    header = (
        f"Command: `python benchmarks/reproduce.py {' '.join(sys.argv[1:] if argv is None else argv)}`; "
        f"{args.height}x{args.width}, net width {args.net_width}, {args.stage1_steps} + {args.stage2_steps} "
        f"steps, batch {base.batch_size}, seeds {args.seeds}, quick recipe objective {base.objective}, "
        f"normalized depth {base.normalize_depth}, learning rate {base.learning_rate} (constant), "
        f"per-family data {FAMILY_DATA}; "
        f"{torch.get_num_threads()} threads; {minutes:.1f} min in all.\n"
    )
    extra = {"args": vars(args) | {"out": str(args.out)}, "minutes": minutes}
    write_outputs(all_results, sweep, args.out, header, extra)


def write_outputs(
    all_results: dict[str, dict[int, dict[str, Any]]],
    sweep: dict[str, str],
    out: Path,
    header: str,
    extra: dict[str, Any],
) -> None:
    """``results.md``, ``results.rst`` (for the docs), ``results.json`` and the plot."""
    tables, summary = summarize_ablations(all_results, sweep)
    rst, _ = summarize_ablations(all_results, sweep, fmt="rst")
    (out / "results.md").write_text(header + "\n" + tables)
    (out / "results.rst").write_text(rst)
    record = {**extra, "header": header, "sweep": sweep, "results": summary}
    (out / "results.json").write_text(json.dumps(record, indent=2, default=str))
    plot_curves(summary, out / "abs_rel_vs_steps.png")
    print(header)
    print(tables)


def tables_from(paths: list[Path], out: Path | None = None) -> None:
    """Write the tables and the plot again from ``results.json`` files.

    One file: next to it (unless ``out``). Several (e.g. one run per family): their
    families merged, into ``out``; a family in two files is an error, not a choice.
    """
    merged: dict[str, Any] = {}
    headers: list[str] = []
    extras: list[dict[str, Any]] = []
    sweep: dict[str, str] | None = None
    for path in paths:
        record = json.loads(path.read_text())
        extras.append({k: v for k, v in record.items() if k not in ("header", "sweep", "results")})
        markdown = path.parent / "results.md"
        headers.append(
            record.get("header")
            or (markdown.read_text().splitlines()[0] + "\n" if markdown.is_file() else "")
        )
        twice = sorted(set(merged) & set(record["results"]))
        if twice:
            raise SystemExit(f"{path}: families {twice} are also in an earlier --tables-from file")
        merged.update(record["results"])
        sweep = sweep or record.get("sweep")
    target = out if out is not None else paths[0].parent
    target.mkdir(parents=True, exist_ok=True)
    extra = extras[0] if len(extras) == 1 else {"merged_from": [str(p) for p in paths], "runs": extras}
    write_outputs(results_from_summary(merged), sweep or alpha_sweep()[1], target, "\n".join(headers), extra)


if __name__ == "__main__":
    main()
