"""KITTI from raw drives to the Eigen-split metrics table, as a thin script.

Needs the KITTI raw data (not downloadable here) and the Eigen test file list
(``test_files_eigen.txt`` of SfMLearner):

    python examples/kitti_pipeline.py --raw /data/kitti_raw --eigen-list test_files_eigen.txt \\
        --out runs/kitti

The same steps with the command line: ``depthnormal prepare-kitti``,
``depthnormal train --data kitti``, ``depthnormal evaluate --data kitti-eigen``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from depthnormal.sfm import PAPER, evaluate_dataset, metrics_table, train, write_results
from depthnormal.sfm.data import KittiEigenTest, prepare_kitti


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--raw", type=Path, required=True, help="KITTI raw root")
    parser.add_argument("--eigen-list", type=Path, required=True)
    parser.add_argument("--out", type=Path, default=Path("runs/kitti"))
    parser.add_argument("--stage1-steps", type=int, default=PAPER.stage1_steps)
    parser.add_argument("--stage2-steps", type=int, default=PAPER.stage2_steps)
    parser.add_argument("--net-width", type=float, default=PAPER.net_width)
    args = parser.parse_args()

    prepared = args.out / "prepared"
    if not (prepared / "train.txt").is_file():
        print(prepare_kitti(args.raw, prepared, height=PAPER.height, width=PAPER.width))
    config = dataclasses.replace(
        PAPER,
        data="kitti",
        data_dir=str(prepared),
        net_width=args.net_width,
        stage1_steps=args.stage1_steps,
        stage2_steps=args.stage2_steps,
        out_dir=str(args.out / "train"),
    )
    result = train(config)
    result.disp_net.eval()
    test_set = KittiEigenTest(args.raw, args.eigen_list)
    rows = {
        "ours": evaluate_dataset(
            result.disp_net, test_set, crop="eigen", max_depth=80.0, input_size=(PAPER.height, PAPER.width)
        )
    }
    write_results(args.out / "eigen", rows, {"split": "eigen", "crop": "eigen", "cap": 80})
    print(metrics_table(rows))


if __name__ == "__main__":
    main()
