r"""Is a trained network's depth wrong in shape, or right in shape with the wrong relief?

A median-scaled prediction can lose to a constant depth in two ways: its shape is
wrong (near and far disagree with the truth), or its shape is right and its relief is
too strong or too weak (a wall predicted as a deep corridor). The second could be
corrected after training; the first cannot. For each frame, on log depth (where
median scaling is a shift and relief is a gain), over the evaluated pixels:

* ``log corr``: Pearson's correlation of predicted and true log depth;
* ``relief``: the ratio of their standard deviations (1: the truth's relief, 0: flat,
  above 1: exaggerated);
* ``Abs Rel, best gain``: the Abs Rel of :math:`p^g` (median-scaled) at the gain
  :math:`g \in [0, 2]` that is best for that frame, an oracle that knows the truth.
  :math:`g = 0` is the constant, so it never scores worse than the constant; if it
  scores no better, no correction of the relief would save the prediction.

Usage, on a run of ``depthnormal train --data frames`` and a frames folder with its
ground truth (``depth/*.npy`` in metres, as :mod:`depthnormal.synthetic.export`
writes)::

    python -m benchmarks.depth_relief runs/my_video/checkpoint.pt my_video/frames my_video/depth

Prints a Markdown table of the means over the frames, beside the constant depth.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
from torch import Tensor

from benchmarks.harness import markdown_table
from depthnormal.metrics import depth_metrics
from depthnormal.metrics.depth import evaluated_pixels
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.predict import predict_depth
from depthnormal.sfm.restore import read_run_checkpoint

GAINS = torch.linspace(0.0, 2.0, 41)


def relief_statistics(prediction: Tensor, truth: Tensor, max_depth: float) -> dict[str, float]:
    """The table's quantities for one frame: prediction and truth ``(1, 1, H, W)``."""
    evaluated = evaluated_pixels(prediction, truth, None, 1e-3, max_depth, None)
    log_p, log_t = prediction[evaluated].log(), truth[evaluated].log()
    log_p, log_t = log_p - log_p.mean(), log_t - log_t.mean()
    spread = float(log_t.std())
    relief = float(log_p.std()) / spread if spread > 0 else float("nan")
    norms = float(log_p.norm() * log_t.norm())
    correlation = float((log_p * log_t).sum()) / norms if norms > 0 else 0.0

    def abs_rel(depth: Tensor) -> float:
        scores = depth_metrics(depth, truth, median_scaling=True, max_depth=max_depth)
        return float(scores["abs_rel"])

    best = min(abs_rel(prediction.log().mul(float(g)).exp()) for g in GAINS)
    return {"abs_rel": abs_rel(prediction), "log_corr": correlation, "relief": relief, "best_gain": best}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint", type=Path, help="a run's checkpoint.pt")
    parser.add_argument("frames", type=Path, help="the frames folder")
    parser.add_argument("depth", type=Path, help="its ground-truth depth folder (.npy in metres)")
    parser.add_argument("--max-depth", type=float, default=80.0, help="the cap (default: 80)")
    args = parser.parse_args(argv)

    restored = read_run_checkpoint(args.checkpoint, resume=False)
    config = restored.config
    disp_net = restored.depth_network()
    data = FrameFolderEvaluation(args.frames, args.depth)
    sums = dict.fromkeys(("abs_rel", "log_corr", "relief", "best_gain"), 0.0)
    constant = 0.0
    size = (config.height, config.width)
    for i in range(len(data)):
        item = data[i]
        truth = item["depth"][None]
        prediction = predict_depth(disp_net, item["image"], size)[None]
        for name, value in relief_statistics(prediction, truth, args.max_depth).items():
            sums[name] += value
        flat = torch.ones_like(truth)
        constant += float(
            depth_metrics(flat, truth, median_scaling=True, max_depth=args.max_depth)["abs_rel"]
        )
    n = len(data)
    means = {name: value / n for name, value in sums.items()}
    print(f"{args.checkpoint} on {args.frames} ({n} frames, median scaling, cap {args.max_depth:g} m)\n")
    header = ["predictor", "Abs Rel", "log corr", "relief", "Abs Rel, best gain"]
    rows = [
        ["constant depth", f"{constant / n:.4f}", "", "0.00", f"{constant / n:.4f}"],
        [
            "network",
            f"{means['abs_rel']:.4f}",
            f"{means['log_corr']:+.2f}",
            f"{means['relief']:.2f}",
            f"{means['best_gain']:.4f}",
        ],
    ]
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
