r"""Do the paper's loss weights train with a disparity head that cannot saturate?

With SfMLearner's head, disparity :math:`10\,\sigma(x) + 0.01`, the paper's smoothness
weight :math:`\lambda_s = 0.5` drives the sigmoid into saturation and the depth is
constant (docs: *Training on synthetic scenes*). This script trains the quick recipe
with the changes of each case, on the synthetic street, and tests each run on 16
held-out street scenes (the reproduction's test scenes), beside a constant depth:

* ``Abs Rel``, ``δ<1.25``, the median normal error (from the predicted depth) and the
  depth order (Spearman's ρ), under median scaling;
* ``saturated``: the share of test pixels where the head is at its limit (sigmoid:
  :math:`\sigma(x) > 0.99`; exp: :math:`|x|` at its bound), at the finest scale;
* ``spread``: the per-image standard deviation of the predicted depth over its mean,
  median over the scenes (0 for a constant depth).

Cases (:data:`CASES`): stage 1 alone (500 steps, constant learning rate) with
:math:`\lambda_s = 0.5` and with the quick recipe's 0.01, each with both heads; the
paper's objective (L1, :math:`\lambda_s = 0.5`, :math:`\lambda_n = 1`) and learning rate
:math:`2 \times 10^{-4}` over the quick recipe's 1500 + 300 steps, with both heads and
variations of the exp head; and the quick recipe itself with both heads.

Usage::

    python -m benchmarks.disparity_head --out runs/disparity_head              # every case, seed 0
    python -m benchmarks.disparity_head --cases "quick, sigmoid;quick, exp" --seeds 0 1 2
    python -m benchmarks.disparity_head --steps 4 --test-scenes 2              # smoke test

``--rst FILE`` also writes the table as a reStructuredText list-table (the docs' includes).

With three seeds or more, each exp case is also paired with its sigmoid twin: the
mean per-seed difference with a 95 % bootstrap interval
(:func:`~depthnormal.sfm.paired.paired_difference`) for Abs Rel, δ < 1.25 and the
median normal error.

Each finished (case, seed) is kept in ``<out>/results.jsonl`` and reused by a later
run (``--fresh`` retrains), so cases can be trained by separate one-thread processes
before a last run prints the table of all of them.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from benchmarks.harness import machine, markdown_table, rst_table
from benchmarks.reproduce import TEST_BASE_SEED
from depthnormal.losses import ObjectiveConfig
from depthnormal.sfm import (
    QUICK,
    TrainConfig,
    constant_predictor,
    evaluate_dataset,
    evaluate_predictor,
    train,
)
from depthnormal.sfm.models import _DISP_SCALE, _EXP_DISP_AT_ZERO, _EXP_LOG_BOUND, _MIN_DISP, DispNet
from depthnormal.sfm.paired import paired_difference
from depthnormal.synthetic import SyntheticEvaluation

_STAGE1 = {"stage1_steps": 500, "stage2_steps": 0, "lr_decay_fraction": 0.0}
_PAPER = {"objective": dataclasses.asdict(ObjectiveConfig()), "learning_rate": 2e-4}

#: The cases: TrainConfig fields changed from the quick recipe (``objective``: ObjectiveConfig
#: fields changed from the quick recipe's objective).
CASES: dict[str, dict[str, Any]] = {
    "stage 1, λs = 0.5, sigmoid": {**_STAGE1, "objective": {"smoothness_weight": 0.5}},
    "stage 1, λs = 0.5, exp": {**_STAGE1, "objective": {"smoothness_weight": 0.5}, "disparity_head": "exp"},
    "stage 1, λs = 0.5, exp, normalized smoothness": {
        **_STAGE1,
        "objective": {"smoothness_weight": 0.5, "normalize_smoothness": True},
        "disparity_head": "exp",
    },
    "stage 1, quick, sigmoid": dict(_STAGE1),
    "stage 1, quick, exp": {**_STAGE1, "disparity_head": "exp"},
    "paper weights and lr, sigmoid": dict(_PAPER),
    "paper weights and lr, exp": {**_PAPER, "disparity_head": "exp"},
    "paper weights and lr, exp, normalized smoothness": {
        **_PAPER,
        "objective": {**_PAPER["objective"], "normalize_smoothness": True},
        "disparity_head": "exp",
    },
    "paper weights and lr, exp, depth as predicted": {
        **_PAPER,
        "disparity_head": "exp",
        "normalize_depth": False,
    },
    "paper weights and lr, exp, λn = 0.02": {
        **_PAPER,
        "objective": {**_PAPER["objective"], "normal_weight": 0.02},
        "disparity_head": "exp",
    },
    "paper weights and lr, exp, λg = 0.01": {
        **_PAPER,
        "objective": {**_PAPER["objective"], "gradient_weight": 0.01},
        "disparity_head": "exp",
    },
    "paper weights, lr 1e-3, exp": {"objective": _PAPER["objective"], "disparity_head": "exp"},
    "paper weights + SSIM, lr 1e-3, exp": {
        "objective": {**_PAPER["objective"], "ssim_weight": 0.85},
        "disparity_head": "exp",
    },
    "quick, sigmoid": {},
    "quick, exp": {"disparity_head": "exp"},
}


def case_config(name: str, seed: int, out: Path, steps: int | None = None) -> TrainConfig:
    """The quick recipe with case ``name``'s changes (``steps``: every stage length scaled to it)."""
    changes = dict(CASES[name])
    objective = dataclasses.replace(QUICK.objective, **changes.pop("objective", {}))
    config = dataclasses.replace(
        QUICK,
        objective=objective,
        seed=seed,
        out_dir=str(out / "runs" / f"{_slug(name)}_seed{seed}"),
        **changes,
    )
    if steps is not None:  # a smoke test: the same stages, shorter
        total = config.stage1_steps + config.stage2_steps
        stage2 = round(steps * config.stage2_steps / total)
        config = dataclasses.replace(
            config, stage1_steps=steps - stage2, stage2_steps=stage2, val_every=0, preview_every=0
        )
    return config


def _slug(name: str) -> str:
    return "".join(c if c.isascii() and c.isalnum() else "_" for c in name.replace("λ", "l")).strip("_")


def saturated_share(disparity: Tensor, head: str) -> float:
    """The share of pixels where ``head``'s output is at its limit (sigmoid > 0.99, or the exp bound)."""
    if head == "sigmoid":
        return float((disparity > _DISP_SCALE * 0.99 + _MIN_DISP).double().mean())
    log_disparity = torch.log(disparity.double() / _EXP_DISP_AT_ZERO)
    return float((log_disparity.abs() >= _EXP_LOG_BOUND - 1e-6).double().mean())


def relative_spread(depth: Tensor) -> float:
    """The (sample) standard deviation of a depth map over its mean (0 for a constant map)."""
    return float(depth.std() / depth.mean())


def _median(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[len(ordered) // 2]


def head_statistics(disp_net: DispNet, scenes: SyntheticEvaluation) -> dict[str, float]:
    """Mean saturated share and median relative spread of the finest-scale predictions on ``scenes``."""
    saturated, spread = [], []
    disp_net.eval()
    with torch.no_grad():
        for i in range(len(scenes)):
            disparity = disp_net(scenes[i]["image"][None])[0]
            saturated.append(saturated_share(disparity, disp_net.head))
            spread.append(relative_spread(1.0 / disparity))
    return {"saturated": sum(saturated) / len(saturated), "spread": _median(spread)}


def run_case(config: TrainConfig, scenes: SyntheticEvaluation) -> dict[str, Any]:
    """Train ``config`` and test it on ``scenes``: metrics, head statistics, validation curve."""
    started = time.perf_counter()
    result = train(config, progress=False, overwrite=True)
    record: dict[str, Any] = dict(evaluate_dataset(result.disp_net, scenes))
    record.update(head_statistics(result.disp_net, scenes))
    record["seconds"] = time.perf_counter() - started
    record["validation"] = result.validation
    return record


def _key(name: str, seed: int, steps: int | None, test_scenes: int) -> str:
    return json.dumps([name, seed, steps, test_scenes])


def _kept(path: Path) -> dict[str, dict[str, Any]]:
    if not path.is_file():
        return {}
    lines = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {line["key"]: line["record"] for line in lines}


def _row(name: str, seed: int | str, record: dict[str, float]) -> list[str]:
    return [
        name,
        str(seed),
        f"{record['abs_rel']:.3f}",
        f"{record['a1']:.3f}",
        f"{record['normal_median']:.1f}",
        f"{record['depth_order']:+.2f}",
        f"{100 * record['saturated']:.1f} %" if "saturated" in record else "",
        f"{record['spread']:.3f}" if "spread" in record else "",
    ]


#: The metrics of the paired table: key, name.
PAIRED_METRICS = {"abs_rel": "Abs Rel", "a1": "δ<1.25", "normal_median": "normal median°"}


def paired_rows(
    names: list[str], seeds: list[int], kept: dict[str, dict[str, Any]], key: Any
) -> list[list[str]]:
    """Each exp case against its sigmoid twin over ``seeds``: mean difference, 95 % paired bootstrap interval.

    ``key(name, seed)`` finds a record in ``kept``. A case is paired when its name with
    "exp" for "sigmoid" is among ``names`` too, and there are at least three seeds (with two,
    a bootstrap interval is only the two differences' range).
    """
    rows = []
    for name in names:
        twin = name.replace(", exp", ", sigmoid")
        if twin == name or twin not in names or len(seeds) < 3:
            continue
        for metric, label in PAIRED_METRICS.items():
            exp = [kept[key(name, s)][metric] for s in seeds]
            sigmoid = [kept[key(twin, s)][metric] for s in seeds]
            d = paired_difference(exp, sigmoid)
            star = " *" if d.excludes_zero() else ""
            per_seed = " / ".join(f"{a - b:+.3f}" for a, b in zip(exp, sigmoid, strict=True))
            rows.append([name, label, f"{d.mean:+.4f}", f"[{d.low:+.4f}, {d.high:+.4f}]{star}", per_seed])
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("runs/disparity_head"))
    parser.add_argument(
        "--cases",
        type=lambda s: [c.strip() for c in s.split(";")],
        default=None,
        help="semicolon-separated subset",
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--test-scenes", type=int, default=16)
    parser.add_argument("--steps", type=int, default=None, help="every case shortened to this many steps")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    parser.add_argument("--fresh", action="store_true", help="retrain kept cases")
    parser.add_argument("--rst", type=Path, default=None, help="also write the table here (a docs include)")
    args = parser.parse_args(argv)
    names = list(CASES) if args.cases is None else args.cases
    unknown = [name for name in names if name not in CASES]
    if unknown:
        parser.error(f"unknown cases {unknown}; known: {list(CASES)}")
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    kept_path = args.out / "results.jsonl"
    kept = {} if args.fresh else _kept(kept_path)
    scenes = SyntheticEvaluation(
        args.test_scenes, 1, QUICK.height, QUICK.width, families=("street",), base_seed=TEST_BASE_SEED
    )
    rows = [_row("constant depth", "", evaluate_predictor(constant_predictor(), scenes))]
    for name in names:
        for seed in args.seeds:
            key = _key(name, seed, args.steps, args.test_scenes)
            if key not in kept:
                kept[key] = run_case(case_config(name, seed, args.out, args.steps), scenes)
                with kept_path.open("a") as f:
                    f.write(json.dumps({"key": key, "record": kept[key]}, default=float) + "\n")
                print(f"  {name}, seed {seed}: abs_rel {kept[key]['abs_rel']:.3f}", flush=True)
            rows.append(_row(name, seed, kept[key]))
    header = ["case", "seed", "Abs Rel", "δ<1.25", "normal median°", "depth order ρ", "saturated", "spread"]
    print(markdown_table(header, rows))
    command = shlex.join(sys.argv[1:] if argv is None else argv)
    scored = f"{args.test_scenes} held-out street scenes"
    print(f"\n{scored}; `python -m benchmarks.disparity_head {command}`; {machine()}")
    paired_header = ["case", "metric", "exp - sigmoid", "95 % interval", "per seed"]
    paired = paired_rows(names, args.seeds, kept, lambda n, s: _key(n, s, args.steps, args.test_scenes))
    if paired:
        print("\nPaired by seed, each exp case against its sigmoid twin (* the interval excludes 0):\n")
        print(markdown_table(paired_header, paired))
    if args.rst is not None:
        text = rst_table(header, rows, f"{scored}, {machine()}")
        if paired:
            text += "\n" + rst_table(paired_header, paired, "paired by seed (* the interval excludes 0)")
        args.rst.write_text(text)


if __name__ == "__main__":
    main()
