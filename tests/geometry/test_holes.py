"""Depth with holes: one rule for every geometry op (a ``valid`` mask; holes are never read)."""

import pytest
import torch
import torch.nn.functional as F
from helpers import angle_deg, intrinsics, motorcycle, plane_depth, unit
from torch.autograd import gradcheck

from depthnormal import depth_to_normal, inverse_warp, normal_to_depth, plane_fit_normal

K = intrinsics(30.0, 28.0, 8.3, 6.1)
H, W = 12, 16


def textured(seed, h=H, w=W):
    g = torch.Generator().manual_seed(seed)
    depth = 2.0 + torch.rand(1, 1, h, w, generator=g, dtype=torch.float64)
    image = torch.rand(1, 3, h, w, generator=g, dtype=torch.float64)
    return depth, image


def normals_of(depth, image=None):
    return depth_to_normal(depth, K, image, alpha=4.0)


def round_trip(depth, image, valid):
    """The d-n chain on depth with holes: normals where defined, then the refined depth there."""
    normals, defined = depth_to_normal(depth, K, image, valid=valid, alpha=4.0)
    return normal_to_depth(depth, normals, K, image, valid=defined, alpha=4.0)


OPS = {
    "depth_to_normal": lambda d, img, valid: depth_to_normal(d, K, img, valid=valid, alpha=4.0),
    "normal_to_depth": round_trip,
    "plane_fit_normal": lambda d, img, valid: plane_fit_normal(d, K, img, valid=valid, alpha=4.0),
}


@pytest.mark.parametrize("op", OPS)
@pytest.mark.parametrize("side", ["right", "bottom"])
def test_a_hole_along_the_border_is_the_outside_of_the_image(op, side):
    # Holes drop out like the outside of the image: a hole-filled last column (row)
    # gives, everywhere else, exactly the result on the image without it.
    depth, image = textured(1)
    valid = torch.ones_like(depth, dtype=torch.bool)
    keep = (slice(None), slice(None), slice(None), slice(0, W - 1))
    if side == "bottom":
        keep = (slice(None), slice(None), slice(0, H - 1), slice(None))
    valid[keep] = False
    valid = ~valid
    holey = torch.where(valid, depth, torch.tensor(float("nan"), dtype=torch.float64))
    values, out_valid = OPS[op](holey, image, valid)
    cropped, cropped_valid = OPS[op](depth[keep].contiguous(), image[keep].contiguous(), valid[keep])
    assert torch.equal(out_valid[keep], cropped_valid)
    torch.testing.assert_close(values[keep], cropped, rtol=1e-12, atol=1e-12)
    assert not bool(out_valid[~valid].any())
    assert bool((values.transpose(0, 1)[:, ~valid[:, 0]] == 0).all())


@pytest.mark.parametrize("op", OPS)
def test_hole_values_are_never_read_and_gradients_stay_finite(op):
    depth, image = textured(2)
    g = torch.Generator().manual_seed(3)
    valid = torch.rand(depth.shape, generator=g) > 0.2
    results = []
    for fill in (0.0, -5.0, float("nan"), float("inf")):
        d = torch.where(valid, depth, torch.tensor(fill, dtype=torch.float64)).requires_grad_(True)
        values, out_valid = OPS[op](d, image, valid)
        values.square().sum().backward()
        assert bool(torch.isfinite(values).all())
        assert bool(torch.isfinite(d.grad).all())
        assert bool((d.grad[~valid] == 0).all())
        results.append((values.detach(), out_valid, d.grad))
    for values, out_valid, grad in results[1:]:
        assert torch.equal(values, results[0][0])
        assert torch.equal(out_valid, results[0][1])
        assert torch.equal(grad, results[0][2])
    assert 0 < int(results[0][1].sum()) < valid.numel()


@pytest.mark.parametrize("op", OPS)
def test_gradcheck_with_holes(op):
    depth, image = textured(4, 5, 6)
    valid = torch.ones_like(depth, dtype=torch.bool)
    valid[..., 2, 3] = False
    valid[..., 0, 0] = False
    holey = torch.where(valid, depth, 0.0).requires_grad_(True)
    assert gradcheck(lambda d: OPS[op](d, image, valid)[0], (holey,))


def test_normals_of_a_plane_with_holes_are_exact():
    n = unit([0.3, -0.2, -1.0])
    depth = plane_depth(n, -4.0, K, H, W)
    g = torch.Generator().manual_seed(5)
    valid = torch.rand(depth.shape, generator=g) > 0.3
    _, image = textured(6)
    for neighbors in (4, 8):
        normals, defined = depth_to_normal(
            torch.where(valid, depth, 0.0), K, image, valid=valid, neighbors=neighbors
        )
        assert int(defined.sum()) > 0.5 * int(valid.sum())
        err = (normals - n.view(1, 3, 1, 1)).norm(dim=1, keepdim=True)[defined]
        assert float(err.max()) < 1e-12
        fitted, fit_defined = plane_fit_normal(torch.where(valid, depth, 0.0), K, valid=valid)
        err = (fitted - n.view(1, 3, 1, 1)).norm(dim=1, keepdim=True)[fit_defined]
        assert float(err.max()) < 1e-9


def test_warp_marks_holes_invalid_and_ignores_their_values():
    depth, image = textured(7)
    valid = torch.rand(depth.shape, generator=torch.Generator().manual_seed(8)) > 0.25
    pose = torch.eye(4, dtype=torch.float64)
    pose[0, 3] = 0.05
    full = inverse_warp(image, depth, pose, K)
    holey = inverse_warp(image, torch.where(valid, depth, float("nan")), pose, K, valid=valid)
    assert torch.equal(holey.valid, full.valid & valid)
    assert torch.equal(holey.warped, full.warped * valid)


def test_holes_need_a_bool_mask_and_valid_pixels_must_be_positive():
    depth, _ = textured(9)
    holey = depth.clone()
    holey[..., 3, 3] = 0.0
    with pytest.raises(ValueError, match=r"depth must be strictly positive.*valid=depth > 0"):
        depth_to_normal(holey, K)
    with pytest.raises(ValueError, match=r"depth must be finite.*fill_invalid_depth"):
        plane_fit_normal(torch.where(holey > 0, holey, float("nan")), K)
    with pytest.raises(TypeError, match="valid must be a bool tensor"):
        depth_to_normal(holey, K, valid=(holey > 0).double())
    with pytest.raises(ValueError, match="depth must be finite and positive where valid is true, got 1"):
        normal_to_depth(holey, normals_of(depth), K, valid=torch.ones_like(holey, dtype=torch.bool))
    with pytest.raises(ValueError, match="valid must have shape"):
        inverse_warp(
            torch.rand(1, 3, H, W, dtype=torch.float64),
            holey,
            torch.eye(4, dtype=torch.float64),
            K,
            valid=(holey > 0)[..., 1:],
        )
    normals = normals_of(depth)
    normals[..., 5, 5] = float("nan")
    with pytest.raises(ValueError, match="normals must be finite where valid"):
        normal_to_depth(depth, normals, K, valid=depth > 0)


@pytest.fixture(scope="module")
def middlebury_with_holes():
    image, filled, valid, K_m = motorcycle(step=2)
    return image, torch.where(valid, filled, 0.0), filled, valid, K_m


def test_middlebury_with_its_holes_left_in(middlebury_with_holes):
    # The sample's invalid pixels (14 %) stay holes (depth 0, no fill). Measured: d-n
    # normals within a median 0.05 deg of the plane fit on the valid pixels; a normal is
    # defined at 98 % (d-n) and 99 % (plane fit) of the measured pixels.
    _image, holey, filled, valid, K_m = middlebury_with_holes
    assert 0.05 < 1 - float(valid.double().mean()) < 0.5  # the sample has real holes
    ours, ours_valid = depth_to_normal(holey, K_m, valid=valid, alpha=0.0)
    fitted, fit_valid = plane_fit_normal(holey, K_m, valid=valid, alpha=0.0)
    both = ours_valid & fit_valid
    assert float(both.sum()) > 0.95 * float(valid.sum())
    between = angle_deg(ours, fitted)[:, None][both]
    assert float(between.median()) < 0.1
    assert bool(torch.isfinite(ours).all())
    assert bool(torch.isfinite(fitted).all())
    # Away from the holes (whole 3x3 neighborhood measured) nothing changes against the filled map.
    clear = F.avg_pool2d(valid.double(), 3, 1, 1) > 0.999
    reference = depth_to_normal(filled, K_m, alpha=0.0)
    assert float(angle_deg(ours, reference)[:, None][clear].max()) < 1e-9
    refined, refined_valid = normal_to_depth(holey, ours, K_m, valid=ours_valid, alpha=0.0)
    rel = ((refined - holey).abs() / holey.clamp_min(1e-6))[refined_valid]
    assert float(rel.median()) < 1e-3
    assert bool(torch.isfinite(refined).all())
    assert bool((refined[~refined_valid] == 0).all())
