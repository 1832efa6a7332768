import dataclasses

import pytest
import torch
import torch.nn.functional as F
from helpers import intrinsics, textured_plane_view

from depthnormal import pose_vec_to_matrix
from depthnormal.losses import TERMS, DepthNormalLoss, ObjectiveConfig

H, W = 24, 32
K = intrinsics(30.0, 30.0, 15.5, 11.5)


def scene():
    """A textured plane seen from a target camera and two sources moved left and right."""
    poses = pose_vec_to_matrix(
        torch.tensor(
            [[0.25, 0.0, 0.05, 0.0, 0.01, 0.0], [-0.25, 0.02, -0.05, 0.0, -0.01, 0.0]], dtype=torch.float64
        ),
        "euler",
    )
    target, depth = textured_plane_view(torch.eye(4, dtype=torch.float64), K, H, W)
    sources = torch.stack([textured_plane_view(p, K, H, W)[0] for p in poses], dim=1)
    # Three color channels with different mixes of the texture.
    target = torch.cat([target, 1 - target, 0.5 * target + 0.25], dim=1)
    sources = torch.cat([sources, 1 - sources, 0.5 * sources + 0.25], dim=2)
    return target, sources, depth, poses[None]


def pyramid(depth, levels=2):
    return [depth if lv == 0 else F.avg_pool2d(depth, 2**lv) for lv in range(levels)]


def evaluate(config, perturb=True, logits=True):
    target, sources, depth, poses = scene()
    g = torch.Generator().manual_seed(0)
    noisy = depth * (1 + 0.05 * torch.rand(depth.shape, generator=g, dtype=torch.float64))
    depths = pyramid(noisy if perturb else depth)
    masks = None
    if logits:
        masks = [torch.randn(1, 2, *d.shape[-2:], generator=g, dtype=torch.float64) for d in depths]
    return DepthNormalLoss(config)(target, sources, depths, poses, K, masks)


def test_total_is_the_sum_of_the_terms_and_finite():
    total, terms = evaluate(ObjectiveConfig())
    assert set(terms) == set(TERMS)
    assert torch.isclose(total, sum(terms.values()))
    assert all(bool(torch.isfinite(v)) and float(v) > 0 for v in terms.values())


SWITCHES = {
    "smoothness_alpha=0": ({"smoothness_alpha": 0.0}, {"smoothness", "normal_smoothness"}),
    "layer_alpha=0": ({"layer_alpha": 0.0}, {"photometric", "smoothness", "gradient", "normal_smoothness"}),
    "normal_smoothness=False": ({"normal_smoothness": False}, {"normal_smoothness"}),
    "depth_normal=False": (
        {"depth_normal": False},
        {"photometric", "smoothness", "gradient", "normal_smoothness"},
    ),
}


@pytest.mark.parametrize("switch", sorted(SWITCHES))
def test_each_ablation_switch_changes_exactly_its_terms(switch):
    change, changed = SWITCHES[switch]
    _, base = evaluate(ObjectiveConfig())
    _, ablated = evaluate(dataclasses.replace(ObjectiveConfig(), **change))
    for name in TERMS:
        if name in changed:
            assert not torch.equal(base[name], ablated[name]), name
        else:
            assert torch.equal(base[name], ablated[name]), name


def test_switched_off_terms_are_zero():
    _, terms = evaluate(ObjectiveConfig(depth_normal=False))
    assert terms["gradient"] == 0
    assert terms["normal_smoothness"] == 0
    _, terms = evaluate(ObjectiveConfig(normal_smoothness=False))
    assert terms["normal_smoothness"] == 0
    _, terms = evaluate(ObjectiveConfig(), logits=False)
    assert terms["explainability"] == 0


def test_true_depth_beats_a_wrong_depth():
    cfg = ObjectiveConfig(smoothness_weight=0.0)
    target, sources, depth, poses = scene()
    loss = DepthNormalLoss(cfg)
    right, _ = loss(target, sources, pyramid(depth), poses, K)
    wrong, _ = loss(target, sources, pyramid(depth * 1.3), poses, K)
    assert right < 0.3 * wrong


@pytest.mark.parametrize("depth_normal", [True, False])
def test_optimizing_a_free_depth_map_lowers_the_loss(depth_normal):
    # Start 22 % too far, with per-pixel noise so that no term starts at its minimum.
    target, sources, depth, poses = scene()
    g = torch.Generator().manual_seed(0)
    init = float(depth.mean().log()) + 0.2 + 0.03 * torch.randn(depth.shape, generator=g, dtype=torch.float64)
    log_depth = init.clone().requires_grad_(True)
    loss_fn = DepthNormalLoss(ObjectiveConfig(depth_normal=depth_normal))
    optimizer = torch.optim.Adam([log_depth], lr=0.01)
    history = []
    for _ in range(30):
        optimizer.zero_grad()
        total, terms = loss_fn(target, sources, pyramid(log_depth.exp()), poses, K)
        total.backward()
        assert bool(torch.isfinite(log_depth.grad).all())
        optimizer.step()
        history.append((total.item(), terms["photometric"].item()))
    assert history[-1][0] < 0.7 * history[0][0]
    assert history[-1][1] < history[0][1]
    if not depth_normal:  # the photometric baseline also moves the depth towards the truth
        err_before = ((init.exp() - depth).abs() / depth).mean()
        err_after = ((log_depth.detach().exp() - depth).abs() / depth).mean()
        assert err_after < 0.9 * err_before


def test_gradients_reach_depths_poses_and_masks():
    target, sources, depth, _poses = scene()
    d = depth.clone().requires_grad_(True)
    vec = torch.tensor(
        [[[0.25, 0.0, 0.05, 0.0, 0.01, 0.0], [-0.25, 0.02, -0.05, 0.0, -0.01, 0.0]]], dtype=torch.float64
    )
    vec.requires_grad_(True)
    logits = [torch.zeros(1, 2, H, W, dtype=torch.float64, requires_grad=True)]
    total, _ = DepthNormalLoss()(target, sources, [d], pose_vec_to_matrix(vec, "euler"), K, logits)
    total.backward()
    for t in (d, vec, logits[0]):
        assert t.grad is not None
        assert bool(torch.isfinite(t.grad).all())
        assert bool((t.grad != 0).any())


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"sources": torch.rand(1, 2, 3, H, W + 1)}, "sources"),
        ({"poses": torch.eye(4).expand(1, 3, 4, 4)}, "poses"),
        ({"depths": []}, "depths"),
        ({"depths": [torch.ones(2, 1, H, W)]}, r"depths\[0\]"),
        (
            {"explainability_logits": [torch.zeros(1, 2, H, W), torch.zeros(1, 2, H, W)]},
            "explainability_logits",
        ),
        ({"explainability_logits": [torch.zeros(1, 1, H, W)]}, r"explainability_logits\[0\]"),
    ],
)
def test_bad_inputs(kwargs, name):
    args = {
        "target": torch.rand(1, 3, H, W),
        "sources": torch.rand(1, 2, 3, H, W),
        "depths": [torch.ones(1, 1, H, W)],
        "poses": torch.eye(4).expand(1, 2, 4, 4),
        "intrinsics": K.float(),
        "explainability_logits": None,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        DepthNormalLoss()(**args)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"layer_alpha": -1.0}, "layer_alpha"),
        ({"smoothness_order": 3}, "smoothness_order"),
        ({"normal_weight": -1}, "normal_weight"),
    ],
)
def test_bad_config(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ObjectiveConfig(**kwargs)


def test_normalized_smoothness_ignores_the_scale_of_the_map():
    # Disparity smoothness of order 2 is linear in the disparity, so without the
    # normalization doubling the depth halves the term; with it, the term is unchanged.
    target, sources, depth, poses = scene()
    g = torch.Generator().manual_seed(1)
    bumpy = depth * (1 + 0.1 * torch.rand(depth.shape, generator=g, dtype=torch.float64))
    for normalize, expected_ratio in ((False, 0.5), (True, 1.0)):
        loss = DepthNormalLoss(ObjectiveConfig(depth_normal=False, normalize_smoothness=normalize))
        _, near = loss(target, sources, pyramid(bumpy), poses, K)
        _, far = loss(target, sources, pyramid(2 * bumpy), poses, K)
        ratio = far["smoothness"] / near["smoothness"]
        assert torch.isclose(ratio, torch.tensor(expected_ratio, dtype=torch.float64), rtol=1e-9), normalize


def test_mask_invalid_averages_over_the_warp_valid_pixels_only():
    from depthnormal import inverse_warp
    from depthnormal.losses import photometric_loss

    target, sources, depth, poses = scene()
    config = ObjectiveConfig(depth_normal=False, smoothness_weight=0.0)
    invalid_somewhere = False
    expected = {True: 0.0, False: 0.0}
    for s in range(2):
        warped, valid = inverse_warp(sources[:, s], depth, poses[:, s], K)
        invalid_somewhere |= bool((~valid).any())
        expected[True] += float(photometric_loss(warped, target, valid=valid))
        # Unmasked, the zeros the warp leaves outside the source image count in full.
        expected[False] += float((warped - target).abs().mean())
    assert invalid_somewhere
    for mask in (True, False):
        _, terms = DepthNormalLoss(dataclasses.replace(config, mask_invalid=mask))(
            target, sources, [depth], poses, K
        )
        assert abs(float(terms["photometric"]) - expected[mask]) < 1e-12, mask
    assert expected[False] > 2 * expected[True]


def test_baseline_smoothness_is_zhou_et_al_second_order_with_mixed_terms():
    from losses.test_losses import sfmlearner_second_order

    target, sources, depth, poses = scene()
    g = torch.Generator().manual_seed(2)
    depths = pyramid(depth * (1 + 0.1 * torch.rand(depth.shape, generator=g, dtype=torch.float64)), levels=3)
    config = ObjectiveConfig(depth_normal=False, smoothness_alpha=0.0)
    _, terms = DepthNormalLoss(config)(target, sources, depths, poses, K)
    # SfMLearner: the weight halves at each coarser scale, on disparity.
    expected = sum(0.5 / 2**lv * sfmlearner_second_order((1 / d).numpy()) for lv, d in enumerate(depths))
    assert float(terms["smoothness"]) == pytest.approx(expected, rel=1e-12)
    _, plain = DepthNormalLoss(dataclasses.replace(config, smoothness_mixed=False))(
        target, sources, depths, poses, K
    )
    assert float(plain["smoothness"]) < 0.9 * expected


@pytest.mark.parametrize("depth_normal", [False, True], ids=["Eq. 7", "Eq. 9"])
def test_photometric_and_gradient_terms_are_sums_of_per_source_means(depth_normal):
    """A literal loop over scales and source views, with per-view masks and valid pixels."""
    from depthnormal import depth_to_normal, inverse_warp, normal_to_depth, scale_intrinsics
    from depthnormal.losses import gradient_matching_loss, photometric_loss

    target, sources, depth, poses = scene()
    g = torch.Generator().manual_seed(3)
    # Batch 2; the two views see different parts of the target, so their valid counts differ.
    target, depth = target.expand(2, -1, -1, -1), depth.expand(2, -1, -1, -1)
    sources, poses = sources.expand(2, -1, -1, -1, -1), poses.expand(2, -1, -1, -1)
    depths = [d * (1 + 0.05 * torch.rand(d.shape, generator=g, dtype=d.dtype)) for d in pyramid(depth, 3)]
    logits = [torch.randn(2, 2, *d.shape[-2:], generator=g, dtype=torch.float64) for d in depths]
    config = ObjectiveConfig(depth_normal=depth_normal, ssim_weight=0.85, smoothness_weight=0.0)
    _, terms = DepthNormalLoss(config)(target, sources, depths, poses, K, logits)
    photometric = gradient = 0.0
    for d, lg in zip(depths, logits, strict=True):
        size = d.shape[-2:]
        image = F.interpolate(target, size=size, mode="area") if size != target.shape[-2:] else target
        k = scale_intrinsics(K, (H / size[0], W / size[1]))
        if depth_normal:
            d = normal_to_depth(d, depth_to_normal(d, k, image, alpha=config.layer_alpha), k, image,
                                alpha=config.layer_alpha, max_ratio=config.max_ratio)  # fmt: skip
        for s in range(2):
            source = sources[:, s]
            source = F.interpolate(source, size=size, mode="area") if size != source.shape[-2:] else source
            warped, valid = inverse_warp(source, d, poses[:, s], k)
            mask = torch.sigmoid(lg[:, s : s + 1])
            photometric += float(photometric_loss(warped, image, weight=mask, valid=valid, ssim_weight=0.85))
            if depth_normal:
                gradient += config.lambda_g * float(
                    gradient_matching_loss(warped, image, weight=mask, valid=valid)
                )
    assert float(terms["photometric"]) == pytest.approx(photometric, rel=1e-12)
    assert float(terms["gradient"]) == pytest.approx(gradient, rel=1e-12, abs=1e-15)
