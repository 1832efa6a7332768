import pytest
import torch
from helpers import intrinsics, plane_depth, rays, step_scene, unit
from hypothesis import given
from strategies import layer_options, plane_scenes

from depthnormal import NormalToDepth, depth_to_normal, normal_to_depth
from depthnormal.geometry import NEIGHBOR_OFFSETS


def _options(scene, options):
    if min(scene.depth.shape[-2:]) < 2 * options["dilation"]:
        options = {**options, "dilation": 1}
    image = scene.image if options["use_image"] else None
    kwargs = {k: options[k] for k in ("alpha", "neighbors", "dilation")}
    return image, kwargs


# --- planes are exact ---------------------------------------------------------------------------


@given(scene=plane_scenes(), options=layer_options)
def test_analytic_normals_return_the_plane_depth(scene, options):
    image, kwargs = _options(scene, options)
    # A generous ratio bound: the strategy allows steep planes whose neighbors differ a lot.
    out = normal_to_depth(scene.depth, scene.normals, scene.K, image, max_ratio=10.0, **kwargs)
    assert torch.allclose(out, scene.depth, rtol=1e-9, atol=0)


@given(scene=plane_scenes(), options=layer_options)
def test_round_trip_returns_the_plane_depth(scene, options):
    image, kwargs = _options(scene, options)
    normals = depth_to_normal(scene.depth, scene.K, image, **kwargs)
    out = normal_to_depth(scene.depth, normals, scene.K, image, max_ratio=10.0, **kwargs)
    assert torch.allclose(out, scene.depth, rtol=1e-9, atol=0)


@given(scene=plane_scenes(), options=layer_options)
def test_round_trip_float32(scene, options):
    image, kwargs = _options(scene, options)
    d32, K32 = scene.depth.float(), scene.K.float()
    img32 = None if image is None else image.float()
    normals = depth_to_normal(d32, K32, img32, **kwargs)
    out = normal_to_depth(d32, normals, K32, img32, max_ratio=10.0, **kwargs)
    assert out.dtype == torch.float32
    assert torch.allclose(out.double(), scene.depth, rtol=1e-4, atol=0)


def test_either_normal_orientation_gives_the_same_depth():
    K = intrinsics(40.0, 50.0, 4.0, 3.0)
    n = unit([0.2, 0.3, -0.9])
    depth = plane_depth(n, -3.0, K, 7, 9)
    noisy = depth * (1 + 0.01 * torch.rand(depth.shape, generator=torch.Generator().manual_seed(0)))
    normals = n.view(1, 3, 1, 1).expand(1, 3, 7, 9)
    assert torch.allclose(normal_to_depth(noisy, normals, K), normal_to_depth(noisy, -normals, K))


# --- validity -----------------------------------------------------------------------------------


def test_weights_renormalize_and_fallback_keeps_input_depth():
    K = intrinsics(20.0, 20.0, 3.0, 3.0)
    depth = torch.rand(1, 1, 7, 7, generator=torch.Generator().manual_seed(1), dtype=torch.float64) + 1
    # Normals perpendicular to every ray through the center column: |N . r(j)| tiny.
    r = rays(K, 7, 7)
    tangent = torch.linalg.cross(
        r, torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64).view(3, 1, 1).expand(3, 7, 7), dim=0
    )
    normals = (tangent / tangent.norm(dim=0))[None]
    out, weights = normal_to_depth(depth, normals, K, return_weights=True)
    fallback = weights.sum(1, keepdim=True) == 0
    assert bool(fallback.any())
    assert torch.equal(out[fallback], depth[fallback])
    sums = weights.sum(1)
    assert torch.allclose(sums[sums > 0], torch.ones_like(sums[sums > 0]))
    assert bool(torch.isfinite(out).all())


def test_ratio_bound_drops_far_candidates():
    # A steep plane: neighbors' planes predict depths far from their own -> dropped at 1.01.
    K = intrinsics(5.0, 5.0, 2.0, 2.0)
    n = unit([0.6, 0.0, -0.8])
    depth = plane_depth(n, -1.0, K, 5, 5)
    normals = n.view(1, 3, 1, 1).expand(1, 3, 5, 5)
    _, loose = normal_to_depth(depth, normals, K, max_ratio=10.0, return_weights=True)
    _, tight = normal_to_depth(depth, normals, K, max_ratio=1.01, return_weights=True)
    assert bool((loose > 0).sum() > (tight > 0).sum())
    horizontal = [i for i, (du, dv) in enumerate(NEIGHBOR_OFFSETS[8]) if du != 0]
    assert bool((tight[:, horizontal] == 0).all())


def test_border_candidates_outside_image_get_zero_weight():
    K = intrinsics(30.0, 30.0, 2.0, 2.0)
    depth = torch.full((1, 1, 5, 5), 2.0, dtype=torch.float64)
    normals = torch.tensor([0.0, 0.0, -1.0], dtype=torch.float64).view(1, 3, 1, 1).expand(1, 3, 5, 5)
    _, w = normal_to_depth(depth, normals, K, return_weights=True)
    right = NEIGHBOR_OFFSETS[8].index((1, 0))
    assert bool((w[0, right, :, -1] == 0).all())
    assert torch.allclose(w[0, :, 0, 0].sum(), torch.tensor(1.0, dtype=torch.float64))
    assert int((w[0, :, 0, 0] > 0).sum()) == 3  # right, down, down-right


# --- edge-awareness -----------------------------------------------------------------------------


@pytest.mark.parametrize("neighbors", [4, 8])
def test_edge_aware_depth_does_not_bleed_across_the_step(neighbors):
    depth, image, K, truth_normals, edge = step_scene()
    kwargs = {"neighbors": neighbors, "max_ratio": 3.0}
    aware = normal_to_depth(depth, truth_normals, K, image, alpha=10.0, **kwargs)
    blind = normal_to_depth(depth, truth_normals, K, image, alpha=0.0, **kwargs)
    rel_aware = ((aware - depth).abs() / depth)[..., edge - 1 : edge + 1]
    rel_blind = ((blind - depth).abs() / depth)[..., edge - 1 : edge + 1]
    assert float(rel_aware.max()) < 0.01
    assert float(rel_blind.min()) > 0.05


# --- invariances --------------------------------------------------------------------------------


@pytest.mark.parametrize("scale", [0.01, 7.0])
def test_scaling_depth_scales_output(scale):
    g = torch.Generator().manual_seed(3)
    depth = torch.rand(2, 1, 8, 9, generator=g, dtype=torch.float64) + 1
    image = torch.rand(2, 3, 8, 9, generator=g, dtype=torch.float64)
    K = intrinsics(12.0, 10.0, 4.0, 3.0)
    normals = depth_to_normal(depth, K, image)
    base = normal_to_depth(depth, normals, K, image)
    assert torch.allclose(normal_to_depth(depth * scale, normals, K, image), base * scale, rtol=1e-12)
    assert torch.allclose(
        normal_to_depth(depth * scale, depth_to_normal(depth * scale, K, image), K, image),
        base * scale,
        rtol=1e-12,
    )


@pytest.mark.parametrize("neighbors", [4, 8])
def test_horizontal_flip_equivariance(neighbors):
    # The candidate set is mirror-symmetric, so this holds for any depth and normals.
    g = torch.Generator().manual_seed(4)
    h, w = 8, 11
    depth = torch.rand(1, 1, h, w, generator=g, dtype=torch.float64) + 1
    image = torch.rand(1, 3, h, w, generator=g, dtype=torch.float64)
    normals = torch.randn(1, 3, h, w, generator=g, dtype=torch.float64)
    normals[:, 2] = -normals[:, 2].abs() - 1
    K = intrinsics(12.0, 10.0, 4.3, 3.0)
    K_flip = intrinsics(12.0, 10.0, w - 1 - 4.3, 3.0)
    sign = torch.tensor([-1.0, 1.0, 1.0], dtype=torch.float64).view(1, 3, 1, 1)
    base = normal_to_depth(depth, normals, K, image, neighbors=neighbors)
    flipped = normal_to_depth(
        depth.flip(-1), normals.flip(-1) * sign, K_flip, image.flip(-1), neighbors=neighbors
    )
    assert torch.allclose(flipped, base.flip(-1), rtol=1e-12)


# --- gradient paths -----------------------------------------------------------------------------


def test_gradient_reaches_depth_directly_and_through_normals():
    g = torch.Generator().manual_seed(5)
    K = intrinsics(12.0, 10.0, 4.0, 3.0)
    base = torch.rand(1, 1, 6, 7, generator=g, dtype=torch.float64) + 1
    grads = {}
    for detach in (False, True):
        depth = base.clone().requires_grad_(True)
        normals = depth_to_normal(depth, K)
        out = normal_to_depth(depth, normals, K, detach_normals=detach)
        (out * torch.arange(42, dtype=torch.float64).view(1, 1, 6, 7)).sum().backward()
        grads[detach] = depth.grad
    assert not torch.allclose(grads[False], grads[True])
    assert bool(torch.isfinite(grads[False]).all())


def test_module_matches_function():
    g = torch.Generator().manual_seed(6)
    depth = torch.rand(2, 1, 7, 9, generator=g) + 1
    image = torch.rand(2, 3, 7, 9, generator=g)
    K = intrinsics(20.0, 30.0, 4.0, 3.0, torch.float32)
    normals = depth_to_normal(depth, K, image)
    layer = NormalToDepth(alpha=5.0, neighbors=4, dilation=2, max_ratio=1.5)
    expected = normal_to_depth(depth, normals, K, image, alpha=5.0, neighbors=4, dilation=2, max_ratio=1.5)
    assert torch.equal(layer(depth, normals, K, image), expected)
    assert "max_ratio=1.5" in repr(layer)


@pytest.mark.parametrize("neighbors", [4, 8])
def test_without_an_image_the_weights_are_exactly_uniform(neighbors):
    # Each pixel's valid candidates share 1 / count exactly, in float64 too, and a guide
    # image without edges (constant) gives the same result at any alpha.
    g = torch.Generator().manual_seed(3)
    K = intrinsics(9.0, 8.0, 4.5, 3.5)
    depth = 1.0 + torch.rand(2, 1, 7, 9, generator=g, dtype=torch.float64)
    normals = depth_to_normal(depth, K)
    out, w = normal_to_depth(depth, normals, K, neighbors=neighbors, return_weights=True)
    assert w.dtype == torch.float64
    count = (w > 0).sum(1, keepdim=True)
    assert bool((count > 0).all())
    uniform = torch.where(w > 0, 1.0 / count.to(torch.float64), 0.0)
    assert torch.allclose(w, uniform, rtol=1e-15, atol=0)
    flat = torch.full((2, 3, 7, 9), 0.4, dtype=torch.float64)
    out_flat, w_flat = normal_to_depth(
        depth, normals, K, flat, alpha=50.0, neighbors=neighbors, return_weights=True
    )
    assert torch.equal(out, out_flat)
    assert torch.equal(w, w_flat)
