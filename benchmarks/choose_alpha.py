"""Measure the edge-weight sharpness ``alpha`` that the library uses by default.

The paper sets ``alpha = 0.1`` without saying in which range image intensities
are; for images in ``[0, 1]`` that value is indistinguishable from no
edge-awareness (``exp(-0.1)`` = 0.90 across a black-to-white edge) and for
``[0, 255]`` it equals ``alpha = 25.5`` here. This script measures the trade-off
on scenes with exact ground truth:

* depth steps that coincide with color edges (where edge weights help),
* textured surfaces whose color edges are *not* depth edges (where weights
  discard neighbors that were right to use),
* multiplicative depth noise, as in a network's prediction (where discarding
  neighbors costs averaging).

Usage::

    python -m benchmarks.choose_alpha

Prints, for each ``alpha``, the mean angular error (degrees) of
``depth_to_normal`` against the true normals, split into pixels within two
pixels of a depth edge and the rest, and the mean relative depth error of the
training path ``normal_to_depth(D, depth_to_normal(D))``.
"""

from __future__ import annotations

import argparse

import torch
import torch.nn.functional as F

from benchmarks.harness import machine, markdown_table
from depthnormal import depth_to_normal, normal_to_depth

ALPHAS = (0.0, 0.1, 1.0, 3.0, 10.0, 25.5, 50.0, 100.0)


def _rays(K: torch.Tensor, h: int, w: int) -> torch.Tensor:
    v, u = torch.meshgrid(torch.arange(h, dtype=K.dtype), torch.arange(w, dtype=K.dtype), indexing="ij")
    return torch.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], torch.ones_like(u)])


def _unit(v):
    v = torch.tensor(v, dtype=torch.float64)
    return v / v.norm()


def scene(seed: int, h: int = 96, w: int = 288, texture: float = 0.15):
    """Planes and a sphere with depth steps on color edges and texture off them."""
    g = torch.Generator().manual_seed(seed)
    K = torch.tensor(
        [[0.6 * w, 0.0, w / 2 - 0.5], [0.0, 0.6 * w, h / 2 - 0.5], [0.0, 0.0, 1.0]],
        dtype=torch.float64,
    )
    r = _rays(K, h, w)
    depth = torch.full((h, w), float("inf"), dtype=torch.float64)
    normal = torch.zeros(3, h, w, dtype=torch.float64)
    label = torch.zeros(h, w, dtype=torch.long)
    planes = [
        (_unit([0.0, -0.95, -0.3]), -1.6),  # ground
        (_unit([0.6, 0.0, -0.8]), -9.0),  # facade left
        (_unit([-0.5, 0.1, -0.86]), -12.0),  # facade right
        (_unit([0.0, 0.0, -1.0]), -30.0),  # background
        (_unit([0.15, -0.2, -0.97]), -5.0),  # box front
    ]
    for i, (n, offset) in enumerate(planes):
        denom = torch.einsum("c,chw->hw", n, r)
        t = torch.where(denom < -1e-6, offset / denom, torch.full_like(denom, float("inf")))
        if i == 4:  # a finite box face in the middle
            p = t * r
            inside = (p[0].abs() < 1.2) & (p[1] > -1.5) & (p[1] < 0.6)
            t = torch.where(inside, t, torch.full_like(t, float("inf")))
        closer = (t > 0.5) & (t < depth)
        depth = torch.where(closer, t, depth)
        normal = torch.where(closer, n.view(3, 1, 1), normal)
        label = torch.where(closer, torch.full_like(label, i), label)
    center, radius = torch.tensor([-2.0, 0.2, 7.0], dtype=torch.float64), 1.3
    rr, rc = (r * r).sum(0), torch.einsum("c,chw->hw", center, r)
    disc = rc * rc - rr * ((center * center).sum() - radius**2)
    t = torch.where(disc > 0, (rc - disc.clamp_min(0).sqrt()) / rr, torch.full_like(rr, float("inf")))
    closer = t < depth
    depth = torch.where(closer, t, depth)
    sn = t * r - center.view(3, 1, 1)
    normal = torch.where(closer, sn / sn.norm(dim=0), normal)
    label = torch.where(closer, torch.full_like(label, 5), label)

    # Colors: one base color per surface (color edges on depth edges) and stripes
    # fixed to the surface (color edges off depth edges), plus sensor noise.
    base = torch.rand(6, 3, generator=g, dtype=torch.float64) * 0.6 + 0.2
    p = depth * r
    stripes = (torch.sin(2.3 * p[0] + 1.7 * p[2]) * torch.sin(3.1 * p[1] + 0.7 * p[2]) > 0).double()
    image = base[label].permute(2, 0, 1) + texture * (stripes - 0.5)
    image = (image + 0.01 * torch.randn(3, h, w, generator=g, dtype=torch.float64)).clamp(0, 1)
    edges = F.max_pool2d(
        (
            label[None, None] != F.pad(label[None, None], (1, 0, 1, 0), mode="replicate")[..., :-1, :-1]
        ).double(),
        5,
        1,
        2,
    )
    return depth[None, None], normal[None], image[None], K, edges[0, 0] > 0


def angle(a, b):
    return torch.rad2deg(torch.atan2(torch.linalg.cross(a, b, dim=1).norm(dim=1), (a * b).sum(1)))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.002, 0.01])
    args = parser.parse_args(argv)
    rows = []
    for noise in args.noise:
        totals = {a: [0.0, 0.0, 0.0, 0.0] for a in ALPHAS}
        for seed in range(args.seeds):
            depth, truth, image, K, near_edge = scene(seed)
            g = torch.Generator().manual_seed(100 + seed)
            noisy = depth * (1 + noise * torch.randn(depth.shape, generator=g, dtype=torch.float64))
            for a in ALPHAS:
                n = depth_to_normal(noisy, K, image, alpha=a)
                err = angle(n, truth)[0]
                refined = normal_to_depth(noisy, n, K, image, alpha=a)
                rel = ((refined - depth).abs() / depth).mean()
                totals[a][0] += float(err[near_edge].mean()) / args.seeds
                totals[a][1] += float(err[~near_edge].mean()) / args.seeds
                totals[a][2] += float(rel) / args.seeds
                totals[a][3] += float(err.mean()) / args.seeds
        best_normals = min(ALPHAS, key=lambda a: totals[a][3])
        best_depth = min(ALPHAS, key=lambda a: totals[a][2])
        for a in ALPHAS:
            e, i, rel, overall = totals[a]
            rows.append(
                [
                    f"{noise * 100:g}%",
                    f"{a:g}",
                    f"{overall:.2f}" + (" *" if a == best_normals else ""),
                    f"{e:.2f}",
                    f"{i:.2f}",
                    f"{100 * rel:.3f}" + (" *" if a == best_depth else ""),
                ]
            )
    print(f"{args.seeds} scenes of 96x288 per noise level ({machine()}); * = lowest in its column\n")
    header = [
        "depth noise",
        "alpha",
        "normal err, all pixels (deg)",
        "normal err near edges (deg)",
        "normal err elsewhere (deg)",
        "n2d depth err (%)",
    ]
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
