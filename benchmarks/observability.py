"""How much the photometric loss can see depth, per scene family and frame stride.

Prints :func:`depthnormal.sfm.photometric_contrast` (the photometric term of the
true, a constant and a doubled depth with the true poses, and the contrast
``1 - L(truth) / L(constant)``) for the street and room scenes at several frame
strides, next to the mean translation per frame over the median depth.

Usage::

    python -m benchmarks.observability            # street and room, strides 1, 2, 5, 10
    python -m benchmarks.observability --height 128 --width 416
"""

from __future__ import annotations

import argparse

import torch

from benchmarks.harness import machine, markdown_table
from depthnormal.sfm import photometric_contrast
from depthnormal.synthetic import SyntheticSnippets

STRIDES = (1, 2, 5, 10)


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
