"""The objective's per-pixel minimum reprojection and automask, against literal loops."""

import dataclasses

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from losses.test_objective import H, K, W, pyramid, scene

from depthnormal import depth_to_normal, inverse_warp, normal_to_depth, scale_intrinsics
from depthnormal.losses import DepthNormalLoss, ObjectiveConfig, gradient_matching_loss, photometric_loss

SSIM = 0.85


def inputs(seed=3):
    """Batch 2, three scales, per-view explainability logits: the two views see different parts."""
    target, sources, depth, poses = scene()
    g = torch.Generator().manual_seed(seed)
    target, depth = target.expand(2, -1, -1, -1), depth.expand(2, -1, -1, -1)
    sources, poses = sources.expand(2, -1, -1, -1, -1), poses.expand(2, -1, -1, -1)
    depths = [d * (1 + 0.05 * torch.rand(d.shape, generator=g, dtype=d.dtype)) for d in pyramid(depth, 3)]
    logits = [torch.randn(2, 2, *d.shape[-2:], generator=g, dtype=torch.float64) for d in depths]
    return target, sources, depths, poses, logits


def literal_terms(config, target, sources, depths, poses, logits):
    """Photometric and gradient terms by a loop over scales, views and (in numpy) pixels."""
    photometric = gradient = 0.0
    for d, lg in zip(depths, logits, strict=True):
        size = d.shape[-2:]
        image = F.interpolate(target, size=size, mode="area") if size != target.shape[-2:] else target
        k = scale_intrinsics(K, (H / size[0], W / size[1]))
        if config.depth_normal:
            d = normal_to_depth(d, depth_to_normal(d, k, image), k, image)
        errors, weighted, identities, valids, warps, masks = [], [], [], [], [], []
        for s in range(2):
            source = sources[:, s]
            source = F.interpolate(source, size=size, mode="area") if size != source.shape[-2:] else source
            warped, valid = inverse_warp(source, d, poses[:, s], k)
            mask = torch.sigmoid(lg[:, s : s + 1])
            error = photometric_loss(warped, image, ssim_weight=SSIM, reduction="none")
            errors.append(error.numpy())
            weighted.append((error * mask).numpy())
            identities.append(photometric_loss(source, image, ssim_weight=SSIM, reduction="none").numpy())
            valids.append(valid.numpy())
            warps.append(warped)
            masks.append(mask)
        if config.automask:  # per view
            kept = [v & (e < i) for v, e, i in zip(valids, errors, identities, strict=True)]
        else:
            kept = valids
        if config.min_reprojection:
            total, count = 0.0, 0
            for idx in np.ndindex(*errors[0].shape):
                seen = [s for s in range(2) if valids[s][idx]]
                if not seen:
                    continue
                if config.automask:
                    lowest_error = min(errors[s][idx] for s in seen)
                    if not lowest_error < min(identities[s][idx] for s in range(2)):
                        continue
                total += min(weighted[s][idx] for s in seen)
                count += 1
            photometric += 2 * total / max(count, 1)
        else:
            photometric += sum(
                float(w[v].sum()) / max(int(v.sum()), 1) for w, v in zip(weighted, kept, strict=True)
            )
        if config.depth_normal:
            for s in range(2):
                valid = torch.from_numpy(kept[s])
                gradient += config.lambda_g * float(
                    gradient_matching_loss(warps[s], image, weight=masks[s], valid=valid)
                )
    return photometric, gradient


CASES = {
    "automask": {"automask": True},
    "minimum": {"min_reprojection": True},
    "minimum + automask": {"min_reprojection": True, "automask": True},
}


@pytest.mark.parametrize("depth_normal", [False, True], ids=["Eq. 7", "Eq. 9"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_photometric_and_gradient_terms_match_a_literal_loop(case, depth_normal):
    config = ObjectiveConfig(
        depth_normal=depth_normal, ssim_weight=SSIM, smoothness_weight=0.0, **CASES[case]
    )
    target, sources, depths, poses, logits = inputs()
    _, terms = DepthNormalLoss(config)(target, sources, depths, poses, K, logits)
    photometric, gradient = literal_terms(config, target, sources, depths, poses, logits)
    assert float(terms["photometric"]) == pytest.approx(photometric, rel=1e-12)
    assert float(terms["gradient"]) == pytest.approx(gradient, rel=1e-12, abs=1e-15)
    # The options change what they say: the paper's term differs.
    _, paper = DepthNormalLoss(dataclasses.replace(config, automask=False, min_reprojection=False))(
        target, sources, depths, poses, K, logits
    )
    assert abs(float(paper["photometric"]) - photometric) > 1e-4


@pytest.mark.parametrize("minimum", [False, True], ids=["per view", "minimum"])
def test_a_camera_that_stands_still_teaches_nothing_with_the_automask(minimum):
    """Sources equal to the target: whatever motion the pose net claims, every pixel is masked."""
    target, sources, depths, poses, _ = inputs()
    still = target.unsqueeze(1).expand_as(sources)
    depths = [d.clone().requires_grad_(True) for d in depths]
    config = ObjectiveConfig(
        depth_normal=False, smoothness_weight=0.0, automask=True, min_reprojection=minimum
    )
    total, terms = DepthNormalLoss(config)(target, still, depths, poses, K)
    assert float(terms["photometric"].detach()) == 0.0
    total.backward()
    assert all(float(d.grad.abs().max()) == 0.0 for d in depths)
    _, unmasked = DepthNormalLoss(dataclasses.replace(config, automask=False))(
        target, still, depths, poses, K
    )
    assert float(unmasked["photometric"].detach()) > 0.01


def test_the_minimum_of_identical_views_is_the_per_view_sum():
    target, sources, depths, poses, logits = inputs()
    twice = sources[:, :1].expand_as(sources)
    same_pose = poses[:, :1].expand_as(poses)
    same_logits = [lg[:, :1].expand_as(lg) for lg in logits]
    results = []
    for minimum in (False, True):
        ds = [d.clone().requires_grad_(True) for d in depths]
        config = ObjectiveConfig(depth_normal=False, ssim_weight=SSIM, min_reprojection=minimum)
        total, terms = DepthNormalLoss(config)(target, twice, ds, same_pose, K, same_logits)
        total.backward()
        results.append((terms["photometric"].detach(), [d.grad for d in ds]))
    (per_view, grads_per_view), (minimum, grads_minimum) = results
    assert float(minimum) == pytest.approx(float(per_view), rel=1e-12)
    for a, b in zip(grads_per_view, grads_minimum, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-14)


def test_pixels_no_view_sees_give_a_zero_term_and_finite_gradients():
    target, sources, depths, _, logits = inputs()
    # Both sources translated 100 m sideways: no target pixel lands in either.
    far = torch.eye(4, dtype=torch.float64).repeat(2, 2, 1, 1)
    far[..., 0, 3] = 100.0
    ds = [d.clone().requires_grad_(True) for d in depths]
    lg = [x.clone().requires_grad_(True) for x in logits]
    for automask in (False, True):
        config = ObjectiveConfig(depth_normal=False, min_reprojection=True, automask=automask)
        total, terms = DepthNormalLoss(config)(target, sources, ds, far, K, lg)
        assert float(terms["photometric"].detach()) == 0.0
        total.backward()
        assert all(bool(torch.isfinite(x.grad).all()) for x in ds + lg)


@pytest.mark.parametrize("weighted", [False, True])
@pytest.mark.parametrize("with_valid", [False, True])
def test_view_reductions_match_brute_force_on_random_maps(weighted, with_valid):
    """Random errors, identity errors, weights and validity: every branch of the masks is taken."""
    from depthnormal.losses._views import automask, sum_of_view_minima

    g = torch.Generator().manual_seed(7)
    b, n_src, h, w = 3, 3, 4, 5
    values, identity = (torch.rand(b * n_src, 1, h, w, generator=g, dtype=torch.float64) for _ in range(2))
    weight = torch.rand(b * n_src, 1, h, w, generator=g, dtype=torch.float64) if weighted else None
    valid = torch.rand(b * n_src, 1, h, w, generator=g) < 0.6 if with_valid else None
    e, i = values.view(b, n_src, h, w).numpy(), identity.view(b, n_src, h, w).numpy()
    wt = np.ones_like(e) if weight is None else weight.view(b, n_src, h, w).numpy()
    ok = np.ones(e.shape, bool) if valid is None else valid.view(b, n_src, h, w).numpy()
    for masked in (False, True):
        total, count = 0.0, 0
        for n, y, x in np.ndindex(b, h, w):
            seen = [s for s in range(n_src) if ok[n, s, y, x]]
            if not seen:
                continue
            if masked and not min(e[n, s, y, x] for s in seen) < i[n, :, y, x].min():
                continue
            total += min(wt[n, s, y, x] * e[n, s, y, x] for s in seen)
            count += 1
        expected = n_src * total / max(count, 1)
        got = sum_of_view_minima(values, weight, valid, n_src, identity if masked else None)
        assert float(got) == pytest.approx(expected, rel=1e-12), masked
    kept = automask(values, identity, valid).view(b, n_src, h, w).numpy()
    np.testing.assert_array_equal(kept, ok & (e < i))


def test_options_reach_the_train_command():
    from depthnormal.sfm.cli import build_parser
    from depthnormal.sfm.commands import _config_from_args

    config = _config_from_args(build_parser().parse_args(["train", "--automask", "--min-reprojection"]))
    assert config.objective.automask
    assert config.objective.min_reprojection
    assert not ObjectiveConfig().automask
    assert not ObjectiveConfig().min_reprojection


def test_view_mean_weights_give_each_views_mean_and_leave_a_float_mask_alone():
    from depthnormal.losses._views import sum_of_view_means, view_mean_weights

    g = torch.Generator().manual_seed(2)
    b, s, h, w = 3, 2, 4, 5
    values = torch.rand(b * s, 1, h, w, generator=g, dtype=torch.float64)
    weight = torch.rand(b * s, 1, h, w, generator=g, dtype=torch.float64, requires_grad=True)
    valid = torch.rand(b * s, 1, h, w, generator=g) > 0.4
    valid[1::s] = False  # view 1 has no valid pixel anywhere: it contributes 0
    expected = sum(
        (values[v::s] * weight[v::s])[valid[v::s]].sum() / valid[v::s].sum()
        for v in range(s)
        if valid[v::s].any()
    )
    as_float = valid.double()
    for mask in (valid, as_float):
        shares = view_mean_weights(weight, mask, s, values)
        torch.testing.assert_close((values * shares).sum(), expected, rtol=1e-14, atol=0.0)
        torch.testing.assert_close(sum_of_view_means(values, weight, mask, s), expected, rtol=1e-14, atol=0.0)
    assert torch.equal(as_float, valid.double())  # the caller's 0/1 map is not overwritten
    (grad,) = torch.autograd.grad(sum_of_view_means(values, weight, valid, s), weight)
    torch.testing.assert_close(
        grad, values * valid / valid[0::s].sum() * (torch.arange(b * s) % s == 0).view(-1, 1, 1, 1)
    )
    # Without a mask every pixel counts: S / numel each, a scalar without weights.
    plain = view_mean_weights(None, None, s, values)
    assert plain.dim() == 0
    assert float(plain) == s / values.numel()
    torch.testing.assert_close(
        sum_of_view_means(values, None, None, s),
        sum(values[v::s].mean() for v in range(s)),
        rtol=1e-14,
        atol=0.0,
    )
