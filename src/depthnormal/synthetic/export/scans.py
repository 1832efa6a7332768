"""Velodyne-like scans of a rendered frame: sampled depth in view, cast rays outside it."""

from __future__ import annotations

import math

import numpy as np
import torch

from depthnormal.formats.kitti import KittiCalibration, velodyne_to_image
from depthnormal.geometry import back_project
from depthnormal.synthetic.raycast import cast_rays
from depthnormal.synthetic.scene import Scene
from depthnormal.synthetic.sequence import SyntheticSequence


def _scan_pixels(
    height: int, width: int, beam_spacing: int, point_spacing: int, g: torch.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels ``(v, u)`` of one scan: wobbly rows, jittered columns, all distinct."""
    us, vs = [], []
    phase = float(torch.rand((), generator=g)) * 2 * math.pi
    for v0 in range(int(torch.randint(0, beam_spacing, (), generator=g)), height, beam_spacing):
        u = (
            np.arange(0, width, point_spacing)
            + torch.randint(0, point_spacing, (len(range(0, width, point_spacing)),), generator=g).numpy()
        )
        u = u[u < width]
        wobble = np.round(0.8 * np.sin(2 * math.pi * u / max(width, 1) * 1.5 + phase + v0)).astype(np.int64)
        v = np.clip(v0 + wobble, 0, height - 1)
        us.append(u)
        vs.append(v)
    u = np.concatenate(us)
    v = np.concatenate(vs)
    flat = np.unique(v * width + u)
    return flat // width, flat % width


def _camera2_offset(calib: KittiCalibration) -> np.ndarray:
    """``t`` with camera 2 = rectified camera 0 + ``t``, from ``P_rect = [K | K t]``.

    ``t = (P[0, 3] / fx, P[1, 3] / fy, 0)``.
    """
    return np.array([calib.P_rect[0, 3] / calib.P_rect[0, 0], calib.P_rect[1, 3] / calib.P_rect[1, 1], 0.0])


def _camera2_to_velodyne(points_cam2: np.ndarray, calib: KittiCalibration) -> np.ndarray:
    """Points in the rendered (camera 2) frame to the Velodyne frame, inverting the files' chain."""
    rect0 = points_cam2 - _camera2_offset(calib)
    cam0 = np.linalg.solve(calib.R_rect, rect0.T).T
    return np.linalg.solve(calib.velo_to_cam[:3, :3], (cam0 - calib.velo_to_cam[:3, 3]).T).T


def _velodyne_origin_in_camera2(calib: KittiCalibration) -> np.ndarray:
    return calib.R_rect @ calib.velo_to_cam[:3, 3] + _camera2_offset(calib)


def _scan(
    scene: Scene,
    sequence: SyntheticSequence,
    t: int,
    calib: KittiCalibration,
    beam_spacing: int,
    point_spacing: int,
    outside_points: int,
    g: torch.Generator,
) -> tuple[np.ndarray, int]:
    """The scan of frame ``t``: ``(n, 4)`` Velodyne points and how many of them are in view."""
    height, width = sequence.images.shape[-2:]
    image = sequence.images[t].double().cpu()
    v, u = _scan_pixels(height, width, beam_spacing, point_spacing, g)
    K = sequence.intrinsics.double().cpu()
    points = back_project(sequence.depth[t : t + 1].double().cpu(), K)[0].numpy()[:, v, u]
    inside = _camera2_to_velodyne(points.T, calib)
    grey = image.mean(0).numpy()[v, u]
    outside = _outside_points(
        scene,
        sequence.world_to_camera[t].double().cpu().numpy(),
        _velodyne_origin_in_camera2(calib),  # where the extra rays start
        calib,
        velodyne_to_image(calib),
        height,
        width,
        outside_points,
        g,
    )
    return np.concatenate([np.column_stack([inside, grey]), outside]), len(inside)


def _outside_points(
    scene: Scene,
    world_to_camera: np.ndarray,
    origin_cam2: np.ndarray,
    calib: KittiCalibration,
    P_velo: np.ndarray,
    height: int,
    width: int,
    count: int,
    g: torch.Generator,
) -> np.ndarray:
    """Scene points hit by Velodyne rays that do not project into the image, ``(n, 4)``."""
    if count == 0:
        return np.zeros((0, 4))
    azimuth = torch.rand(count, generator=g, dtype=torch.float64) * 2 * math.pi
    elevation = torch.deg2rad(-24.8 + 26.8 * torch.rand(count, generator=g, dtype=torch.float64))
    # Directions in the Velodyne frame (x forward, y left, z up), then into camera 2.
    d_velo = torch.stack(
        [
            torch.cos(elevation) * torch.cos(azimuth),
            torch.cos(elevation) * torch.sin(azimuth),
            torch.sin(elevation),
        ],
        -1,
    ).numpy()
    d_cam2 = (calib.R_rect @ calib.velo_to_cam[:3, :3] @ d_velo.T).T
    camera_to_world = np.linalg.inv(world_to_camera)
    origin_w = camera_to_world[:3, :3] @ origin_cam2 + camera_to_world[:3, 3]
    d_w = d_cam2 @ camera_to_world[:3, :3].T
    hit = cast_rays(scene.primitives, torch.from_numpy(origin_w), torch.from_numpy(d_w))
    ok = torch.isfinite(hit.t).numpy()
    points_w = origin_w + hit.t.numpy()[ok, None] * d_w[ok]
    points_cam2 = (points_w - camera_to_world[:3, 3]) @ camera_to_world[:3, :3]
    velo = _camera2_to_velodyne(points_cam2, calib)
    proj = velo @ P_velo[:, :3].T + P_velo[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        u, v = proj[:, 0] / proj[:, 2], proj[:, 1] / proj[:, 2]
    # Keep only points a projection must drop: behind the camera or clearly outside the image.
    in_image = (proj[:, 2] > 0) & (u > -2) & (u < width + 1) & (v > -2) & (v < height + 1)
    velo = velo[~in_image]
    reflectance = torch.rand(len(velo), generator=g, dtype=torch.float64).numpy()
    return np.column_stack([velo, reflectance])
