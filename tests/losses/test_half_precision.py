"""The losses in float16 and bfloat16: float32 inside, the input dtype out, at real sizes."""

import pytest
import torch

from depthnormal import losses

# Relative tolerance: the rounding of the result to the input dtype (float16 has 11
# significant bits, bfloat16 8), with a margin.
TOLERANCE = {torch.float16: 2e-3, torch.bfloat16: 1e-2}

CASES = {
    "photometric": lambda a, b: losses.photometric_loss(a, b),
    "photometric + ssim": lambda a, b: losses.photometric_loss(a, b, ssim_weight=0.85),
    "explainability (logits)": lambda a, b: losses.explainability_loss(8 * a[:, :2] - 4, from_logits=True),
    "gradient matching": lambda a, b: losses.gradient_matching_loss(a, b),
    "smoothness, order 2, values near 4e4": lambda a, b: losses.smoothness_loss(4e4 * a[:, :1], order=2),
    "smoothness, order 1, edge-aware": lambda a, b: losses.smoothness_loss(b, a, order=1),
}


@pytest.mark.parametrize("size", [(128, 416), (256, 832)], ids=["paper size", "twice"])
@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16], ids=["float16", "bfloat16"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_half_inputs_give_the_float32_answer_in_their_own_dtype(case, dtype, size):
    g = torch.Generator().manual_seed(0)
    a = torch.rand(2, 3, *size, generator=g).to(dtype)
    b = torch.rand(2, 3, *size, generator=g).to(dtype)
    half = CASES[case](a, b)
    # The same (already rounded) inputs in float32: only the loss's own arithmetic differs.
    reference = CASES[case](a.float(), b.float())
    assert half.dtype == dtype
    assert bool(torch.isfinite(half))
    assert float(half) == pytest.approx(float(reference), rel=TOLERANCE[dtype])


@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16], ids=["float16", "bfloat16"])
def test_the_objective_in_half_precision_matches_float32(dtype):
    import depthnormal as dn

    g = torch.Generator().manual_seed(0)
    b, h, w = 4, 128, 416
    K = torch.tensor([[0.58 * w, 0.0, w / 2 - 0.5], [0.0, 1.92 * h, h / 2 - 0.5], [0.0, 0.0, 1.0]])
    target = torch.rand(b, 3, h, w, generator=g).to(dtype)
    sources = torch.rand(b, 2, 3, h, w, generator=g).to(dtype)
    depths = [(1 + 9 * torch.rand(b, 1, h // 2**s, w // 2**s, generator=g)).to(dtype) for s in range(4)]
    logits = [torch.randn(b, 2, h // 2**s, w // 2**s, generator=g).to(dtype) for s in range(4)]
    poses = dn.pose_vec_to_matrix(0.01 * torch.randn(b, 2, 6, generator=g), "euler")
    loss = losses.DepthNormalLoss()
    total, terms = loss(target, sources, depths, poses.to(dtype), K, logits)
    reference, reference_terms = loss(
        target.float(), sources.float(), [d.float() for d in depths], poses, K, [x.float() for x in logits]
    )
    assert total.dtype == dtype
    # Half poses are rigid only to their rounding, which the warp feels: a looser bound.
    assert float(total) == pytest.approx(float(reference), rel=5 * TOLERANCE[dtype])
    for name, value in terms.items():
        assert float(value) == pytest.approx(float(reference_terms[name]), rel=5 * TOLERANCE[dtype]), name


@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16], ids=["float16", "bfloat16"])
def test_a_half_precision_pose_is_rigid_to_its_rounding(dtype):
    import depthnormal as dn

    pose = dn.pose_vec_to_matrix(torch.tensor([[0.1, 0.0, 0.2, 0.3, -0.2, 0.1]]), "euler")
    assert dn.check_rigid(pose.to(dtype)).dtype == dtype
    with pytest.raises(ValueError, match="rigid"):
        dn.check_rigid(pose.to(dtype) * 1.1)
