"""Surface normals from real ground-truth depth, with and without edge-awareness.

Loads the Middlebury 2014 motorcycle (shipped with scikit-image: no download),
computes normals with the paper's depth-to-normal layer at ``alpha = 0`` and at
the library default, and the plane-fit reference, and saves a PNG panel.

    pip install -e ".[examples]"
    python examples/normals_from_real_depth.py --out motorcycle_normals.png
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import torch

from depthnormal import DEFAULT_ALPHA, depth_to_normal, plane_fit_normal
from depthnormal.samples import middlebury_motorcycle


def angle_deg(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    cos = (a * b).sum(1).clamp(-1.0, 1.0)
    return torch.rad2deg(torch.acos(cos))


def to_rgb(normals: torch.Tensor):
    """(1, 3, H, W) camera-facing unit normals -> (H, W, 3) colors (1 - N) / 2.

    Facing the camera is blue, facing up green, facing left red (docs: Conventions).
    """
    return ((1 - normals[0]) / 2).clamp(0, 1).permute(1, 2, 0).numpy()


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", default="motorcycle_normals.png")
    parser.add_argument("--step", type=int, default=2, help="subsample the 500x741 image by this stride")
    parser.add_argument("--alpha", type=float, default=DEFAULT_ALPHA)
    args = parser.parse_args()

    image, depth, valid, K = middlebury_motorcycle(step=args.step, dtype=torch.float32)
    blind = depth_to_normal(depth, K)  # uniform weights
    aware = depth_to_normal(depth, K, image, alpha=args.alpha)
    reference = plane_fit_normal(depth, K, image, alpha=3 * args.alpha, kernel_size=5)

    changed = angle_deg(aware, blind)[0]
    changed[~valid[0, 0]] = float("nan")
    print(f"image {tuple(image.shape[-2:])}, depth {depth[valid].min():.2f}-{depth[valid].max():.2f} m")
    print(f"median angle edge-aware vs uniform: {changed.nanmedian():.3f} deg")
    print(f"pixels changed by more than 10 deg: {(changed > 10).float().nanmean() * 100:.1f} %")

    panels = [
        ("image", image[0].permute(1, 2, 0).numpy(), {}),
        ("inverse depth (1/m)", (1 / depth[0, 0]).numpy(), {"cmap": "magma"}),
        ("normals, alpha = 0", to_rgb(blind), {}),
        (f"normals, alpha = {args.alpha:g}", to_rgb(aware), {}),
        ("plane fit 5x5 (reference)", to_rgb(reference), {}),
        (
            "angle edge-aware vs alpha = 0 (deg)",
            changed.numpy(),
            {"cmap": "viridis", "vmin": 0, "vmax": 30},
        ),
    ]
    fig, axes = plt.subplots(2, 3, figsize=(13.5, 6.4))
    for ax, (title, data, kw) in zip(axes.flat, panels, strict=True):
        shown = ax.imshow(data, **kw)
        ax.set_title(title, fontsize=10)
        ax.axis("off")
        if "cmap" in kw:
            fig.colorbar(shown, ax=ax, fraction=0.035)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
