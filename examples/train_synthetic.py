"""Train on the built-in synthetic scenes and compare with a constant-depth baseline.

A thin script over the library (the same as ``depthnormal train`` followed by
``depthnormal evaluate``):

    pip install -e ".[sfm]"
    python examples/train_synthetic.py --out runs/example --stage1-steps 300 --stage2-steps 100
"""

from __future__ import annotations

import argparse
import dataclasses
import typing

from depthnormal.sfm import (
    QUICK,
    constant_predictor,
    evaluate_dataset,
    evaluate_predictor,
    metrics_table,
    train,
)
from depthnormal.sfm.config import Family
from depthnormal.synthetic import SyntheticEvaluation


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", default="runs/example")
    parser.add_argument("--stage1-steps", type=int, default=QUICK.stage1_steps)
    parser.add_argument("--stage2-steps", type=int, default=QUICK.stage2_steps)
    parser.add_argument("--family", default=QUICK.family, choices=typing.get_args(Family))
    parser.add_argument("--overwrite", action="store_true", help="replace a previous run in --out")
    args = parser.parse_args()

    config = dataclasses.replace(
        QUICK,
        out_dir=args.out,
        stage1_steps=args.stage1_steps,
        stage2_steps=args.stage2_steps,
        family=args.family,
    )
    result = train(config, overwrite=args.overwrite)
    held_out = SyntheticEvaluation(
        16, 1, config.height, config.width, families=config.families, base_seed=config.seed
    )
    result.disp_net.eval()
    rows = {"model": evaluate_dataset(result.disp_net, held_out)}
    rows["constant"] = evaluate_predictor(constant_predictor(), held_out)
    print(metrics_table(rows))


if __name__ == "__main__":
    main()
