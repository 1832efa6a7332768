import pytest
import torch
from helpers import (
    angle_deg,
    intrinsics,
    paraboloid,
    plane_depth,
    sinusoid,
    sphere,
    step_scene,
    unit,
    view_intrinsics,
)
from hypothesis import given
from strategies import layer_options, plane_scenes

from depthnormal import DepthToNormal, depth_to_normal, plane_fit_normal


def _normals(scene, options, dtype=torch.float64):
    image = scene.image.to(dtype) if options["use_image"] else None
    return depth_to_normal(
        scene.depth.to(dtype),
        scene.K.to(dtype),
        image,
        alpha=options["alpha"],
        neighbors=options["neighbors"],
        dilation=options["dilation"],
    )


# --- planes are exact ---------------------------------------------------------------------------


@given(scene=plane_scenes(), options=layer_options)
def test_planes_exact_float64_every_pixel(scene, options):
    if min(scene.depth.shape[-2:]) < 2 * options["dilation"]:
        options = {**options, "dilation": 1}
    normals = _normals(scene, options)
    assert normals.dtype == torch.float64
    assert (normals - scene.normals).abs().max() < 1e-9


@given(scene=plane_scenes(), options=layer_options)
def test_planes_exact_float32_every_pixel(scene, options):
    if min(scene.depth.shape[-2:]) < 2 * options["dilation"]:
        options = {**options, "dilation": 1}
    normals = _normals(scene, options, torch.float32)
    assert normals.dtype == torch.float32
    assert (normals.double() - scene.normals).abs().max() < 1e-4


def test_plane_tiny_2x2_all_options():
    K = intrinsics(40.0, 55.0, 0.3, 1.4)
    n = unit([0.2, -0.5, -0.8])
    depth = plane_depth(n, -2.0, K, 2, 2)
    for neighbors in (4, 8):
        for image in (None, torch.rand(1, 1, 2, 2, dtype=torch.float64)):
            out = depth_to_normal(depth, K, image, neighbors=neighbors)
            assert torch.allclose(out, n.view(1, 3, 1, 1).expand(1, 3, 2, 2), atol=1e-12)


def test_fronto_parallel_faces_camera():
    K = intrinsics(100.0, 80.0, 10.0, 3.0)
    out = depth_to_normal(torch.full((1, 1, 5, 7), 2.5, dtype=torch.float64), K)
    expected = torch.tensor([0.0, 0.0, -1.0], dtype=torch.float64).view(1, 3, 1, 1)
    assert torch.allclose(out, expected.expand_as(out), atol=1e-15)


def test_faces_camera_and_unit_for_random_depth():
    # The expansion n . r = S < 0 holds for any positive depth, not only planes.
    g = torch.Generator().manual_seed(0)
    K = intrinsics(30.0, 40.0, 5.0, 4.0)
    depth = torch.rand(3, 1, 9, 11, generator=g, dtype=torch.float64) * 5 + 0.1
    image = torch.rand(3, 3, 9, 11, generator=g, dtype=torch.float64)
    from helpers import rays

    r = rays(K, 9, 11)[None]
    for neighbors in (4, 8):
        n = depth_to_normal(depth, K, image, alpha=30.0, neighbors=neighbors)
        assert torch.allclose(n.norm(dim=1), torch.ones(3, 9, 11, dtype=torch.float64))
        assert bool(((n * r).sum(1) < 0).all())


def test_batch_intrinsics_match_broadcast_and_per_sample():
    g = torch.Generator().manual_seed(1)
    depth = torch.rand(3, 1, 6, 8, generator=g, dtype=torch.float64) + 1
    image = torch.rand(3, 3, 6, 8, generator=g, dtype=torch.float64)
    K = intrinsics(50.0, 45.0, 3.0, 2.0)
    broadcast = depth_to_normal(depth, K, image)
    batched = depth_to_normal(depth, K.expand(3, 3, 3), image)
    assert torch.equal(broadcast, batched)
    Ks = torch.stack([intrinsics(50.0 + 10 * i, 45.0, 3.0 + i, 2.0) for i in range(3)])
    together = depth_to_normal(depth, Ks, image)
    for i in range(3):
        alone = depth_to_normal(depth[i : i + 1], Ks[i], image[i : i + 1])
        assert torch.allclose(together[i : i + 1], alone, atol=1e-14)


# --- curved surfaces: against the analytic normal and the plane-fit reference ------------------

SURFACES = {"sphere": sphere, "paraboloid": paraboloid, "sinusoid": sinusoid}


@pytest.mark.parametrize("name", sorted(SURFACES))
@pytest.mark.parametrize("neighbors", [4, 8])
def test_curved_surface_error_small_and_shrinks_with_resolution(name, neighbors):
    errors = []
    for scale in (1, 2, 4):
        h, w = 12 * scale, 16 * scale
        K = view_intrinsics(h, w)
        depth, truth = SURFACES[name](K, h, w)
        err = angle_deg(depth_to_normal(depth, K, neighbors=neighbors), truth)
        errors.append(float(err.mean()))
    assert errors[0] < 3.0
    # Interior error is O(h^2), border error O(h): the mean must fall clearly.
    assert errors[1] < 0.6 * errors[0]
    assert errors[2] < 0.6 * errors[1]


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_curved_surface_agrees_with_plane_fit(name):
    h, w = 48, 64
    K = view_intrinsics(h, w)
    depth, truth = SURFACES[name](K, h, w)
    ours = depth_to_normal(depth, K)
    reference = plane_fit_normal(depth, K)
    between = angle_deg(ours, reference)
    # Measured (float64): median 0.0006-0.0027 deg, interior max 0.001-0.12 deg; border pixels
    # are one-sided for both methods and differ by up to 1.9 deg (sphere corners).
    assert float(between.median()) < 0.01
    assert float(between[..., 1:-1, 1:-1].max()) < 0.3
    assert float(between.max()) < 3.0
    # Both estimate the same truth to a similar accuracy.
    assert float(angle_deg(ours, truth).median()) < 0.05
    assert float(angle_deg(reference, truth).median()) < 0.05


# --- edge-awareness -----------------------------------------------------------------------------


@pytest.mark.parametrize("neighbors", [4, 8])
def test_edge_aware_normals_stay_on_their_plane_up_to_the_edge(neighbors):
    depth, image, K, truth, edge = step_scene()
    aware = angle_deg(depth_to_normal(depth, K, image, alpha=10.0, neighbors=neighbors), truth)
    blind = angle_deg(depth_to_normal(depth, K, image, alpha=0.0, neighbors=neighbors), truth)
    near_edge = aware[..., edge - 1 : edge + 1]
    assert float(near_edge.max()) < 3.0
    assert float(aware.max()) < 3.0
    assert float(blind[..., edge - 1 : edge + 1].min()) > 20.0


# --- invariances --------------------------------------------------------------------------------


@pytest.mark.parametrize("neighbors", [4, 8])
@pytest.mark.parametrize("scale", [0.01, 3.0, 1000.0])
def test_depth_scale_invariance(neighbors, scale):
    g = torch.Generator().manual_seed(2)
    depth = torch.rand(2, 1, 9, 13, generator=g, dtype=torch.float64) + 0.5
    image = torch.rand(2, 3, 9, 13, generator=g, dtype=torch.float64)
    K = intrinsics(30.0, 25.0, 6.2, 3.9)
    base = depth_to_normal(depth, K, image, neighbors=neighbors)
    scaled = depth_to_normal(depth * scale, K, image, neighbors=neighbors)
    assert torch.allclose(base, scaled, atol=1e-12)


def _flip_x(x):
    return torch.flip(x, dims=[-1])


def test_horizontal_flip_negates_x_four_neighbors_random_depth():
    # The quadrant pairs map onto themselves under a mirror, so this is exact for any depth.
    g = torch.Generator().manual_seed(4)
    h, w = 9, 13
    depth = torch.rand(2, 1, h, w, generator=g, dtype=torch.float64) + 0.5
    image = torch.rand(2, 3, h, w, generator=g, dtype=torch.float64)
    K = intrinsics(30.0, 25.0, 4.2, 3.9)
    K_flip = intrinsics(30.0, 25.0, w - 1 - 4.2, 3.9)
    base = depth_to_normal(depth, K, image, neighbors=4)
    flipped = depth_to_normal(_flip_x(depth), K_flip, _flip_x(image), neighbors=4)
    expected = _flip_x(base) * torch.tensor([-1.0, 1.0, 1.0], dtype=torch.float64).view(1, 3, 1, 1)
    assert torch.allclose(flipped, expected, atol=1e-12)


def test_point_reflection_negates_x_and_y_eight_neighbors_random_depth():
    # The paper's pairs (down, right) <-> (up, left) map onto each other under a 180 degree
    # rotation of the image, so that symmetry is exact for any depth.
    g = torch.Generator().manual_seed(5)
    h, w = 9, 13
    depth = torch.rand(2, 1, h, w, generator=g, dtype=torch.float64) + 0.5
    image = torch.rand(2, 3, h, w, generator=g, dtype=torch.float64)
    K = intrinsics(30.0, 25.0, 4.2, 3.9)
    K_rot = intrinsics(30.0, 25.0, w - 1 - 4.2, h - 1 - 3.9)
    base = depth_to_normal(depth, K, image, neighbors=8)
    rot = depth_to_normal(depth.flip(-1, -2), K_rot, image.flip(-1, -2), neighbors=8)
    sign = torch.tensor([-1.0, -1.0, 1.0], dtype=torch.float64).view(1, 3, 1, 1)
    # Corners use one fallback pair each, and top-right <-> bottom-left swap under rotation.
    assert torch.allclose(rot, base.flip(-1, -2) * sign, atol=1e-12)


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_horizontal_flip_negates_x_eight_neighbors_smooth_surface(name):
    # The paper's axis pairs are not mirror-symmetric ((down, right) mirrors to (down, left)),
    # so on curved surfaces the mirror holds to the discretisation error; on planes it is exact.
    h, w = 48, 64
    K = view_intrinsics(h, w)
    depth, _ = SURFACES[name](K, h, w)
    K_flip = K.clone()
    K_flip[0, 2] = w - 1 - K[0, 2]
    base = depth_to_normal(depth, K)
    flipped = depth_to_normal(_flip_x(depth), K_flip)
    expected = _flip_x(base) * torch.tensor([-1.0, 1.0, 1.0], dtype=torch.float64).view(1, 3, 1, 1)
    assert float(angle_deg(flipped, expected).median()) < 0.1


@given(scene=plane_scenes(min_size=3))
def test_horizontal_flip_exact_on_planes(scene):
    w = scene.depth.shape[-1]
    K_flip = scene.K.clone()
    K_flip[0, 2] = w - 1 - scene.K[0, 2]
    base = depth_to_normal(scene.depth, scene.K, scene.image)
    flipped = depth_to_normal(_flip_x(scene.depth), K_flip, _flip_x(scene.image))
    sign = torch.tensor([-1.0, 1.0, 1.0], dtype=torch.float64).view(1, 3, 1, 1)
    assert torch.allclose(flipped, _flip_x(base) * sign, atol=1e-9)


# --- module -------------------------------------------------------------------------------------


def test_module_matches_function():
    g = torch.Generator().manual_seed(6)
    depth = torch.rand(2, 1, 7, 9, generator=g) + 1
    image = torch.rand(2, 3, 7, 9, generator=g)
    K = intrinsics(20.0, 30.0, 4.0, 3.0, torch.float32)
    layer = DepthToNormal(alpha=5.0, neighbors=4, dilation=2)
    assert torch.equal(
        layer(depth, K, image),
        depth_to_normal(depth, K, image, alpha=5.0, neighbors=4, dilation=2),
    )
    assert "neighbors=4" in repr(layer)


@pytest.mark.parametrize("neighbors", [4, 8])
def test_a_guide_without_edges_gives_the_normals_without_an_image(neighbors):
    # Uniform weights: a constant image's edge weights are all 1, at any alpha.
    g = torch.Generator().manual_seed(4)
    K = torch.tensor([[9.0, 0.0, 4.5], [0.0, 8.0, 3.5], [0.0, 0.0, 1.0]], dtype=torch.float64)
    depth = (1.0 + torch.rand(2, 1, 7, 9, generator=g, dtype=torch.float64)).requires_grad_(True)
    flat = torch.full((2, 3, 7, 9), 0.7, dtype=torch.float64)
    plain = depth_to_normal(depth, K, neighbors=neighbors)
    guided = depth_to_normal(depth, K, flat, alpha=80.0, neighbors=neighbors)
    assert plain.dtype == torch.float64
    assert torch.equal(plain, guided)
    (grad_plain,) = torch.autograd.grad(plain.sum(), depth)
    (grad_guided,) = torch.autograd.grad(guided.sum(), depth)
    assert torch.equal(grad_plain, grad_guided)
