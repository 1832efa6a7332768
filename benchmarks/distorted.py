"""Frames as a lens with radial and tangential distortion records them (OpenCV's model).

The renderer casts pinhole rays; a distorted frame is resampled from a pinhole rendering
at twice its size whose field of view covers every ray of the lens: each recorded pixel
is undistorted (its ray found by inverting OpenCV's model,
:func:`kornia.geometry.calibration.undistort_points`, iterated until the re-distorted
point lies within ``1e-6`` px of the pixel) and the rendering sampled there, bilinearly
for the image, at the nearest pixel for depth, normals and labels (a ray's camera ``z`` and
its surface's normal do not depend on the lens). The frames of
:func:`benchmarks.hand_held.hand_held_video` with ``distortion``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from kornia.geometry.calibration import distort_points, undistort_points

from depthnormal.synthetic import RenderedFrame, Scene, render_frame

#: The study's lens (``frames_study --distortion``): barrel distortion of a wide webcam,
#: moving the corners of a 65 degree 256 x 192 frame 20 px inwards, the middle of its sides 11 px.
LENS = (-0.25, 0.08, 0.0, 0.0)
_SUPERSAMPLE = 2


@dataclass(frozen=True)
class LensRendering:
    """A pinhole camera covering a lens's rays, and where each recorded pixel samples it.

    Attributes:
        intrinsics: ``(3, 3)`` float64 of the pinhole rendering.
        size: ``(H, W)`` of the pinhole rendering.
        grid: ``(1, h, w, 2)`` positions in it of the recorded pixels (``align_corners=True``).
    """

    intrinsics: torch.Tensor
    size: tuple[int, int]
    grid: torch.Tensor


def lens_rendering(K: torch.Tensor, distortion: tuple[float, ...], size: tuple[int, int]) -> LensRendering:
    """The :class:`LensRendering` of frames of ``size`` through ``K`` (centred) and ``distortion``."""
    h, w = size
    K = K.double()
    coefficients = torch.tensor(distortion, dtype=torch.float64)
    v, u = torch.meshgrid(
        torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij"
    )
    pixels = torch.stack([u.reshape(-1), v.reshape(-1)], dim=-1)
    ideal = undistort_points(pixels, K, coefficients, num_iters=200)  # pinhole pixels through K
    error = float((distort_points(ideal, K, coefficients) - pixels).abs().max())
    if error > 1e-6:
        raise ValueError(f"the lens {distortion} does not invert within 1e-6 px (off by {error:.2g} px)")
    x = (ideal[:, 0] - K[0, 2]) / K[0, 0]
    y = (ideal[:, 1] - K[1, 2]) / K[1, 1]
    hs, ws = _SUPERSAMPLE * h, _SUPERSAMPLE * w
    cx, cy = (ws - 1) / 2, (hs - 1) / 2
    f = 0.999 * min(cx / float(x.abs().max()), cy / float(y.abs().max()))
    source = torch.tensor([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]], dtype=torch.float64)
    us, vs = f * x + cx, f * y + cy
    grid = torch.stack([us / (ws - 1) * 2 - 1, vs / (hs - 1) * 2 - 1], dim=-1).reshape(1, h, w, 2)
    return LensRendering(source, (hs, ws), grid.float())


def render_through_lens(scene: Scene, world_to_camera: torch.Tensor, lens: LensRendering) -> RenderedFrame:
    """One frame of ``scene`` as the lens records it (module notes)."""
    frame = render_frame(scene, world_to_camera, lens.intrinsics.to(scene.primitives.dtype), *lens.size)

    def sample(x: torch.Tensor, mode: str) -> torch.Tensor:
        out = F.grid_sample(x[None].double(), lens.grid.double(), mode=mode, align_corners=True)
        return out[0].to(x.dtype)

    return RenderedFrame(
        image=sample(frame.image, "bilinear"),
        depth=sample(frame.depth, "nearest"),
        normals=sample(frame.normals, "nearest"),
        labels=sample(frame.labels, "nearest"),
        planar=sample(frame.planar, "nearest"),
        albedo=sample(frame.albedo, "bilinear"),
    )
