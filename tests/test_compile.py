"""``torch.compile(fullgraph=True)`` traces the warp and the whole objective, forward and backward."""

import pytest
import torch
import torch.nn.functional as F

import depthnormal as dn
from depthnormal.losses import DepthNormalLoss, ObjectiveConfig

K = torch.tensor([[20.0, 0.0, 15.5], [0.0, 20.0, 11.5], [0.0, 0.0, 1.0]], dtype=torch.float64)


def inputs():
    g = torch.Generator().manual_seed(0)
    depth = 1 + torch.rand(2, 1, 24, 32, generator=g, dtype=torch.float64)
    pose = dn.pose_vec_to_matrix(0.01 * torch.randn(2, 6, generator=g, dtype=torch.float64), "euler")
    target = torch.rand(2, 3, 24, 32, generator=g, dtype=torch.float64)
    sources = torch.rand(2, 2, 3, 24, 32, generator=g, dtype=torch.float64)
    logits = [torch.randn(2, 2, 24 // 2**s, 32 // 2**s, generator=g, dtype=torch.float64) for s in (0, 1)]
    return depth, pose, target, sources, logits


def test_inverse_warp_traces_as_one_graph_with_its_gradient():
    depth, pose, target, _, _ = inputs()
    compiled = torch.compile(dn.inverse_warp, fullgraph=True, backend="aot_eager")
    d1, d2 = depth.clone().requires_grad_(), depth.clone().requires_grad_()
    eager, traced = dn.inverse_warp(target, d1, pose, K), compiled(target, d2, pose, K)
    torch.testing.assert_close(traced.warped, eager.warped)
    assert torch.equal(traced.valid, eager.valid)
    eager.warped.sum().backward()
    traced.warped.sum().backward()
    torch.testing.assert_close(d2.grad, d1.grad)


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"automask": True},
        {"min_reprojection": True, "automask": True},
        {"automask": True, "match_exposure": True},
    ],
    ids=["paper", "automask", "minimum + automask", "automask + matched exposure"],
)
def test_the_objective_traces_as_one_graph_with_its_gradient(options):
    depth, pose, target, sources, logits = inputs()
    loss = DepthNormalLoss(ObjectiveConfig(ssim_weight=0.85, **options))
    compiled = torch.compile(loss, fullgraph=True, backend="aot_eager")
    poses = pose[:, None].expand(2, 2, 4, 4)
    results = []
    for fn in (loss, compiled):
        d = depth.clone().requires_grad_()
        total, terms = fn(target, sources, [d, F.avg_pool2d(d, 2)], poses, K, logits)
        total.backward()
        results.append((total, terms, d.grad))
    (t1, terms1, g1), (t2, terms2, g2) = results
    torch.testing.assert_close(t2, t1)
    for name in terms1:
        torch.testing.assert_close(terms2[name], terms1[name])
    torch.testing.assert_close(g2, g1)
