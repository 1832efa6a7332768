import pytest
import torch
from helpers import intrinsics, plane_depth, rays
from torch.autograd import gradcheck, gradgradcheck

from depthnormal import depth_to_normal, normal_to_depth, plane_fit_normal


def _inputs(seed, b=1, h=5, w=6):
    g = torch.Generator().manual_seed(seed)
    depth = torch.rand(b, 1, h, w, generator=g, dtype=torch.float64) * 2 + 1
    image = torch.rand(b, 3, h, w, generator=g, dtype=torch.float64)
    return depth, image


K = intrinsics(6.0, 5.0, 2.3, 1.8)


@pytest.mark.parametrize("neighbors", [4, 8])
@pytest.mark.parametrize("dilation", [1, 2])
@pytest.mark.parametrize("alpha", [0.0, 5.0])
def test_depth_to_normal_gradcheck_small_all_pixels(neighbors, dilation, alpha):
    depth, image = _inputs(neighbors + dilation)
    depth.requires_grad_(True)

    def f(d):
        return depth_to_normal(d, K, image, alpha=alpha, neighbors=neighbors, dilation=dilation)

    assert gradcheck(f, (depth,))


def test_depth_to_normal_gradcheck_2x1x24x32():
    depth, image = _inputs(0, 2, 24, 32)
    depth.requires_grad_(True)
    Kb = intrinsics(30.0, 28.0, 15.2, 11.9)
    assert gradcheck(lambda d: depth_to_normal(d, Kb, image), (depth,), fast_mode=True)


def test_depth_to_normal_gradgradcheck():
    depth, image = _inputs(1, 1, 4, 5)
    depth.requires_grad_(True)
    for neighbors in (4, 8):
        f = lambda d, n=neighbors: depth_to_normal(d, K, image, neighbors=n)  # noqa: E731
        assert gradgradcheck(f, (depth,))


def _grazing_plane(h=5, w=6, cos_incidence=0.05):
    # Tilt the plane until the most oblique pixel sees it at the given cosine.
    Kg = intrinsics(6.0, 5.0, 2.3, 1.8)
    r = rays(Kg, h, w)
    best = None
    for tilt in torch.linspace(0, 1.55, 400, dtype=torch.float64):
        n = torch.stack([torch.sin(tilt), torch.zeros(()), -torch.cos(tilt)]).double()
        cos = -(torch.einsum("c,chw->hw", n, r)) / r.norm(dim=0)
        if bool((cos > cos_incidence).all()):
            best = n
    return plane_depth(best, -1.0, Kg, h, w), best, Kg


@pytest.mark.parametrize(
    "case", ["constant", "grazing", "tiny_weights"], ids=["constant", "grazing", "tiny_weights"]
)
def test_depth_to_normal_gradcheck_near_degenerate(case):
    depth, image = _inputs(2)
    Kc, alpha = K, 5.0
    if case == "constant":
        depth = torch.full_like(depth, 2.0)
    elif case == "grazing":
        depth, _, Kc = _grazing_plane()
    else:
        image = (torch.arange(30, dtype=torch.float64).view(1, 1, 5, 6) % 2).expand(1, 3, 5, 6)
        alpha = 200.0  # weights across the checkerboard ~ exp(-200)
    depth = depth.clone().requires_grad_(True)
    assert gradcheck(lambda d: depth_to_normal(d, Kc, image, alpha=alpha), (depth,))


@pytest.mark.parametrize("neighbors", [4, 8])
@pytest.mark.parametrize("detach", [False, True])
def test_normal_to_depth_gradcheck_depth_and_normals(neighbors, detach):
    depth, image = _inputs(3 + neighbors)
    normals = depth_to_normal(depth, K, image).detach()
    normals = normals + 0.05 * torch.randn(
        normals.shape, generator=torch.Generator().manual_seed(0), dtype=torch.float64
    )
    depth.requires_grad_(True)
    normals.requires_grad_(not detach)
    inputs = (depth,) if detach else (depth, normals)

    def f(d, n=normals):
        return normal_to_depth(d, n, K, image, neighbors=neighbors, detach_normals=detach)

    assert gradcheck(f, inputs)


def test_normal_to_depth_gradcheck_composed_with_depth_to_normal():
    depth, image = _inputs(5, 1, 6, 7)
    depth.requires_grad_(True)
    f = lambda d: normal_to_depth(d, depth_to_normal(d, K, image), K, image)  # noqa: E731
    assert gradcheck(f, (depth,))
    depth24, image24 = _inputs(6, 2, 24, 32)
    depth24.requires_grad_(True)
    K24 = intrinsics(30.0, 28.0, 15.2, 11.9)
    g = lambda d: normal_to_depth(d, depth_to_normal(d, K24, image24), K24, image24)  # noqa: E731
    assert gradcheck(g, (depth24,), fast_mode=True)


def test_normal_to_depth_gradcheck_grazing_and_tiny_weights():
    depth, n, Kg = _grazing_plane()
    normals = n.view(1, 3, 1, 1).expand(1, 3, 5, 6).clone().requires_grad_(True)
    depth = depth.clone().requires_grad_(True)
    assert gradcheck(lambda d, nn: normal_to_depth(d, nn, Kg, max_ratio=10.0), (depth, normals))
    image = (torch.arange(30, dtype=torch.float64).view(1, 1, 5, 6) % 2).expand(1, 3, 5, 6)
    assert gradcheck(
        lambda d, nn: normal_to_depth(d, nn, Kg, image, alpha=200.0, max_ratio=10.0),
        (depth, normals),
    )


@pytest.mark.parametrize("kernel_size", [3, 5])
def test_plane_fit_gradcheck(kernel_size):
    depth, image = _inputs(7)
    depth.requires_grad_(True)
    f = lambda d: plane_fit_normal(d, K, image, kernel_size=kernel_size, alpha=2.0)  # noqa: E731
    assert gradcheck(f, (depth,))


OPS = {
    "depth_to_normal": lambda d, k, im: depth_to_normal(d, k, im),
    "normal_to_depth": lambda d, k, im: normal_to_depth(d, depth_to_normal(d, k, im), k, im),
    "plane_fit_normal": lambda d, k, im: plane_fit_normal(d, k, im),
}


@pytest.mark.parametrize("op", sorted(OPS))
@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16, torch.float32, torch.float64])
@pytest.mark.parametrize("case", ["random", "constant", "grazing", "tiny_weights"])
def test_gradients_finite(op, dtype, case):
    depth, image = _inputs(8, 2, 8, 10)
    Kc, alpha_image = intrinsics(9.0, 8.0, 4.6, 3.4), image
    if case == "constant":
        depth = torch.full_like(depth, 3.0)
    elif case == "grazing":
        d, _, Kc = _grazing_plane(8, 10, 0.03)
        depth = d.expand(2, 1, 8, 10)
    elif case == "tiny_weights":
        alpha_image = (torch.arange(80, dtype=torch.float64).view(1, 1, 8, 10) % 2).expand(2, 3, 8, 10)
    depth = depth.to(dtype).clone().requires_grad_(True)
    out = OPS[op](depth, Kc.to(dtype), alpha_image.to(dtype))
    assert out.dtype == dtype
    assert bool(torch.isfinite(out).all())
    (out.float() * torch.linspace(-1, 1, out.numel()).view(out.shape)).sum().backward()
    assert depth.grad is not None
    assert depth.grad.dtype == dtype
    assert bool(torch.isfinite(depth.grad).all())
    assert bool((depth.grad != 0).any())


def test_flat_plane_normal_gradient_matches_closed_form():
    # Fronto-parallel plane D = d0, pixel (3, 3) on the optical axis, 4 neighbors: raising
    # the right neighbor by e gives the slope dz/dX = e * fx / (2 d0), so the camera-facing
    # normal (slope, 0, -1) / |.| has dN_x/de = fx / (2 d0) and the left neighbor the negative.
    fx, fy, d0 = 10.0, 13.0, 2.0
    Kf = intrinsics(fx, fy, 3.0, 3.0)
    depth = torch.full((1, 1, 7, 7), d0, dtype=torch.float64, requires_grad=True)
    n = depth_to_normal(depth, Kf, neighbors=4)
    (grad,) = torch.autograd.grad(n[0, 0, 3, 3], depth)
    assert grad[0, 0, 3, 4].item() == pytest.approx(fx / (2 * d0), rel=1e-12)
    assert grad[0, 0, 3, 2].item() == pytest.approx(-fx / (2 * d0), rel=1e-12)
    # N_x at the center does not depend on the center depth or the vertical neighbors.
    assert grad[0, 0, 3, 3].item() == pytest.approx(0.0, abs=1e-12)
    assert grad[0, 0, 2, 3].item() == pytest.approx(0.0, abs=1e-12)
