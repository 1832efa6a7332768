"""A real scene filmed by a slow hand-held camera: the Middlebury 2014 motorcycle, re-filmed.

scikit-image ships one real photograph with measured depth, the Middlebury 2014
*motorcycle* (:func:`depthnormal.samples.middlebury_motorcycle`). This module films it.
The photograph and its depth become a textured surface -- every pixel a point at its
measured depth (the 7 % unmeasured filled), neighbouring points joined, so that a depth
edge becomes a steep strip -- seen from a slow hand-held camera path near the
photograph's own camera (:func:`hand_held_path`: a sway of a few centimetres that keeps
looking at the scene, with a tremor) and rendered by z-buffered splatting of the surface
supersampled twice per pixel and axis (:func:`refilm_frame`).

The frames carry what a real video has and a rendered room does not: real texture,
real shading and highlights, the photograph's own sensor noise (frozen onto the surface;
noise drawn anew for every frame is added on top, as in :mod:`benchmarks.hand_held`), and
the real scene's geometry. What they lack is what one photograph cannot give:
view-dependent shading, and whatever its camera did not see (the strips across depth
edges stand in for it). The ground truth is the rendered surface's depth, set to 0 (no
depth, as a depth sensor's holes) where the photograph has none, on the strips, and
where a frame would see past the photograph.

The frames are a central 4:3 crop (:data:`CROP` of the photograph's height) at
:data:`~benchmarks.hand_held.VIDEO_SIZE`: a 30 degree field of view, narrower than a
phone's 65 (the photograph's lens sees 41 degrees across).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

from benchmarks.hand_held import NOISE, VIDEO_SIZE, rest_then_move, with_sensor_noise
from depthnormal.geometry.depth_to_normal import depth_to_normal
from depthnormal.inpaint import fill_invalid_depth
from depthnormal.samples import middlebury_motorcycle
from depthnormal.synthetic import SyntheticSequence, Trajectory, Wave

#: Fraction of the photograph's height that the frames see (the rest is room for the camera to move).
CROP = 0.8
#: Points per photograph pixel and axis in the splatted surface.
SUPERSAMPLE = 2
#: A pixel of the photograph whose 3x3 neighbourhood spans more than this depth ratio lies on a
#: depth edge: the surface there is a strip joining the two sides, not measured geometry.
EDGE_RATIO = 1.05
#: Splats this far (relative depth) behind a pixel's nearest one still count as its surface.
_DEPTH_TOLERANCE = 0.02
#: The point the hand-held camera keeps looking at: the photograph's median depth, metres.
LOOK_AT = 2.75


@dataclass(frozen=True)
class RealScene:
    """A photograph with its depth, as a surface to film.

    Attributes:
        image: ``(3, H, W)`` float64 RGB in ``[0, 1]``.
        depth: ``(H, W)`` float64 metres, positive everywhere (unmeasured pixels filled).
        measured: ``(H, W)`` bool, where the depth was measured and no depth edge is near
            (:data:`EDGE_RATIO`).
        intrinsics: ``(3, 3)`` float64 of the photograph.
    """

    image: Tensor
    depth: Tensor
    measured: Tensor
    intrinsics: Tensor


def real_scene(image: Tensor, depth: Tensor, valid: Tensor, intrinsics: Tensor) -> RealScene:
    """A photograph ``(3, H, W)`` with depth ``(H, W)`` (filled where ``valid`` is false) as a scene.

    A pixel counts as measured where ``valid`` and no depth edge is in its 3x3
    neighbourhood (its largest depth below :data:`EDGE_RATIO` times its smallest).
    """
    depth = depth.to(torch.float64)
    largest = F.max_pool2d(depth[None, None], 3, stride=1, padding=1)[0, 0]
    smallest = -F.max_pool2d(-depth[None, None], 3, stride=1, padding=1)[0, 0]
    measured = valid.bool() & (largest < EDGE_RATIO * smallest)
    return RealScene(image.to(torch.float64), depth, measured, intrinsics.to(torch.float64))


def motorcycle_scene() -> RealScene:
    """The Middlebury 2014 motorcycle (scikit-image's copy, 500 x 741) as a :class:`RealScene`."""
    sample = middlebury_motorcycle(step=1, dtype=torch.float64)
    return real_scene(sample.image[0], sample.depth[0, 0], sample.valid[0, 0], sample.intrinsics)


def video_intrinsics(scene: RealScene, size: tuple[int, int] = VIDEO_SIZE) -> Tensor:
    """Intrinsics ``(3, 3)`` of frames of ``size`` that see a central crop of the photograph.

    The crop has the frames' aspect and :data:`CROP` of the photograph's height.

    Its pixels are those of the crop scaled by ``size[0] / (CROP H)``, so the principal
    point moves with the crop's corner and the focal length scales (square pixels kept).
    """
    height, width = scene.image.shape[-2:]
    crop_height = CROP * height
    crop_width = crop_height * size[1] / size[0]
    scale = size[0] / crop_height
    corner_u, corner_v = (width - crop_width) / 2, (height - crop_height) / 2
    K = scene.intrinsics
    # Pixel centres: photograph pixel u maps to (u + 0.5 - corner) * scale - 0.5.
    cx = (float(K[0, 2]) + 0.5 - corner_u) * scale - 0.5
    cy = (float(K[1, 2]) + 0.5 - corner_v) * scale - 0.5
    f = float(K[0, 0]) * scale
    return torch.tensor([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]], dtype=torch.float64)


@dataclass(frozen=True)
class Surface:
    """The scene's surface as points of the photograph's camera frame (:func:`surface`).

    Attributes:
        points: ``(N, 3)`` float64 camera coordinates.
        colours: ``(N, 3)`` float64 RGB.
        measured: ``(N,)`` bool: measured geometry (not a filled hole, not a strip across an edge).
    """

    points: Tensor
    colours: Tensor
    measured: Tensor


def surface(scene: RealScene, supersample: int = SUPERSAMPLE) -> Surface:
    """The photograph's pixels as a surface, ``supersample`` points per pixel and axis.

    Depth and colour are bilinear between pixel centres (so neighbouring points are
    joined, and a depth edge becomes a strip); a point is measured where its nearest
    photograph pixel is (:attr:`RealScene.measured`).
    """
    height, width = scene.image.shape[-2:]
    size = (height * supersample, width * supersample)
    colours = F.interpolate(scene.image[None], size=size, mode="bilinear", align_corners=False)[0]
    depth = F.interpolate(scene.depth[None, None], size=size, mode="bilinear", align_corners=False)[0, 0]
    measured = F.interpolate(scene.measured[None, None].double(), size=size, mode="nearest")[0, 0] > 0
    # Sample (i, j) of the supersampled grid sits at photograph pixel
    # ((j + 0.5) / s - 0.5, (i + 0.5) / s - 0.5).
    v = (torch.arange(size[0], dtype=torch.float64) + 0.5) / supersample - 0.5
    u = (torch.arange(size[1], dtype=torch.float64) + 0.5) / supersample - 0.5
    vv, uu = torch.meshgrid(v, u, indexing="ij")
    pixels = torch.stack([uu, vv, torch.ones_like(uu)], -1).reshape(-1, 3)
    rays = pixels @ torch.linalg.inv(scene.intrinsics).T
    return Surface(rays * depth.reshape(-1, 1), colours.reshape(3, -1).T, measured.reshape(-1))


@dataclass(frozen=True)
class RefilmedFrame:
    """One frame of the surface (:func:`refilm_frame`).

    Attributes:
        image: ``(3, H, W)`` float64 RGB.
        depth: ``(1, H, W)`` float64 ground truth, 0 where there is none.
        covered: ``(H, W)`` bool, reached by the surface (elsewhere the image is filled).
    """

    image: Tensor
    depth: Tensor
    covered: Tensor


def refilm_frame(
    scene_surface: Surface, world_to_camera: Tensor, K: Tensor, size: tuple[int, int] = VIDEO_SIZE
) -> RefilmedFrame:
    """Render the surface from a camera ``world_to_camera`` ``(4, 4)`` (world: the photograph's camera).

    Every point goes to its nearest pixel; a pixel shows the mean colour of the
    points within 2 % of its nearest one (its visible surface; a z-buffer over about 17
    points a pixel at the default crop). Its ground-truth depth is the mean depth of those
    of them that are measured where they are at least half, else 0 (as a depth sensor
    reports a pixel it measured over most of its area). Pixels that no point reaches (seen past the
    photograph) are filled from their neighbours in the image and are 0 in the depth;
    ``covered`` marks the others.
    """
    height, width = size
    T = world_to_camera.to(torch.float64)
    camera = scene_surface.points @ T[:3, :3].T + T[:3, 3]
    z = camera[:, 2]
    projected = camera @ K.to(torch.float64).T
    u = torch.round(projected[:, 0] / z.clamp_min(1e-9))
    v = torch.round(projected[:, 1] / z.clamp_min(1e-9))
    inside = (z > 0) & (u >= 0) & (u < width) & (v >= 0) & (v < height)
    index = (v[inside] * width + u[inside]).long()
    z = z[inside]
    pixels = height * width
    nearest = torch.full((pixels,), math.inf, dtype=torch.float64).scatter_reduce(0, index, z, "amin")
    front = z <= nearest[index] * (1 + _DEPTH_TOLERANCE)
    index, z = index[front], z[front]
    count = torch.zeros(pixels, dtype=torch.float64).index_add_(0, index, torch.ones_like(z))
    colour = torch.zeros(pixels, 3, dtype=torch.float64).index_add_(
        0, index, scene_surface.colours[inside][front]
    )
    measured = scene_surface.measured[inside][front]
    measured_count = torch.zeros(pixels, dtype=torch.float64).index_add_(0, index, measured.double())
    measured_depth = torch.zeros(pixels, dtype=torch.float64).index_add_(0, index, z * measured)
    covered = count > 0
    image = (colour / count.clamp_min(1)[:, None]).T.reshape(1, 3, height, width)
    known = covered.reshape(1, 1, height, width)
    if not bool(known.all()):  # each colour channel filled as a map of its own
        image = fill_invalid_depth(image.transpose(0, 1), known.expand(3, 1, height, width)).transpose(0, 1)
    truth = torch.where(
        2 * measured_count >= count.clamp_min(1), measured_depth / measured_count.clamp_min(1), 0.0
    )
    return RefilmedFrame(image[0], truth.reshape(1, height, width), covered.reshape(height, width))


def hand_held_path(
    seed: int, frames: int, static: int, sway: float = 0.08, forward: float | None = None
) -> Tensor:
    """World-to-camera poses ``(frames, 4, 4)`` float64 of a hand-held camera filming the photograph.

    ``static`` frames at rest, then a sway of up to ``sway`` metres left and right (a
    period of 100 to 160 frames), a third of it up and down and forward and back, the
    camera turning to keep :data:`LOOK_AT` metres ahead in view, and a tremor of about a
    quarter of a degree; phases and periods drawn from ``seed``. The world is the
    photograph's camera frame (x right, y down, z ahead), so no tremor or sway puts the
    camera far from where the photograph was taken.

    ``forward``, if given, sets the forward-and-back amplitude to that share of the
    left-and-right one (1: as far forward as sideways); every other draw of the path is
    that of the same ``seed`` without it, so the two paths differ in that amplitude alone.
    """
    generator = torch.Generator().manual_seed(seed)

    def draw(low: float, high: float) -> float:
        return low + (high - low) * float(torch.rand((), generator=generator, dtype=torch.float64))

    amplitude = (sway * draw(0.7, 1.0), sway * draw(0.2, 0.35), sway * draw(0.2, 0.35))
    if forward is not None:
        amplitude = (*amplitude[:2], forward * amplitude[0])
    waves, turns = [], []
    for axis, a in enumerate(amplitude):
        frequency = 1.0 / draw(100.0, 160.0)
        phase = draw(0.0, 2 * math.pi)
        offset = [0.0, 0.0, 0.0]
        offset[axis] = a
        waves.append(Wave(tuple(offset), frequency, phase))  # type: ignore[arg-type]
        if axis < 2:  # keep the look-at point in view: yaw against x, pitch with y (y is down)
            turn = [0.0, 0.0, 0.0]
            turn[axis] = (-1.0 if axis == 0 else 1.0) * math.atan(a / LOOK_AT)
            turns.append(Wave(tuple(turn), frequency, phase))  # type: ignore[arg-type]
    tremor = math.radians(0.25)
    for _ in range(2):
        turns.append(
            Wave(
                (tremor * draw(0.3, 1.0), tremor * draw(0.3, 1.0), tremor * draw(0.0, 0.5)),
                1.0 / draw(15.0, 40.0),
                draw(0.0, 2 * math.pi),
            )
        )
    path = Trajectory((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), tuple(waves), (0.0, 0.0, 0.0), tuple(turns))
    return rest_then_move(path.world_to_camera(max(1, frames - static)), static, frames)


def refilmed_video(
    seed: int,
    frames: int,
    static: int,
    size: tuple[int, int] = VIDEO_SIZE,
    noise: float = NOISE,
    sway: float = 0.08,
    scene: RealScene | None = None,
    forward: float | None = None,
) -> SyntheticSequence:
    """The motorcycle filmed along :func:`hand_held_path` (``seed``, ``sway``, ``forward``): frames and depth.

    Returned as a :class:`~depthnormal.synthetic.SyntheticSequence` so that the frames
    study's exporters and metrics read it as they read a rendered room: ``depth`` is 0
    where there is none; ``normals`` are those of the depth (:func:`depth_to_normal` on
    it, holes filled first), ``labels`` 0 and ``planar`` False (one real surface, no
    primitives); ``family`` ``"motorcycle"``.
    """
    scene = motorcycle_scene() if scene is None else scene
    K = video_intrinsics(scene, size)
    points = surface(scene)
    poses = hand_held_path(seed, frames, static, sway, forward)
    # One rendering per pose: the frames at rest share the first.
    rendered = [refilm_frame(points, pose, K, size) for pose in poses[min(static, frames - 1) :]]
    views = [rendered[max(0, k - static)] for k in range(frames)]
    images = with_sensor_noise(torch.stack([v.image for v in views]).float(), noise, seed)
    depth = torch.stack([v.depth for v in views]).float()
    filled = fill_invalid_depth(depth.double(), depth > 0)
    normals = depth_to_normal(filled, K.expand(len(views), 3, 3)).float()
    return SyntheticSequence(
        images=images,
        depth=depth,
        normals=normals,
        labels=torch.zeros(depth.shape, dtype=torch.int64),
        planar=torch.zeros(depth.shape, dtype=torch.bool),
        world_to_camera=poses.float(),
        intrinsics=K.float(),
        family="motorcycle",
        seed=seed,
    )
