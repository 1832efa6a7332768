"""How much the photometric loss can see depth: an oracle check of the training data.

Self-supervised depth learns only what the view synthesis of Eq. 7 can tell
apart. With the *true* relative poses, this script evaluates the photometric
term of the quick recipe (SSIM 0.85 + L1, one scale, no mask) for

* the ground-truth depth,
* a constant depth (each image's true median): no structure at all,
* the ground-truth depth doubled: the right structure at the wrong scale,

and reports the *contrast* ``1 - L(truth) / L(constant)``: the fraction of the
constant depth's loss that the true depth removes. Near zero, the loss barely
prefers the truth, and a network has almost nothing to learn from. It depends
on the parallax, so on the camera's motion between the snippet frames relative
to the depth, and on the texture.

Usage::

    python -m benchmarks.observability            # street and room, strides 1, 2, 5, 10
    python -m benchmarks.observability --height 128 --width 416
"""

from __future__ import annotations

import argparse

import torch

from benchmarks.harness import machine, markdown_table
from depthnormal.losses import DepthNormalLoss, ObjectiveConfig
from depthnormal.synthetic.datasets import SyntheticSnippets

STRIDES = (1, 2, 5, 10)


def photometric_contrast(data: SyntheticSnippets, items: int = 16) -> dict[str, float]:
    """Photometric loss of the true, a constant and a doubled depth, and the contrast.

    Args:
        data: snippets with ground-truth depth and poses.
        items: snippets evaluated, evenly spaced over ``data``.

    Returns:
        ``{"truth", "constant", "doubled", "contrast"}``.
    """
    index = torch.linspace(0, len(data) - 1, min(items, len(data))).round().long().tolist()
    batch = {
        k: torch.stack([data[i][k] for i in index])
        for k in ("target", "sources", "intrinsics", "poses", "depth")
    }
    objective = DepthNormalLoss(
        ObjectiveConfig(
            depth_normal=False, smoothness_weight=0.0, ssim_weight=0.85, explainability_weight=0.0
        )
    )

    def photometric(depth: torch.Tensor) -> float:
        _, terms = objective(batch["target"], batch["sources"], [depth], batch["poses"], batch["intrinsics"])
        return terms["photometric"].item()

    truth = batch["depth"]
    median = truth.flatten(1).median(dim=1).values.view(-1, 1, 1, 1)
    result = {
        "truth": photometric(truth),
        "constant": photometric(median.expand_as(truth)),
        "doubled": photometric(2.0 * truth),
    }
    result["contrast"] = 1.0 - result["truth"] / result["constant"]
    return result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--height", type=int, default=64)
    parser.add_argument("--width", type=int, default=208)
    parser.add_argument("--sequences", type=int, default=8)
    parser.add_argument("--strides", type=int, nargs="+", default=list(STRIDES))
    args = parser.parse_args(argv)
    rows = []
    for family in ("street", "room"):
        for stride in args.strides:
            data = SyntheticSnippets(
                args.sequences,
                2 * stride + 8,
                3,
                args.height,
                args.width,
                families=(family,),
                frame_stride=stride,
            )
            items = [data[i] for i in range(len(data))]
            translation = torch.stack([it["poses"][:, :3, 3].norm(dim=-1).mean() for it in items])
            depth = torch.stack([it["depth"].median() for it in items])
            baseline = (translation / depth).mean().item()
            r = photometric_contrast(data)
            rows.append(
                [
                    family,
                    str(stride),
                    f"{baseline:.4f}",
                    f"{r['truth']:.4f}",
                    f"{r['constant']:.4f}",
                    f"{r['doubled']:.4f}",
                    f"**{100 * r['contrast']:.0f} %**",
                ]
            )
    print(f"{machine()}; {args.height}x{args.width}, {args.sequences} sequences per row, true poses\n")
    header = [
        "family",
        "frame stride",
        "translation / median depth",
        "L(truth)",
        "L(constant)",
        "L(2 x truth)",
        "contrast",
    ]
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
