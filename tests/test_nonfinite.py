"""Non-finite input is an error naming the argument; options out of range fail before any work."""

import pytest
import torch

import depthnormal as dn
from depthnormal import losses, metrics

H, W = 8, 10
K = torch.tensor([[20.0, 0.0, 4.5], [0.0, 20.0, 3.5], [0.0, 0.0, 1.0]])


def maps():
    g = torch.Generator().manual_seed(0)
    return {
        "depth": 1.0 + torch.rand(2, 1, H, W, generator=g),
        "image": torch.rand(2, 3, H, W, generator=g),
        "normals": torch.tensor([0.0, 0.0, -1.0]).view(1, 3, 1, 1).expand(2, 3, H, W).clone(),
        "mask": torch.rand(2, 1, H, W, generator=g),
        "vec": 0.01 * torch.rand(2, 6, generator=g),
        "other image": torch.rand(2, 3, H, W, generator=g),
        "other depth": 1.0 + torch.rand(2, 1, H, W, generator=g),
        "other normals": torch.tensor([0.0, 0.6, -0.8]).view(1, 3, 1, 1).expand(2, 3, H, W).clone(),
    }


# (call, the tensor argument made non-finite, the name the error must use)
CASES = [
    (lambda a: dn.depth_to_normal(a["depth"], K, a["image"]), "image", "image"),
    (lambda a: dn.normal_to_depth(a["depth"], a["normals"], K, a["image"]), "image", "image"),
    (lambda a: dn.normal_to_depth(a["depth"], a["normals"], K), "normals", "normals"),
    (lambda a: dn.plane_fit_normal(a["depth"], K, a["image"]), "image", "image"),
    (lambda a: dn.inverse_warp(a["image"], a["depth"], torch.eye(4).expand(2, 4, 4), K), "image", "source"),
    (lambda a: dn.inverse_warp(a["image"], a["depth"], torch.eye(4).expand(2, 4, 4), K), "depth", "depth"),
    (lambda a: dn.pose_vec_to_matrix(a["vec"], "euler"), "vec", "vec"),
    (lambda a: losses.photometric_loss(a["image"], a["image"].flip(-1)), "image", "prediction"),
    (lambda a: losses.photometric_loss(a["other image"], a["image"]), "image", "target"),
    (lambda a: losses.photometric_loss(a["image"], a["image"], weight=a["mask"]), "mask", "weight"),
    (lambda a: losses.smoothness_loss(a["depth"], a["image"]), "image", "image"),
    (lambda a: losses.smoothness_loss(a["depth"]), "depth", "values"),
    (lambda a: losses.gradient_matching_loss(a["image"], a["image"].flip(-1)), "image", "prediction"),
    (lambda a: losses.gradient_matching_loss(a["image"], a["image"], valid=a["mask"]), "mask", "valid"),
    (lambda a: losses.explainability_loss(a["mask"], from_logits=True), "mask", "mask"),
    (lambda a: metrics.depth_metrics(a["depth"], a["depth"].flip(-1)), "depth", "prediction"),
    (lambda a: metrics.depth_metrics(a["other depth"], a["depth"]), "depth", "ground_truth"),
    (lambda a: metrics.normal_metrics(a["normals"], a["normals"].flip(-1)), "normals", "prediction"),
    (lambda a: metrics.normal_metrics(a["other normals"], a["normals"]), "normals", "ground_truth"),
]


@pytest.mark.parametrize("bad", [float("nan"), float("inf")], ids=["nan", "inf"])
@pytest.mark.parametrize(
    ("call", "argument", "name"), CASES, ids=[f"{i}-{c[2]}" for i, c in enumerate(CASES)]
)
def test_non_finite_input_is_a_value_error_naming_the_argument(call, argument, name, bad):
    args = maps()
    call(args)  # finite: fine
    args[argument].view(-1)[3] = bad
    with pytest.raises(ValueError, match=rf"^{name} must be finite"):
        call(args)


def test_the_objective_refuses_non_finite_logits_and_images():
    a = maps()
    depths = [a["depth"][:1]]
    sources = a["image"][:1, None].expand(1, 2, 3, H, W).clone()
    poses = torch.eye(4).expand(1, 2, 4, 4)
    logits = [torch.zeros(1, 2, H, W)]
    loss = losses.DepthNormalLoss()
    loss(a["image"][:1], sources, depths, poses, K, logits)
    logits[0][0, 1, 2, 2] = float("nan")
    with pytest.raises(ValueError, match="finite"):
        loss(a["image"][:1], sources, depths, poses, K, logits)
    target = a["image"][:1].clone()
    target[0, 0, 0, 0] = float("inf")
    with pytest.raises(ValueError, match=r"^target must be finite"):
        loss(target, sources, depths, poses, K)


def test_metrics_refuse_what_they_would_otherwise_drop_or_score():
    gt = 1.0 + torch.rand(1, 1, H, W)
    with pytest.raises(ValueError, match="prediction must be positive"):
        metrics.depth_metrics(torch.zeros(1, 1, H, W), gt)  # was NaN
    with pytest.raises(ValueError, match="prediction must be positive"):
        metrics.depth_metrics(-gt, gt, median_scaling=False)  # was a finite score
    # Non-positive values outside the evaluated pixels do not matter.
    prediction = gt.clone()
    prediction[0, 0, 0, 0] = 0.0
    gt_with_hole = gt.clone()
    gt_with_hole[0, 0, 0, 0] = 0.0
    assert float(metrics.depth_metrics(prediction, gt_with_hole)["abs_rel"]) < 1e-12
    normals = maps()["normals"][:1]
    broken = normals.clone()
    broken[..., 2, 3] = 0.0
    with pytest.raises(ValueError, match="zero-length"):
        metrics.normal_metrics(broken, normals)  # was a perfect score over the other pixels
    # A zero-length ground-truth normal means "no ground truth" and is left out.
    assert float(metrics.normal_metrics(normals, broken)["mean"]) == 0.0


OPTIONS = [
    (lambda: dn.DepthToNormal(neighbors=6), "neighbors"),
    (lambda: dn.DepthToNormal(dilation=0), "dilation"),
    (lambda: dn.NormalToDepth(max_ratio=0.5), "max_ratio"),
    (lambda: dn.NormalToDepth(eps=-1.0), "eps"),
    (lambda: dn.NormalToDepth(eps=float("nan")), "eps"),
    (lambda: dn.PlaneFitNormal(kernel_size=4), "kernel_size"),
    (lambda: dn.InverseWarp(eps=-1e-3), "eps"),
    (lambda: dn.InverseWarp(padding_mode="wrap"), "padding_mode"),
    (lambda: losses.PhotometricLoss(ssim_weight=1.5), "ssim_weight"),
    (lambda: losses.PhotometricLoss(reduction="avg"), "reduction"),
    (lambda: losses.ExplainabilityLoss(reduction="avg"), "reduction"),
    (lambda: losses.GradientMatchingLoss(reduction="avg"), "reduction"),
    (lambda: losses.SmoothnessLoss(reduction="avg"), "reduction"),
    (lambda: losses.ObjectiveConfig(max_ratio=1.0), "max_ratio"),
    (lambda: losses.ObjectiveConfig(ssim_weight=-0.1), "ssim_weight"),
]


@pytest.mark.parametrize(("make", "name"), OPTIONS, ids=[n for _, n in OPTIONS])
def test_options_out_of_range_fail_at_construction(make, name):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        make()


def test_options_out_of_range_fail_at_the_call():
    a = maps()
    with pytest.raises(ValueError, match=r"^eps must"):
        dn.inverse_warp(a["image"], a["depth"], torch.eye(4).expand(2, 4, 4), K, eps=-1.0)
    with pytest.raises(ValueError, match=r"^max_ratio must"):
        dn.normal_to_depth(a["depth"], a["normals"], K, max_ratio=float("inf"))
    # A dilation that reaches past the map: a named error, not one from inside torch.
    flat = torch.ones(1, 1, 2, 8)
    with pytest.raises(ValueError, match=r"^depth must be at least 3x3 pixels for dilation=2"):
        dn.normal_to_depth(flat, maps()["normals"][:1, :, :2, :8], K, dilation=2)
    with pytest.raises(TypeError, match=r"^eps must be a number"):
        dn.inverse_warp(a["image"], a["depth"], torch.eye(4).expand(2, 4, 4), K, eps="small")
