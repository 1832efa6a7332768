import pytest
import torch
from helpers import intrinsics, plane_depth, rays, textured_plane_view, unit
from kornia.geometry.depth import warp_frame_depth
from torch.autograd import gradcheck

from depthnormal import InverseWarp, inverse_warp, pose_vec_to_matrix

K = intrinsics(40.0, 44.0, 11.3, 7.6)
H, W = 16, 24


def coordinate_image(h=H, w=W, dtype=torch.float64):
    """A source image whose channels are its own pixel coordinates (u, v, 1)."""
    v, u = torch.meshgrid(torch.arange(h, dtype=dtype), torch.arange(w, dtype=dtype), indexing="ij")
    return torch.stack([u, v, torch.ones_like(u)])[None]


def homography_coords(normal, offset, pose, K_t, K_s, h, w):
    """Source pixel of every target pixel for the plane {n . X = offset}: exact, by rays."""
    r = rays(K_t, h, w)
    depth = offset / torch.einsum("c,chw->hw", normal, r)
    X = depth * r
    Xs = torch.einsum("ij,jhw->ihw", pose[:3, :3], X) + pose[:3, 3].view(3, 1, 1)
    u = K_s[0, 0] * Xs[0] / Xs[2] + K_s[0, 2]
    v = K_s[1, 1] * Xs[1] / Xs[2] + K_s[1, 2]
    return u, v, Xs[2]


def test_identity_pose_reproduces_the_source():
    g = torch.Generator().manual_seed(0)
    source = torch.rand(2, 3, H, W, generator=g, dtype=torch.float64)
    depth = torch.rand(2, 1, H, W, generator=g, dtype=torch.float64) * 5 + 0.5
    warped, valid = inverse_warp(source, depth, torch.eye(4, dtype=torch.float64).expand(2, 4, 4), K)
    assert bool(valid.all())
    assert torch.allclose(warped, source, atol=1e-10)


@pytest.mark.parametrize("vec", [[0.3, -0.1, 0.2, 0.02, -0.05, 0.03], [-0.5, 0.2, -0.4, -0.04, 0.06, -0.02]])
@pytest.mark.parametrize("rotation", ["euler", "axis_angle"])
def test_plane_warp_is_the_homography(vec, rotation):
    # Bilinear sampling of an image that is linear in (u, v) is exact, so the warped
    # coordinate image must equal the analytic source coordinates wherever valid.
    n, offset = unit([0.2, -0.3, -1.0]), -4.0
    pose = pose_vec_to_matrix(torch.tensor([vec], dtype=torch.float64), rotation)[0]
    K_s = intrinsics(38.0, 47.0, 12.1, 6.9)
    depth = plane_depth(n, offset, K, H, W)
    warped, valid = inverse_warp(coordinate_image(), depth, pose[None], K, source_intrinsics=K_s)
    u, v, z = homography_coords(n, offset, pose, K, K_s, H, W)
    expected_valid = (z > 1e-3) & (u >= 0) & (u <= W - 1) & (v >= 0) & (v <= H - 1)
    assert torch.equal(valid[0, 0], expected_valid)
    assert 0.2 < float(valid.double().mean()) < 1.0  # part of the view leaves the source image
    assert torch.allclose(warped[0, 0][expected_valid], u[expected_valid], atol=1e-9)
    assert torch.allclose(warped[0, 1][expected_valid], v[expected_valid], atol=1e-9)
    assert bool((warped[:, :, ~expected_valid] == 0).all())


def test_textured_plane_reproduces_the_target_view():
    # A texture fixed to the plane, rendered in both views; warping the source with the true
    # depth and pose reproduces the target up to bilinear interpolation error.
    n, offset = unit([0.1, -0.2, -1.0]), -5.0
    pose = pose_vec_to_matrix(
        torch.tensor([[0.2, 0.05, -0.3, 0.01, 0.03, -0.02]], dtype=torch.float64), "euler"
    )

    Kr = intrinsics(70.0, 70.0, 31.5, 23.5)
    target, depth_t = textured_plane_view(torch.eye(4, dtype=torch.float64), Kr, 48, 64, n, offset)
    source, _ = textured_plane_view(pose[0], Kr, 48, 64, n, offset)
    warped, valid = inverse_warp(source, depth_t, pose, Kr)
    err = (warped - target).abs()[valid]
    assert float(valid.double().mean()) > 0.7
    assert float(err.max()) < 2e-3


def test_valid_is_false_behind_the_camera_and_in_holes():
    depth = torch.full((1, 1, H, W), 8.0, dtype=torch.float64)
    depth[..., :4, :] = 3.0  # these points end up behind the source camera
    depth[..., 10, 5] = 0.0
    depth[..., 11, 6] = -1.0
    depth[..., 12, 7] = float("nan")
    pose = torch.eye(4, dtype=torch.float64)
    pose[2, 3] = -5.0  # source camera 5 units in front of the target camera
    with pytest.raises(ValueError, match="valid="):
        inverse_warp(coordinate_image(), depth, pose[None], K)
    measured = depth.isfinite() & (depth > 0)
    warped, valid = inverse_warp(coordinate_image(), depth, pose[None], K, valid=measured)
    depth = torch.where(measured, depth, 0.0)
    # Expected, from the definition: X_s = X_t + (0, 0, -5), projected with K.
    X = depth[0, 0] * rays(K, H, W)
    zs = X[2] - 5.0
    u = K[0, 0] * X[0] / zs + K[0, 2]
    v = K[1, 1] * X[1] / zs + K[1, 2]
    ok = (depth[0, 0] > 0) & (zs > 1e-3) & (u >= 0) & (u <= W - 1) & (v >= 0) & (v <= H - 1)
    assert torch.equal(valid[0, 0], ok)
    assert 0 < int(ok.sum()) < H * W - 4 * W - 2  # some points in front still leave the view
    assert bool(torch.isfinite(warped).all())


def test_agrees_with_kornia_warp_frame_depth_where_valid():
    g = torch.Generator().manual_seed(1)
    source = torch.rand(2, 3, H, W, generator=g, dtype=torch.float64)
    depth = torch.rand(2, 1, H, W, generator=g, dtype=torch.float64) * 3 + 2
    pose = pose_vec_to_matrix(
        torch.tensor([[0.1, 0.0, 0.05, 0.0, 0.02, 0.0]] * 2, dtype=torch.float64), "euler"
    )
    ours, valid = inverse_warp(source, depth, pose, K)
    theirs = warp_frame_depth(source, depth, pose, K.expand(2, 3, 3))
    assert float(valid.double().mean()) > 0.5
    assert torch.allclose(ours * valid, theirs * valid, atol=1e-10)


def test_gradcheck_depth_pose_vector_and_image():
    g = torch.Generator().manual_seed(2)
    h, w = 6, 8
    Ks = intrinsics(9.0, 8.0, 3.4, 2.6)
    source = torch.rand(1, 2, h, w, generator=g, dtype=torch.float64, requires_grad=True)
    depth = (torch.rand(1, 1, h, w, generator=g, dtype=torch.float64) * 2 + 2).requires_grad_(True)
    vec = torch.tensor([[0.05, -0.03, 0.02, 0.01, 0.02, -0.01]], dtype=torch.float64, requires_grad=True)

    def f(s, d, p):
        warped, _ = inverse_warp(s, d, pose_vec_to_matrix(p, "euler"), Ks)
        return warped

    assert gradcheck(f, (source, depth, vec))


def test_no_nan_gradients_when_everything_is_invalid():
    source = torch.rand(1, 3, H, W, dtype=torch.float64, requires_grad=True)
    depth = torch.full((1, 1, H, W), 2.0, dtype=torch.float64, requires_grad=True)
    vec = torch.tensor([[0.0, 0.0, -10.0, 0.0, 0.0, 0.0]], dtype=torch.float64, requires_grad=True)
    warped, valid = inverse_warp(source, depth, pose_vec_to_matrix(vec, "euler"), K)
    assert not bool(valid.any())
    warped.sum().backward()
    for t in (source, depth, vec):
        assert bool(torch.isfinite(t.grad).all())


def test_half_precision_and_module():
    source = torch.rand(1, 3, H, W).to(torch.bfloat16)
    depth = torch.full((1, 1, H, W), 2.0).to(torch.bfloat16)
    warped, valid = InverseWarp()(source, depth, torch.eye(4)[None], K.float())
    assert warped.dtype == torch.bfloat16
    assert bool(valid.all())
    assert torch.allclose(warped.float(), source.float(), atol=1e-2)


@pytest.mark.parametrize(
    ("kwargs", "error", "name"),
    [
        ({"source": torch.rand(2, 3, H, W)}, ValueError, "source"),
        ({"depth": torch.ones(1, 2, H, W)}, ValueError, "depth"),
        ({"depth": torch.full((1, 1, H, W), float("nan"))}, ValueError, "depth"),
        ({"pose": torch.eye(4)[None] * 2}, ValueError, "pose"),
        ({"pose": torch.eye(4).expand(2, 4, 4)}, ValueError, "pose"),
        ({"pose": torch.eye(3)[None]}, ValueError, "pose"),
        ({"intrinsics": torch.zeros(3, 3)}, ValueError, "intrinsics"),
        ({"source_intrinsics": torch.zeros(3, 3)}, ValueError, "source_intrinsics"),
        ({"padding_mode": "wrap"}, ValueError, "padding_mode"),
        ({"source": torch.rand(1, 3, H, W, dtype=torch.float64).long()}, TypeError, "source"),
    ],
)
def test_bad_inputs(kwargs, error, name):
    args = {
        "source": torch.rand(1, 3, H, W),
        "depth": torch.ones(1, 1, H, W),
        "pose": torch.eye(4)[None],
        "intrinsics": K.float(),
    }
    args.update(kwargs)
    source, depth, pose, intr = (args.pop(k) for k in ("source", "depth", "pose", "intrinsics"))
    with pytest.raises(error, match=name):
        inverse_warp(source, depth, pose, intr, **args)
