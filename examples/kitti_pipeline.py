"""KITTI from raw drives to the Eigen-split metrics table, as a thin script.

Needs the KITTI raw data (not downloadable here) and the Eigen test file list
(``test_files_eigen.txt`` of SfMLearner):

    python examples/kitti_pipeline.py --raw /data/kitti_raw --eigen-list test_files_eigen.txt \\
        --out runs/kitti

The metrics use the Garg crop (rows 153-371 of 375), as SfMLearner's evaluation and
monodepth2's "eigen" split do, which is what published Eigen-split tables mean;
``--crop eigen-0.3324`` takes Eigen et al.'s own crop (rows 124-342) instead.

The same steps with the command line: ``depthnormal prepare-kitti``,
``depthnormal train --data kitti``, ``depthnormal evaluate --data kitti-eigen``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from depthnormal.sfm import PAPER, evaluate_dataset, metrics_table, train, write_results
from depthnormal.sfm.data import KittiEigenTest, prepare_kitti
from depthnormal.sfm.evaluate import KITTI_CROP_HELP, KITTI_CROPS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--raw", type=Path, required=True, metavar="DIR", help="KITTI raw root")
    parser.add_argument(
        "--eigen-list", type=Path, required=True, metavar="FILE", help="test_files_eigen.txt of SfMLearner"
    )
    parser.add_argument("--out", type=Path, default=Path("runs/kitti"), metavar="DIR", help="output folder")
    parser.add_argument("--stage1-steps", type=int, default=PAPER.stage1_steps, metavar="N")
    parser.add_argument("--stage2-steps", type=int, default=PAPER.stage2_steps, metavar="N")
    parser.add_argument("--net-width", type=float, default=PAPER.net_width, metavar="X")
    parser.add_argument(
        "--crop",
        choices=tuple(KITTI_CROPS),
        default="garg",
        help="evaluation crop (default: garg). " + "; ".join(f"{k}: {v}" for k, v in KITTI_CROP_HELP.items()),
    )
    parser.add_argument("--overwrite", action="store_true", help="replace a previous run in OUT/train")
    return parser


def main() -> None:
    args = build_parser().parse_args()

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
    result = train(config, overwrite=args.overwrite)
    result.disp_net.eval()
    test_set = KittiEigenTest(args.raw, args.eigen_list)
    crop = KITTI_CROPS[args.crop]
    rows = {
        "ours": evaluate_dataset(
            result.disp_net, test_set, crop=crop, max_depth=80.0, input_size=(PAPER.height, PAPER.width)
        )
    }
    write_results(args.out / "eigen", rows, {"split": "eigen", "crop": args.crop, "cap": 80})
    print(metrics_table(rows))


if __name__ == "__main__":
    main()
