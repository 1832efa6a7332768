"""Draw the figures of the docs that are not produced by an example script.

python docs/make_figures.py      # writes docs/_static/conventions.png
"""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import torch

from depthnormal import depth_to_normal, pixel_rays

STATIC = pathlib.Path(__file__).parent / "_static"


def sphere_normals(size: int = 96) -> torch.Tensor:
    """Normals of a ray-cast sphere before a fronto-parallel wall, by edge-aware depth_to_normal."""
    K = torch.tensor([[1.2 * size, 0.0, (size - 1) / 2], [0.0, 1.2 * size, (size - 1) / 2], [0.0, 0.0, 1.0]])
    r = pixel_rays(K, size, size)
    center, radius = torch.tensor([0.0, 0.0, 4.0]).view(1, 3, 1, 1), 1.2
    rr, rc = (r * r).sum(1, keepdim=True), (r * center).sum(1, keepdim=True)
    disc = rc * rc - rr * (16.0 - radius**2)
    hit = (rc - disc.clamp_min(0).sqrt()) / rr
    on_sphere = disc > 0
    depth = torch.where(on_sphere, hit, torch.full_like(hit, 6.0))
    # A two-color guide image makes the silhouette an edge the layer respects.
    image = on_sphere.float().expand(1, 3, size, size)
    return depth_to_normal(depth, K, image)


def main() -> None:
    STATIC.mkdir(exist_ok=True)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.4))

    # Left: the image grid with pixel centers and the camera axes.
    for u in range(5):
        for v in range(4):
            left.add_patch(plt.Rectangle((u - 0.5, v - 0.5), 1, 1, fill=False, lw=0.8, color="0.6"))
            left.plot(u, v, "o", color="0.25", ms=3)
    left.annotate(
        "", xy=(4.6, -0.9), xytext=(-0.9, -0.9), arrowprops={"arrowstyle": "->", "lw": 1.6, "color": "C3"}
    )
    left.annotate(
        "", xy=(-0.9, 3.6), xytext=(-0.9, -0.9), arrowprops={"arrowstyle": "->", "lw": 1.6, "color": "C2"}
    )
    left.text(4.7, -0.9, "u, x (right)", va="center", color="C3")
    left.text(-0.9, 3.8, "v, y (down)", ha="center", va="top", color="C2")
    left.text(-0.75, -0.65, "z into the image", fontsize=8, color="C0")
    left.text(0.1, 0.25, "(0, 0)", fontsize=8)
    left.text(2.1, 1.25, "(2, 1)", fontsize=8)
    left.set_xlim(-1.3, 6.2)
    left.set_ylim(4.2, -1.4)
    left.set_aspect("equal")
    left.axis("off")
    left.set_title("pixel (u, v): column u, row v, center at integers", fontsize=10)

    # Right: normal colors on a sphere, computed by the library.
    normals = sphere_normals()
    right.imshow(((1 - normals[0]) / 2).clamp(0, 1).permute(1, 2, 0).numpy())
    right.set_title("normals face the camera; RGB = (1 - N) / 2", fontsize=10)
    right.text(48, 6, "wall: N = (0, 0, -1)", ha="center", fontsize=8)
    right.text(48, 30, "up: -y, green", ha="center", fontsize=8)
    right.text(26, 50, "left: -x\nred", ha="center", fontsize=8)
    right.axis("off")
    fig.tight_layout()
    fig.savefig(STATIC / "conventions.png", dpi=110)
    print(f"wrote {STATIC / 'conventions.png'}")


if __name__ == "__main__":
    main()
