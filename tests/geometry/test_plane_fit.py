import pytest
import torch
from helpers import angle_deg, intrinsics, plane_depth, step_scene, unit
from hypothesis import given
from hypothesis import strategies as st
from strategies import plane_scenes

from depthnormal import PlaneFitNormal, plane_fit_normal


@given(scene=plane_scenes(), kernel_size=st.sampled_from([3, 5]), alpha=st.sampled_from([0.0, 8.0]))
def test_planes_exact(scene, kernel_size, alpha):
    out = plane_fit_normal(scene.depth, scene.K, scene.image, kernel_size=kernel_size, alpha=alpha)
    assert (out - scene.normals).abs().max() < 1e-9
    out32 = plane_fit_normal(
        scene.depth.float(),
        scene.K.float(),
        scene.image.float(),
        kernel_size=kernel_size,
        alpha=alpha,
    )
    assert (out32.double() - scene.normals).abs().max() < 1e-4


def test_edge_aware_weights_keep_each_side_on_its_plane():
    # Squared residuals: a point across a 2 m step at 4 cm pixel spacing outweighs its
    # exp(-alpha * 0.8) weight unless alpha is large (alpha = 10 is not enough here).
    depth, image, K, truth, edge = step_scene()
    assert float(angle_deg(plane_fit_normal(depth, K, image, alpha=10.0), truth).max()) > 20.0
    aware = angle_deg(plane_fit_normal(depth, K, image, alpha=30.0), truth)
    blind = angle_deg(plane_fit_normal(depth, K, image, alpha=0.0), truth)
    assert float(aware.max()) < 3.0
    assert float(blind[..., edge - 1 : edge + 1].min()) > 20.0


def test_isotropic_window_has_finite_gradient_where_eigh_fails():
    # A fronto-parallel plane with a square window has a repeated larger eigenvalue:
    # torch.linalg.eigh's eigenvector backward divides by zero there.
    K = intrinsics(10.0, 10.0, 2.0, 2.0)
    depth = torch.full((1, 1, 5, 5), 2.0, dtype=torch.float64, requires_grad=True)
    plane_fit_normal(depth, K)[:, 0].sum().backward()
    assert bool(torch.isfinite(depth.grad).all())


def test_collinear_window_falls_back_to_the_reversed_ray():
    # With a huge alpha and every neighbor a different color, each window holds the
    # center point alone (weights underflow), which determines no plane.
    K = intrinsics(10.0, 10.0, 2.0, 2.0)
    depth = torch.full((1, 1, 4, 4), 2.0, dtype=torch.float64)
    image = torch.arange(16, dtype=torch.float64).view(1, 1, 4, 4) / 15
    out = plane_fit_normal(depth, K, image, alpha=1e5)
    from helpers import rays

    r = rays(K, 4, 4)[None]
    assert torch.allclose(out, -r / r.norm(dim=1, keepdim=True))


def test_module_matches_function():
    K = intrinsics(20.0, 30.0, 4.0, 3.0)
    depth = plane_depth(unit([0.1, 0.2, -1.0]), -2.0, K, 6, 7)
    assert torch.equal(PlaneFitNormal(5, 3.0)(depth, K), plane_fit_normal(depth, K, kernel_size=5, alpha=3.0))


@pytest.mark.parametrize("bad", [1, 2, 4])
def test_kernel_size_must_be_odd_and_at_least_3(bad):
    with pytest.raises(ValueError, match="kernel_size"):
        plane_fit_normal(torch.ones(1, 1, 5, 5), torch.eye(3), kernel_size=bad)
