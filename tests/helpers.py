"""Analytic scenes with exact ground truth, written independently of the library.

Nothing here calls depthnormal: rays, planes and surface normals are built from
first principles so that tests compare the library against an outside truth.
"""

from __future__ import annotations

import contextlib
import math
import traceback
from collections.abc import Callable, Iterator

import torch
from torch import Tensor


def intrinsics(fx: float, fy: float, cx: float, cy: float, dtype=torch.float64) -> Tensor:
    return torch.tensor([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], dtype=dtype)


def rays(K: Tensor, height: int, width: int) -> Tensor:
    """(3, H, W) rays ((u - cx) / fx, (v - cy) / fy, 1), by meshgrid."""
    v, u = torch.meshgrid(
        torch.arange(height, dtype=K.dtype), torch.arange(width, dtype=K.dtype), indexing="ij"
    )
    x = (u - K[0, 2]) / K[0, 0]
    y = (v - K[1, 2]) / K[1, 1]
    return torch.stack([x, y, torch.ones_like(x)])


def plane_depth(normal: Tensor, offset: float, K: Tensor, height: int, width: int) -> Tensor:
    """(1, 1, H, W) depth of the plane {X : normal . X = offset}, offset < 0."""
    denom = torch.einsum("c,chw->hw", normal.to(K.dtype), rays(K, height, width))
    return (offset / denom)[None, None]


def unit(v) -> Tensor:
    v = torch.as_tensor(v, dtype=torch.float64)
    return v / v.norm()


def angle_deg(a: Tensor, b: Tensor, dim: int = 1) -> Tensor:
    """Angle in degrees between vector fields along ``dim`` (computed stably)."""
    a = a / a.norm(dim=dim, keepdim=True)
    b = b / b.norm(dim=dim, keepdim=True)
    cross = torch.linalg.cross(a, b, dim=dim).norm(dim=dim)
    dot = (a * b).sum(dim)
    return torch.rad2deg(torch.atan2(cross, dot))


def function_surface(
    f: Callable[[Tensor, Tensor], Tensor], K: Tensor, height: int, width: int
) -> tuple[Tensor, Tensor]:
    """Depth D = f(x, y) on normalized coordinates and its exact normals.

    phi(x, y) = f (x, y, 1); the tangents d phi / dx and d phi / dy come from autograd
    of f, and their cross product, turned to face the camera, is the true normal.
    """
    r = rays(K, height, width)
    x = r[0].clone().requires_grad_(True)
    y = r[1].clone().requires_grad_(True)
    depth = f(x, y)
    fx_, fy_ = torch.autograd.grad(depth.sum(), (x, y))
    depth = depth.detach()
    ray = torch.stack([x.detach(), y.detach(), torch.ones_like(depth)])
    tx = fx_ * ray + depth * torch.stack([torch.ones_like(depth), 0 * depth, 0 * depth])
    ty = fy_ * ray + depth * torch.stack([0 * depth, torch.ones_like(depth), 0 * depth])
    n = torch.linalg.cross(tx, ty, dim=0)
    n = n * torch.where((n * ray).sum(0) > 0, -1.0, 1.0)
    return depth[None, None], (n / n.norm(dim=0))[None]


def sphere(K: Tensor, height: int, width: int, center=(0.0, 0.0, 5.0), radius: float = 3.0):
    """Ray-cast depth and outward normals of a sphere filling the view."""
    r = rays(K, height, width)
    c = torch.tensor(center, dtype=K.dtype).view(3, 1, 1)
    rr = (r * r).sum(0)
    rc = (r * c).sum(0)
    disc = rc * rc - rr * ((c * c).sum() - radius * radius)
    assert bool((disc > 0).all()), "sphere must cover every pixel"
    t = (rc - disc.sqrt()) / rr
    n = t * r - c
    return t[None, None], (n / n.norm(dim=0))[None]


def paraboloid(K: Tensor, height: int, width: int):
    return function_surface(lambda x, y: 4.0 + 3.0 * (x * x + 0.5 * y * y), K, height, width)


def sinusoid(K: Tensor, height: int, width: int):
    return function_surface(
        lambda x, y: 5.0 + 0.4 * torch.sin(3.0 * x) * torch.cos(2.0 * y + 0.3), K, height, width
    )


def view_intrinsics(height: int, width: int, fov_x_deg: float = 60.0, dtype=torch.float64):
    """Intrinsics with a fixed field of view at any resolution (fx != fy, off-center)."""
    fx = (width / 2) / math.tan(math.radians(fov_x_deg) / 2)
    return intrinsics(fx, 1.1 * fx, 0.47 * (width - 1), 0.53 * (height - 1), dtype)


def motorcycle(step: int = 2):
    """Middlebury motorcycle: image, filled depth (m), valid mask, K (library loader)."""
    from depthnormal.samples import middlebury_motorcycle

    return middlebury_motorcycle(step=step)


def textured_plane_view(
    world_to_camera: Tensor, K: Tensor, height: int, width: int, normal=None, offset=-5.0
):
    """Render a plane {n . X = offset} (world = reference camera frame) with a smooth texture
    fixed to it, seen by a camera with the given world-to-camera transform.

    Returns (image (1, 1, H, W) in [0.25, 0.75], camera z-depth (1, 1, H, W)).
    """
    n = unit([0.1, -0.2, -1.0]) if normal is None else normal
    r = rays(K, height, width)
    R, t = world_to_camera[:3, :3], world_to_camera[:3, 3]
    direction = torch.einsum("ji,jhw->ihw", R, r)  # ray directions in the world frame
    origin = -(R.T @ t)
    s = (offset - n @ origin) / torch.einsum("c,chw->hw", n, direction)
    X = origin.view(3, 1, 1) + s * direction
    texture = 0.5 + 0.25 * torch.sin(1.3 * X[0] + 0.4 * X[1]) * torch.cos(1.1 * X[1])
    return texture[None, None], s[None, None]  # ray z = 1: the ray parameter is the camera z


def step_scene(contrast: float = 0.8, noise: float = 0.02):
    """Two planes meeting at a depth step on column 20 that is also a color edge."""
    h, w, edge = 24, 40, 20
    K = intrinsics(60.0, 66.0, 19.3, 11.6)
    left_n, right_n = unit([0.25, -0.1, -1.0]), unit([-0.3, 0.2, -1.0])
    left = plane_depth(left_n, -4.0, K, h, w)
    right = plane_depth(right_n, -6.5, K, h, w)
    cols = torch.arange(w).view(1, 1, 1, w)
    depth = torch.where(cols < edge, left, right)
    g = torch.Generator().manual_seed(3)
    base = torch.where(cols < edge, 0.1, 0.1 + contrast).expand(1, 3, h, w)
    image = (base + noise * torch.rand(1, 3, h, w, generator=g)).clamp(0, 1).double()
    truth = torch.where(cols < edge, left_n.view(1, 3, 1, 1), right_n.view(1, 3, 1, 1))
    return depth, image, K, truth.expand(1, 3, h, w), edge


# Every way a tensor value reaches Python: each one waits for a GPU stream to finish.
HOST_READS = ("item", "tolist", "numpy", "cpu", "__bool__", "__float__", "__int__", "__index__")


@contextlib.contextmanager
def counting_host_reads(stacks: bool = False) -> Iterator[list]:
    """Record every host read of a tensor value: its method name, or ``(name, stack)`` with ``stacks``."""
    reads: list = []
    originals = {name: getattr(torch.Tensor, name) for name in HOST_READS}

    def spy(name):
        def method(self, *args, **kwargs):
            reads.append((name, traceback.extract_stack()) if stacks else name)
            return originals[name](self, *args, **kwargs)

        return method

    try:
        for name in HOST_READS:
            setattr(torch.Tensor, name, spy(name))
        yield reads
    finally:
        for name, original in originals.items():
            setattr(torch.Tensor, name, original)
