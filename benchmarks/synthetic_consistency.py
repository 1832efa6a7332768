"""How consistent the synthetic ground truth is: normals from depth, and warping with it.

Usage::

    python -m benchmarks.synthetic_consistency                  # 128x416, seeds 0-4
    python -m benchmarks.synthetic_consistency --height 64 --width 208 --seeds 8

For each family and dtype, renders 3-frame sequences and prints a Markdown table of

* the angle (degrees) between ``depth_to_normal(GT depth)`` and the GT normals on planar
  interiors (pixels whose 3x3 neighborhood lies on one planar surface): max and mean;
* the photometric error ``mean_c |inverse_warp(source) - target|`` of warping frames 0
  and 2 into frame 1 with the GT depth and pose, where ``valid`` and unoccluded (the
  warped source depth within 1% of the point's z in the source camera): mean and 99th
  percentile, and the same on pixels whose four bilinear taps all lie on the target
  pixel's own surface (no edge straddled): the texture-interpolation error alone.

Measurements only; the tests bound these numbers at 64x208.
"""

from __future__ import annotations

import argparse

import torch

from benchmarks.harness import machine, markdown_table
from depthnormal import back_project, depth_to_normal, inverse_warp
from depthnormal.synthetic import FAMILIES, planar_interior, render_sequence


def measure(family: str, seeds: int, height: int, width: int, dtype: torch.dtype) -> list[str]:
    angles, errors, same_errors = [], [], []
    for seed in range(seeds):
        seq = render_sequence(family, seed, 3, height, width, dtype=dtype)
        interior = planar_interior(seq.labels, seq.planar)[:, 0]
        n = depth_to_normal(seq.depth, seq.intrinsics)
        cross = torch.linalg.cross(n, seq.normals, dim=1).norm(dim=1)
        angles.append(torch.rad2deg(torch.atan2(cross, (n * seq.normals).sum(1)))[interior].double())
        depth, K = seq.depth[1:2], seq.intrinsics
        for s in (0, 2):
            pose = seq.relative_pose(1, s)[None]
            warped, valid = inverse_warp(seq.images[s : s + 1], depth, pose, K)
            source_depth, _ = inverse_warp(seq.depth[s : s + 1], depth, pose, K)
            points = back_project(depth, K)
            z = (torch.einsum("ij,bjhw->bihw", pose[0, :3, :3], points) + pose[0, :3, 3, None, None])[:, 2:3]
            visible = valid & ((source_depth - z).abs() < 0.01 * z)
            labels, _ = inverse_warp(
                seq.labels[s : s + 1].double(), depth.double(), pose.double(), K.double()
            )
            same = visible & ((labels - seq.labels[1:2].double()).abs() < 1e-6)
            error = (warped - seq.images[1:2]).abs().mean(1, keepdim=True).double()
            errors.append(error[visible])
            same_errors.append(error[same])
    a, e, es = torch.cat(angles), torch.cat(errors), torch.cat(same_errors)
    return [
        family,
        str(dtype).removeprefix("torch."),
        f"{a.max():.2e}",
        f"{a.mean():.1e}",
        f"{e.mean():.4f}",
        f"{e.quantile(0.99):.4f}",
        f"{es.mean():.4f}",
        f"{es.quantile(0.99):.4f}",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--height", type=int, default=128)
    parser.add_argument("--width", type=int, default=416)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    rows = [
        measure(family, args.seeds, args.height, args.width, dtype)
        for family in FAMILIES
        for dtype in (torch.float64, torch.float32)
    ]
    print(f"machine: {machine()}")
    print(f"{args.height}x{args.width}, seeds 0-{args.seeds - 1}, frames 0 and 2 warped into frame 1")
    print()
    header = [
        "family",
        "dtype",
        "normal max deg",
        "normal mean deg",
        "warp mean",
        "warp p99",
        "same-surface mean",
        "same-surface p99",
    ]
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
