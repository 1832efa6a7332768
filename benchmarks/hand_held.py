"""Slow hand-held videos of the ``room`` family, as a phone records them.

The videos of :mod:`benchmarks.frames_study`: 4:3 frames through a 65 degree lens
(:func:`phone_intrinsics`), a room camera slowed to a fraction of the room family's
hand-held pace (:func:`slowed`), frames at rest first, and sensor noise
(:func:`hand_held_video`), optionally an exposure that drifts as a phone's automatic
exposure does (:func:`exposure_gains`); the median optical flow that says how far such a camera
moves a frame (:func:`median_flow`), and the frame-to-frame change that static-frame
dropping measures, printed for frames at rest and moving cameras
(:func:`measure_static`, ``python -m benchmarks.frames_study --measure-static``).
"""

from __future__ import annotations

import dataclasses
import io
import math

import numpy as np
import torch
from PIL import Image

from benchmarks.distorted import lens_rendering, render_through_lens
from benchmarks.harness import machine, markdown_table
from depthnormal.sfm.data.frames import STATIC_THRESHOLD, frame_changes
from depthnormal.synthetic import SyntheticSequence, Trajectory, Wave, make_scene, render_frame

# The videos: 4:3 frames, fx = fy for a 65 degree horizontal field of view (a phone's main camera).
VIDEO_SIZE = (192, 256)
TRAIN_SIZE = (96, 128)
HIGH_SIZE = (192, 256)
NOISE = 2.0 / 255.0  # sensor noise (standard deviation) of every frame, re-drawn per frame
#: The drifting exposure of the study's ``--exposure`` runs (see :func:`exposure_gains`).
EXPOSURE_STEP = 0.02
#: Seed offset of the exposure's random walk, so that the sensor noise draws stay those of a
#: video without it.
_EXPOSURE_SEED = 7_000_001


#: The horizontal field of view of the videos, degrees.
FIELD_OF_VIEW = 65.0


def phone_intrinsics(height: int, width: int, field_of_view: float = FIELD_OF_VIEW) -> torch.Tensor:
    """A horizontal field of view (degrees), square pixels, the principal point at the centre."""
    f = (width / 2) / math.tan(math.radians(field_of_view) / 2)
    return torch.tensor(
        [[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]], dtype=torch.float64
    )


def slowed(trajectory: Trajectory, speed: float) -> Trajectory:
    """The same path at ``speed`` times the pace: every sinusoid's frequency and the drift scaled."""

    def scale(waves: tuple[Wave, ...]) -> tuple[Wave, ...]:
        return tuple(Wave(w.amplitude, w.frequency * speed, w.phase) for w in waves)

    return Trajectory(
        trajectory.position,
        tuple(v * speed for v in trajectory.velocity),  # type: ignore[arg-type]
        scale(trajectory.position_waves),
        trajectory.angles,
        scale(trajectory.angle_waves),
    )


def exposure_gains(seed: int, frames: int, step: float) -> torch.Tensor:
    """Per-frame exposure gains ``(frames,)``: a random walk in log gain, centred on a gain of 1.

    ``log g_t = sum_{k <= t} e_k - mean``, with ``e_k ~ N(0, step^2)``, so two frames ``n``
    apart differ by a factor of about ``exp(step sqrt(n))``: a phone's automatic exposure
    hunting and the light changing while it films. ``step = 0`` gives ones.
    """
    generator = torch.Generator().manual_seed(seed + _EXPOSURE_SEED)
    walk = torch.cumsum(step * torch.randn(frames, generator=generator, dtype=torch.float64), 0)
    return torch.exp(walk - walk.mean()).float()


def rest_then_move(moving: torch.Tensor, static: int, frames: int) -> torch.Tensor:
    """Poses ``(frames, 4, 4)``: ``static`` frames at the first of ``moving``, then ``moving`` on.

    ``moving`` holds the poses of the frames from ``static`` on (at least one); frame ``k``
    is at ``moving[max(0, k - static)]``.
    """
    return torch.cat([moving[:1].expand(static, 4, 4), moving])[:frames]


def with_sensor_noise(images: torch.Tensor, noise: float, seed: int) -> torch.Tensor:
    """``images`` plus Gaussian noise of standard deviation ``noise`` drawn from ``seed``, in ``[0, 1]``."""
    generator = torch.Generator().manual_seed(seed)
    return (images + noise * torch.randn(images.shape, generator=generator)).clamp(0, 1)


def hand_held_video(
    seed: int,
    frames: int,
    speed: float,
    static: int,
    size: tuple[int, int] = VIDEO_SIZE,
    noise: float = NOISE,
    exposure: float = 0.0,
    distortion: tuple[float, ...] | None = None,
    field_of_view: float = FIELD_OF_VIEW,
) -> SyntheticSequence:
    """A room seen by a slow hand-held camera: ``static`` frames at rest, then moving; noisy frames.

    ``exposure`` is the step of :func:`exposure_gains`: each frame's rendering is multiplied
    by its gain before the noise is added and the result clamped to ``[0, 1]``, as a sensor
    exposes; the depth is the rendering's. 0 (the default) leaves the frames as rendered.
    ``distortion`` (OpenCV's ``k1, k2, p1, p2[, k3]``) records every frame, its depth and
    normals through a lens with that distortion and the intrinsics of :func:`phone_intrinsics`
    (:mod:`benchmarks.distorted`). ``field_of_view``: the horizontal field of view of
    :func:`phone_intrinsics`, in degrees.
    """
    scene = make_scene("room", seed)
    scene = dataclasses.replace(scene, trajectory=slowed(scene.trajectory, speed)).to(torch.float32)
    moving = scene.trajectory.world_to_camera(max(1, frames - static)).to(torch.float32)
    poses = rest_then_move(moving, static, frames)
    K = phone_intrinsics(*size, field_of_view).float()
    lens = None if distortion is None else lens_rendering(K, distortion, size)
    # One rendering per pose: the frames at rest share the first.
    rendered = [
        render_frame(scene, pose, K, *size) if lens is None else render_through_lens(scene, pose, lens)
        for pose in moving
    ]
    views = [rendered[max(0, k - static)] for k in range(frames)]
    images = torch.stack([v.image for v in views])
    if exposure > 0:
        images = images * exposure_gains(seed, frames, exposure).view(-1, 1, 1, 1)
    images = with_sensor_noise(images, noise, seed)
    return SyntheticSequence(
        images=images,
        depth=torch.stack([v.depth for v in views]),
        normals=torch.stack([v.normals for v in views]),
        labels=torch.stack([v.labels for v in views]),
        planar=torch.stack([v.planar for v in views]),
        world_to_camera=poses,
        intrinsics=K,
        family="room",
        seed=seed,
    )


def median_flow(video: SyntheticSequence, width: int = 128, start: int = 0) -> float:
    """Median optical flow (pixels a frame at ``width`` pixels wide) of the frames from ``start`` on.

    Pixels without depth (0) are left out.
    """
    h, w = video.images.shape[-2:]
    K = video.intrinsics.double()
    v, u = torch.meshgrid(
        torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij"
    )
    rays = torch.linalg.inv(K) @ torch.stack([u, v, torch.ones_like(u)]).reshape(3, -1)
    flows = []
    for t in range(start, len(video) - 1):
        points = rays * video.depth[t].double().reshape(1, -1)
        T = video.relative_pose(t, t + 1).double()
        moved = K @ (T[:3, :3] @ points + T[:3, 3:])
        uv = moved[:2] / moved[2:]
        known = video.depth[t].reshape(-1) > 0
        flows.append((uv - (K @ rays)[:2]).norm(dim=0)[known])
    return float(torch.cat(flows).median()) * width / w


def _jpeg(image: torch.Tensor, quality: int = 90) -> torch.Tensor:
    array = (image.clamp(0, 1).permute(1, 2, 0).numpy() * 255 + 0.5).astype(np.uint8)
    buffer = io.BytesIO()
    Image.fromarray(array).save(buffer, format="JPEG", quality=quality)
    buffer.seek(0)
    return torch.from_numpy(np.asarray(Image.open(buffer).convert("RGB")).copy()).permute(2, 0, 1)


def measure_static(seeds: list[int], frames: int) -> None:
    """Print frame_changes for frames at rest (with noise) and moving cameras, at the training size."""
    from depthnormal.sfm.data._io import resize

    rows = []
    cases: list[tuple[str, float, int, bool, float]] = [
        ("at rest, noise 2/255, PNG", 0.0, frames, False, 0.0),
        ("at rest, noise 2/255, JPEG q90", 0.0, frames, True, 0.0),
        (f"at rest, exposure step {EXPOSURE_STEP}, PNG", 0.0, frames, False, EXPOSURE_STEP),
        ("speed 0.1", 0.1, 0, False, 0.0),
        ("speed 0.2", 0.2, 0, False, 0.0),
        ("speed 0.5", 0.5, 0, False, 0.0),
        ("speed 1 (the room family)", 1.0, 0, False, 0.0),
    ]
    for name, speed, static, jpeg, exposure in cases:
        changes, flows = [], []
        for seed in seeds:
            video = hand_held_video(seed, frames, max(speed, 1e-9), static, exposure=exposure)
            if speed > 0:
                flows.append(median_flow(video))
            images = [
                _jpeg(im) if jpeg else (im * 255 + 0.5).floor().clamp(0, 255).to(torch.uint8)
                for im in video.images
            ]
            small = torch.stack([resize(im.float() / 255, TRAIN_SIZE) for im in images])
            cached = (small * 255).round().to(torch.uint8)
            changes.append(frame_changes(cached))
        c = torch.cat(changes)
        flow = f"{np.median(flows):.2f}" if flows else "0"
        rows.append([name, flow, f"{c.min():.4f}", f"{c.median():.4f}", f"{c.max():.4f}"])
    print(
        f"{machine()}; room seeds {seeds}, {frames} frames, {VIDEO_SIZE[0]}x{VIDEO_SIZE[1]} video cached at "
        f"{TRAIN_SIZE[0]}x{TRAIN_SIZE[1]}; STATIC_THRESHOLD = {STATIC_THRESHOLD}\n"
    )
    header = ["frames", "median flow px/frame at 128 wide", "change min", "change median", "change max"]
    print(markdown_table(header, rows))
