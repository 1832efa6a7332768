import pytest
import torch
import torch.nn.functional as F
from helpers import intrinsics, rays

from depthnormal import back_project, pixel_rays, project, scale_intrinsics
from depthnormal.geometry import intrinsics_parameters


def test_pixel_rays_match_inverse_intrinsics():
    K = intrinsics(31.0, 27.0, 5.3, 2.2)
    got = pixel_rays(K, 6, 9)
    Kinv = torch.linalg.inv(K)
    v, u = torch.meshgrid(torch.arange(6.0), torch.arange(9.0), indexing="ij")
    pix = torch.stack([u, v, torch.ones_like(u)]).double().reshape(3, -1)
    assert torch.allclose(got[0], (Kinv @ pix).reshape(3, 6, 9), atol=1e-14)
    assert torch.allclose(got[0], rays(K, 6, 9))


def test_back_project_then_project_returns_pixel_centers():
    g = torch.Generator().manual_seed(0)
    Ks = torch.stack([intrinsics(31.0, 27.0, 5.3, 2.2), intrinsics(50.0, 40.0, 1.0, 7.0)])
    depth = torch.rand(2, 1, 6, 9, generator=g, dtype=torch.float64) * 10 + 0.1
    points = back_project(depth, Ks)
    assert torch.equal(points[:, 2:], depth)
    pixels = project(points, Ks)
    v, u = torch.meshgrid(torch.arange(6.0), torch.arange(9.0), indexing="ij")
    expected = torch.stack([u, v]).double().expand(2, 2, 6, 9)
    assert torch.allclose(pixels, expected, atol=1e-12)


def test_project_keeps_points_behind_the_camera_finite():
    K = intrinsics(10.0, 10.0, 2.0, 2.0)
    pts = torch.tensor([[[1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]]], dtype=torch.float64)
    assert bool(torch.isfinite(project(pts, K)).all())


@pytest.mark.parametrize("factor", [2.0, 4.0])
@pytest.mark.parametrize("mode", ["bilinear", "area"])
def test_scale_intrinsics_matches_align_corners_false_resampling(factor, mode):
    # The ray coordinates x(u) = (u - cx) / fx are linear in u, and linear maps survive
    # bilinear / area downsampling exactly, so the downsampled ray image must equal the rays
    # of the rescaled intrinsics at every output pixel.
    h, w = 16, 24
    K = intrinsics(31.0, 27.0, 10.3, 6.2)
    r = rays(K, h, w)[None, :2]
    kwargs = {"align_corners": False} if mode == "bilinear" else {}
    small = F.interpolate(r, scale_factor=1 / factor, mode=mode, **kwargs)
    K_small = scale_intrinsics(K, factor)
    expected = rays(K_small, h // int(factor), w // int(factor))[None, :2]
    assert torch.allclose(small, expected, atol=1e-12)


def test_scale_intrinsics_non_integer_resize_interior_exact():
    h, w, h2, w2 = 75, 248, 32, 104
    K = intrinsics(721.5 / 5, 721.5 / 5, 121.0, 34.7)
    r = rays(K, h, w)[None, :2]
    small = F.interpolate(r, size=(h2, w2), mode="bilinear", align_corners=False)
    K_small = scale_intrinsics(K, (h / h2, w / w2))
    expected = rays(K_small, h2, w2)[None, :2]
    assert torch.allclose(small[..., 1:-1, 1:-1], expected[..., 1:-1, 1:-1], atol=1e-10)


def test_scale_intrinsics_batched_and_round_trip():
    Ks = torch.stack([intrinsics(31.0, 27.0, 5.3, 2.2), intrinsics(50.0, 40.0, 1.0, 7.0)])
    back = scale_intrinsics(scale_intrinsics(Ks, (2.0, 3.0)), (0.5, 1 / 3))
    assert torch.allclose(back, Ks, atol=1e-12)
    fx, fy, cx, cy = intrinsics_parameters(scale_intrinsics(Ks, (2.0, 4.0)))
    assert torch.allclose(fx.flatten(), Ks[:, 0, 0] / 4)
    assert torch.allclose(fy.flatten(), Ks[:, 1, 1] / 2)
    assert torch.allclose(cx.flatten(), (Ks[:, 0, 2] + 0.5) / 4 - 0.5)
    assert torch.allclose(cy.flatten(), (Ks[:, 1, 2] + 0.5) / 2 - 0.5)
