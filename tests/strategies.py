"""Hypothesis strategies: planes seen by general pinhole cameras."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from helpers import intrinsics, plane_depth, rays
from hypothesis import assume
from hypothesis import strategies as st
from torch import Tensor


@dataclass
class PlaneScene:
    depth: Tensor  # (1, 1, H, W) float64
    normal: Tensor  # (3,) unit, camera-facing
    K: Tensor  # (3, 3) float64
    image: Tensor  # (1, 3, H, W) random guide in [0, 1]

    @property
    def normals(self) -> Tensor:
        h, w = self.depth.shape[-2:]
        return self.normal.view(1, 3, 1, 1).expand(1, 3, h, w)


@st.composite
def plane_scenes(draw, min_size: int = 2, max_size: int = 17, max_tilt_deg: float = 70.0):
    """A plane with a random camera-facing normal, offset and intrinsics (fx != fy,
    off-center principal point), every pixel seeing it at no more than 80 degrees."""
    height = draw(st.integers(min_size, max_size))
    width = draw(st.integers(min_size, max_size))
    fx = draw(st.floats(20.0, 600.0))
    fy = fx * draw(st.sampled_from([0.62, 0.8, 1.27, 1.6]))
    cx = draw(st.floats(-0.3, 1.3)) * (width - 1)
    cy = draw(st.floats(-0.3, 1.3)) * (height - 1)
    K = intrinsics(fx, fy, cx, cy)
    tilt = torch.deg2rad(torch.tensor(draw(st.floats(0.0, max_tilt_deg)), dtype=torch.float64))
    azimuth = torch.tensor(draw(st.floats(0.0, 6.283)), dtype=torch.float64)
    normal = torch.stack(
        [
            torch.sin(tilt) * torch.cos(azimuth),
            torch.sin(tilt) * torch.sin(azimuth),
            -torch.cos(tilt),
        ]
    )
    offset = -draw(st.floats(0.3, 20.0))
    r = rays(K, height, width)
    cos_incidence = -(torch.einsum("c,chw->hw", normal, r)) / r.norm(dim=0)
    assume(bool((cos_incidence > 0.17).all()))
    depth = plane_depth(normal, offset, K, height, width)
    assume(bool((depth < 1e3).all()))
    seed = draw(st.integers(0, 2**31 - 1))
    image = torch.rand(
        1, 3, height, width, generator=torch.Generator().manual_seed(seed), dtype=torch.float64
    )
    return PlaneScene(depth=depth, normal=normal, K=K, image=image)


layer_options = st.fixed_dictionaries(
    {
        "neighbors": st.sampled_from([4, 8]),
        "dilation": st.sampled_from([1, 2]),
        "alpha": st.sampled_from([0.0, 1.0, 10.0, 60.0]),
        "use_image": st.booleans(),
    }
)
