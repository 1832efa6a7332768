import pytest
import torch
from helpers import intrinsics, plane_depth, unit

from depthnormal import depth_to_normal, normal_to_depth, plane_fit_normal

K64 = intrinsics(12.0, 10.0, 4.4, 3.1)


def scene(dtype):
    g = torch.Generator().manual_seed(0)
    depth = plane_depth(unit([0.2, -0.3, -1.0]), -3.0, K64, 8, 10).expand(2, 1, 8, 10)
    depth = depth * (1 + 0.05 * torch.rand(2, 1, 8, 10, generator=g, dtype=torch.float64))
    image = torch.rand(2, 3, 8, 10, generator=g, dtype=torch.float64)
    return depth.to(dtype), K64.to(dtype), image.to(dtype)


OPS = {
    "depth_to_normal": lambda d, k, im: depth_to_normal(d, k, im),
    "normal_to_depth": lambda d, k, im: normal_to_depth(d, depth_to_normal(d, k, im), k, im),
    "plane_fit_normal": lambda d, k, im: plane_fit_normal(d, k, im),
}

# Half types round the *inputs*; the ops then compute in float32. Tolerances reflect the
# input rounding (bfloat16 has 8 mantissa bits) amplified by the depth differences.
TOLERANCE = {torch.float16: 2e-2, torch.bfloat16: 2.5e-1, torch.float32: 1e-5, torch.float64: 0.0}


@pytest.mark.parametrize("op", sorted(OPS))
@pytest.mark.parametrize("dtype", list(TOLERANCE), ids=str)
def test_every_dtype_returns_its_dtype_and_close_values(op, dtype):
    reference = OPS[op](*scene(torch.float64))
    d, k, im = scene(dtype)
    out = OPS[op](d, k, im)
    assert out.dtype == dtype
    # Compare against float64 on the same rounded inputs: isolates the op's own precision.
    same_inputs = OPS[op](d.double(), k.double(), im.double())
    own_tol = {
        torch.float16: 2e-3,
        torch.bfloat16: 1e-2,
        torch.float32: 1e-5,
        torch.float64: 1e-12,
    }[dtype]
    assert (out.double() - same_inputs).abs().max() <= own_tol
    assert (out.double() - reference).abs().max() <= max(TOLERANCE[dtype], 1e-12) * (
        reference.abs().max() if op == "normal_to_depth" else 1
    )


def test_mixed_intrinsics_dtype_follows_depth():
    d, _, im = scene(torch.float32)
    out = depth_to_normal(d, K64, im)  # float64 intrinsics, float32 depth
    assert out.dtype == torch.float32


# --- torch.compile(fullgraph=True) ---------------------------------------------------------------
# "aot_eager" traces forward and backward through AOTAutograd with fullgraph=True (any graph
# break fails) in seconds; inductor code generation is exercised for the headline layer here
# and for every op in the slow suite.


@pytest.mark.parametrize("op", sorted(OPS))
def test_compile_fullgraph_traces_forward_and_backward(op):
    torch._dynamo.reset()
    d, k, im = scene(torch.float32)
    compiled = torch.compile(OPS[op], fullgraph=True, backend="aot_eager")
    d1 = d.clone().requires_grad_(True)
    d2 = d.clone().requires_grad_(True)
    eager, traced = OPS[op](d1, k, im), compiled(d2, k, im)
    assert torch.allclose(eager, traced, atol=1e-6)
    weights = torch.linspace(-1, 1, eager.numel()).view(eager.shape)
    (eager * weights).sum().backward()
    (traced * weights).sum().backward()
    assert torch.allclose(d1.grad, d2.grad, atol=1e-5)


def test_compiled_normal_to_depth_is_finite_where_pixels_have_no_candidate():
    # Rough depth: some pixels keep no candidate (every depth ratio out of range), whose
    # weights must come out exactly 0, not 0 * inf, in the compiled form of the weights too.
    torch._dynamo.reset()
    g = torch.Generator().manual_seed(2)
    depth = 1 + 9 * torch.rand(2, 1, 24, 32, generator=g)
    image = torch.rand(2, 3, 24, 32, generator=g)
    k = torch.tensor([[240.0, 0.0, 15.5], [0.0, 245.0, 11.5], [0.0, 0.0, 1.0]])
    normals = depth_to_normal(depth, k, image).detach()
    _, weights = normal_to_depth(depth, normals, k, image, return_weights=True)
    assert bool((weights.sum(dim=1) == 0).any())  # the case under test occurs
    compiled = torch.compile(normal_to_depth, fullgraph=True, backend="aot_eager")
    d1, d2 = depth.clone().requires_grad_(True), depth.clone().requires_grad_(True)
    eager, traced = normal_to_depth(d1, normals, k, image), compiled(d2, normals, k, image)
    assert bool(torch.isfinite(traced).all())
    torch.testing.assert_close(traced, eager)
    eager.sum().backward()
    traced.sum().backward()
    assert bool(torch.isfinite(d2.grad).all())
    torch.testing.assert_close(d2.grad, d1.grad)


def _inductor_matches_eager(op):
    torch._dynamo.reset()
    d, k, im = scene(torch.float32)
    compiled = torch.compile(OPS[op], fullgraph=True)
    d1 = d.clone().requires_grad_(True)
    d2 = d.clone().requires_grad_(True)
    eager, fused = OPS[op](d1, k, im), compiled(d2, k, im)
    assert torch.allclose(eager, fused, atol=1e-5)
    weights = torch.linspace(-1, 1, eager.numel()).view(eager.shape)
    (eager * weights).sum().backward()
    (fused * weights).sum().backward()
    assert torch.allclose(d1.grad, d2.grad, rtol=1e-4, atol=1e-4)


def test_inductor_depth_to_normal_matches_eager():
    _inductor_matches_eager("depth_to_normal")


@pytest.mark.slow
@pytest.mark.parametrize("op", ["normal_to_depth", "plane_fit_normal"])
def test_inductor_matches_eager_slow(op):
    _inductor_matches_eager(op)


@pytest.mark.parametrize("op", sorted(OPS))
def test_batched_intrinsics_agree_with_broadcast(op):
    d, k, im = scene(torch.float64)
    broadcast = OPS[op](d, k, im)
    assert torch.equal(OPS[op](d, k.expand(2, 3, 3), im), broadcast)
    assert torch.equal(OPS[op](d, k[None], im), broadcast)
