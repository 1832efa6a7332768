import numpy as np
import pytest
import torch
from helpers import intrinsics, plane_depth, unit
from torch.autograd import gradcheck

from depthnormal.losses import (
    ExplainabilityLoss,
    GradientMatchingLoss,
    PhotometricLoss,
    SmoothnessLoss,
    explainability_loss,
    gradient_matching_loss,
    photometric_loss,
    smoothness_loss,
)


def rand(*shape, seed=0):
    return torch.rand(*shape, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)


# --- photometric ----------------------------------------------------------------------------------


def test_photometric_matches_numpy_with_masks():
    a, b = rand(2, 3, 5, 6, seed=1), rand(2, 3, 5, 6, seed=2)
    weight = rand(2, 1, 5, 6, seed=3)
    valid = rand(2, 1, 5, 6, seed=4) > 0.3
    err = np.abs(a.numpy() - b.numpy()).mean(axis=1, keepdims=True) * weight.numpy()
    expected = err[valid.numpy()].sum() / valid.sum().item()
    got = photometric_loss(a, b, weight=weight, valid=valid)
    assert got.item() == pytest.approx(expected, rel=1e-12)
    assert photometric_loss(a, b, weight=weight, valid=valid, reduction="sum").item() == pytest.approx(
        err[valid.numpy()].sum(), rel=1e-12
    )
    none = photometric_loss(a, b, weight=weight, valid=valid, reduction="none")
    assert none.shape == (2, 1, 5, 6)
    assert bool((none[~valid] == 0).all())


def test_photometric_zero_for_identical_and_ssim_mix():
    a, b = rand(1, 3, 8, 8, seed=5), rand(1, 3, 8, 8, seed=6)
    assert photometric_loss(a, a).item() == 0.0
    assert photometric_loss(a, a, ssim_weight=0.85).item() == pytest.approx(0.0, abs=1e-6)
    l1 = photometric_loss(a, b)
    mixed = photometric_loss(a, b, ssim_weight=0.85)
    assert mixed.item() != pytest.approx(l1.item())
    assert PhotometricLoss(0.85)(a, b).item() == pytest.approx(mixed.item())


def test_photometric_all_invalid_is_zero_without_nan_gradients():
    a = rand(1, 3, 4, 4, seed=7).requires_grad_(True)
    out = photometric_loss(a, rand(1, 3, 4, 4, seed=8), valid=torch.zeros(1, 1, 4, 4, dtype=torch.bool))
    out.backward()
    assert out.item() == 0.0
    assert bool((a.grad == 0).all())


def test_photometric_gradcheck():
    a = rand(1, 2, 4, 5, seed=9).requires_grad_(True)
    b = rand(1, 2, 4, 5, seed=10)
    w = rand(1, 1, 4, 5, seed=11).requires_grad_(True)
    assert gradcheck(lambda x, m: photometric_loss(x, b, weight=m, ssim_weight=0.5), (a, w))


# --- explainability -------------------------------------------------------------------------------


def test_explainability_sign_and_minimum():
    values = [explainability_loss(torch.full((1, 2, 3, 3), p)).item() for p in (0.1, 0.5, 0.9, 1.0)]
    assert values[-1] == 0.0
    assert all(v > 0 for v in values[:-1])
    assert values == sorted(values, reverse=True)
    assert values[1] == pytest.approx(np.log(2))


def test_explainability_logits_match_probabilities_and_push_masks_up():
    logits = torch.linspace(-30, 30, 24, dtype=torch.float64).view(1, 2, 3, 4).requires_grad_(True)
    from_logits = explainability_loss(logits, from_logits=True)
    assert from_logits.item() == pytest.approx(
        explainability_loss(torch.sigmoid(logits.detach()), eps=1e-300).item(), rel=1e-9
    )
    from_logits.backward()
    assert bool((logits.grad < 0).all())  # descending the loss raises every mask
    assert bool(torch.isfinite(logits.grad).all())
    assert gradcheck(lambda z: explainability_loss(z, from_logits=True), (logits,))
    assert ExplainabilityLoss(from_logits=True)(logits).item() == pytest.approx(from_logits.item())


def test_explainability_rejects_non_probabilities():
    with pytest.raises(ValueError, match="mask"):
        explainability_loss(torch.full((1, 1, 2, 2), 1.5))


# --- smoothness -----------------------------------------------------------------------------------


def test_order_two_zero_on_affine_maps_and_plane_disparity():
    v, u = torch.meshgrid(
        torch.arange(9, dtype=torch.float64), torch.arange(13, dtype=torch.float64), indexing="ij"
    )
    affine = (0.25 * u - 0.75 * v + 2.0)[None, None]
    image = rand(1, 3, 9, 13, seed=12)
    assert smoothness_loss(affine, image, order=2).item() == pytest.approx(0.0, abs=1e-12)
    K = intrinsics(20.0, 25.0, 6.0, 4.0)
    depth = plane_depth(unit([0.3, -0.4, -1.0]), -3.0, K, 9, 13)
    assert smoothness_loss(1 / depth, image, order=2).item() == pytest.approx(0.0, abs=1e-12)
    assert smoothness_loss(depth, image, order=2).item() > 1e-6  # depth of a plane is not affine


def test_order_one_zero_on_constant_maps_and_matches_numpy():
    assert smoothness_loss(torch.full((2, 3, 5, 6), 4.0)).item() == 0.0
    x = rand(1, 2, 5, 6, seed=13)
    img = rand(1, 3, 5, 6, seed=14)
    alpha = 2.0
    xn, im = x.numpy(), img.numpy()
    dx = np.abs(np.diff(xn, axis=3)).mean(axis=1) * np.exp(-alpha * np.abs(np.diff(im, axis=3)).mean(axis=1))
    dy = np.abs(np.diff(xn, axis=2)).mean(axis=1) * np.exp(-alpha * np.abs(np.diff(im, axis=2)).mean(axis=1))
    assert smoothness_loss(x, img, alpha=alpha).item() == pytest.approx(dx.mean() + dy.mean(), rel=1e-12)
    none = smoothness_loss(x, img, alpha=alpha, reduction="none")
    assert none.sum().item() == pytest.approx(dx.sum() + dy.sum(), rel=1e-12)
    assert smoothness_loss(x, img, alpha=alpha, reduction="sum").item() == pytest.approx(none.sum().item())


def test_order_two_matches_numpy_with_max_edge_weight():
    x = rand(1, 1, 6, 7, seed=15)
    img = rand(1, 3, 6, 7, seed=16)
    xn, im = x.numpy()[0, 0], img.numpy()[0]
    total = 0.0
    for axis in (1, 0):  # x then y, on (H, W)
        second = np.abs(np.diff(xn, n=2, axis=axis))
        step = np.abs(np.diff(im, axis=axis + 1)).mean(axis=0)
        sl = [slice(None), slice(None)]
        a, b = list(sl), list(sl)
        a[axis], b[axis] = slice(0, -1), slice(1, None)
        weight = np.exp(-3.0 * np.maximum(step[tuple(a)], step[tuple(b)]))
        total += (second * weight).mean()
    assert smoothness_loss(x, img, order=2, alpha=3.0).item() == pytest.approx(total, rel=1e-12)


def sfmlearner_second_order(disp):
    """SfMLearner's second-order smoothness of one scale, written out in NumPy on (B, C, H, W)."""

    def gradient(pred):
        d_y = pred[:, :, 1:, :] - pred[:, :, :-1, :]
        d_x = pred[:, :, :, 1:] - pred[:, :, :, :-1]
        return d_x, d_y

    dx, dy = gradient(disp)
    dx2, dxdy = gradient(dx)
    dydx, dy2 = gradient(dy)
    return np.abs(dx2).mean() + np.abs(dxdy).mean() + np.abs(dydx).mean() + np.abs(dy2).mean()


def test_mixed_terms_are_zhou_et_al_second_order_smoothness():
    x = rand(2, 1, 7, 9, seed=40)
    expected = sfmlearner_second_order(x.numpy())
    assert smoothness_loss(x, order=2, mixed=True).item() == pytest.approx(expected, rel=1e-12)
    assert smoothness_loss(x, rand(2, 3, 7, 9, seed=41), order=2, alpha=0.0, mixed=True).item() == (
        pytest.approx(expected, rel=1e-12)
    )
    # Without them a saddle u * v costs nothing; with them it costs 2 |d_x d_y| = 2.
    v, u = torch.meshgrid(torch.arange(6.0).double(), torch.arange(8.0).double(), indexing="ij")
    saddle = (u * v)[None, None]
    assert smoothness_loss(saddle, order=2).item() == 0.0
    assert smoothness_loss(saddle, order=2, mixed=True).item() == pytest.approx(2.0)
    # Affine maps (plane disparity) still cost nothing.
    affine = (0.3 * u - 0.2 * v + 1.0)[None, None]
    assert smoothness_loss(affine, order=2, mixed=True).item() == pytest.approx(0.0, abs=1e-12)


def test_mixed_terms_edge_weight_is_the_largest_step_around_the_block():
    x = rand(1, 1, 5, 6, seed=42)
    img = rand(1, 3, 5, 6, seed=43)
    xn, im = x.numpy()[0, 0], img.numpy()[0]
    step_x = np.abs(np.diff(im, axis=2)).mean(axis=0)  # (H, W - 1)
    step_y = np.abs(np.diff(im, axis=1)).mean(axis=0)  # (H - 1, W)
    block = np.maximum.reduce([step_x[:-1], step_x[1:], step_y[:, :-1], step_y[:, 1:]])
    mixed = np.abs(np.diff(np.diff(xn, axis=1), axis=0))
    expected = 2 * (mixed * np.exp(-3.0 * block)).mean()
    plain = smoothness_loss(x, img, order=2, alpha=3.0)
    both = smoothness_loss(x, img, order=2, alpha=3.0, mixed=True)
    assert both.item() - plain.item() == pytest.approx(expected, rel=1e-10)
    none = smoothness_loss(x, img, order=2, alpha=3.0, mixed=True, reduction="none")
    total = smoothness_loss(x, img, order=2, alpha=3.0, mixed=True, reduction="sum")
    assert none.sum().item() == pytest.approx(total.item(), rel=1e-12)
    blocks = none - smoothness_loss(x, img, order=2, alpha=3.0, reduction="none")
    assert blocks[..., -1, :].abs().max().item() < 1e-15  # placed at each block's top-left pixel
    assert blocks[..., :, -1].abs().max().item() < 1e-15
    assert blocks[..., :-1, :-1].min().item() > 0
    module = SmoothnessLoss(order=2, alpha=3.0, mixed=True)
    assert module(x, img).item() == pytest.approx(both.item())
    assert gradcheck(lambda v: smoothness_loss(v, img, order=2, alpha=3.0, mixed=True), (x.requires_grad_(),))


def test_mixed_terms_need_order_two():
    with pytest.raises(ValueError, match="mixed terms need order 2"):
        smoothness_loss(torch.rand(1, 1, 4, 4), order=1, mixed=True)
    with pytest.raises(ValueError, match="mixed terms need order 2"):
        SmoothnessLoss(order=1, mixed=True)


@pytest.mark.parametrize("order", [1, 2])
def test_edge_weights_lower_the_penalty_across_image_edges(order):
    values = torch.zeros(1, 1, 8, 10, dtype=torch.float64)
    values[..., 5:] = 1.0  # a step in the map ...
    image = torch.zeros(1, 3, 8, 10, dtype=torch.float64)
    image[..., 5:] = 0.8  # ... at an image edge
    off_edge = image.roll(3, dims=-1)  # the same edge elsewhere
    blind = smoothness_loss(values, image, order=order, alpha=0.0)
    aware = smoothness_loss(values, image, order=order, alpha=10.0)
    misplaced = smoothness_loss(values, off_edge, order=order, alpha=10.0)
    assert aware < 0.01 * blind
    assert misplaced == pytest.approx(blind.item())
    assert SmoothnessLoss(order, 10.0)(values, image).item() == pytest.approx(aware.item())


def test_smoothness_gradcheck():
    x = rand(1, 3, 5, 6, seed=17).requires_grad_(True)
    img = rand(1, 3, 5, 6, seed=18)
    for order in (1, 2):
        assert gradcheck(
            lambda v, o=order: smoothness_loss(v + 1e-3 * torch.arange(6.0).double(), img, order=o), (x,)
        )


# --- gradient matching ----------------------------------------------------------------------------


def test_gradient_matching_zero_for_identical_and_offsets():
    a = rand(2, 3, 6, 7, seed=19)
    assert gradient_matching_loss(a, a).item() == 0.0
    assert gradient_matching_loss(a + 0.3, a).item() == pytest.approx(0.0, abs=1e-15)
    assert gradient_matching_loss(a * 1.5, a).item() > 0.01


def test_gradient_matching_matches_numpy_with_masks():
    a, b = rand(1, 2, 5, 6, seed=20), rand(1, 2, 5, 6, seed=21)
    w = rand(1, 1, 5, 6, seed=22)
    valid = rand(1, 1, 5, 6, seed=23) > 0.25
    r = (a - b).numpy()[0]
    wn, vn = w.numpy()[0, 0], valid.numpy()[0, 0]
    gx = np.abs(np.diff(r, axis=2)).mean(axis=0) * wn[:, :-1]
    vx = vn[:, :-1] & vn[:, 1:]
    gy = np.abs(np.diff(r, axis=1)).mean(axis=0) * wn[:-1, :]
    vy = vn[:-1, :] & vn[1:, :]
    expected = gx[vx].sum() / vx.sum() + gy[vy].sum() / vy.sum()
    got = gradient_matching_loss(a, b, weight=w, valid=valid)
    assert got.item() == pytest.approx(expected, rel=1e-12)
    assert GradientMatchingLoss()(a, b, w, valid).item() == pytest.approx(expected, rel=1e-12)
    none = gradient_matching_loss(a, b, weight=w, valid=valid, reduction="none")
    assert none.sum().item() == pytest.approx(gx[vx].sum() + gy[vy].sum(), rel=1e-12)


def test_gradient_matching_all_invalid_and_gradcheck():
    a = rand(1, 2, 4, 5, seed=24).requires_grad_(True)
    b = rand(1, 2, 4, 5, seed=25)
    out = gradient_matching_loss(a, b, valid=torch.zeros(1, 1, 4, 5, dtype=torch.bool))
    out.backward()
    assert out.item() == 0.0
    assert bool((a.grad == 0).all())
    assert gradcheck(lambda x: gradient_matching_loss(x, b), (a.detach().requires_grad_(True),))


# --- bad inputs -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: photometric_loss(torch.rand(1, 3, 4, 4), torch.rand(1, 2, 4, 4)), "target"),
        (
            lambda: photometric_loss(
                torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 4), weight=torch.rand(1, 2, 4, 4)
            ),
            "weight",
        ),
        (
            lambda: photometric_loss(
                torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 4), valid=torch.ones(2, 1, 4, 4) > 0
            ),
            "valid",
        ),
        (
            lambda: photometric_loss(torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 4), reduction="max"),
            "reduction",
        ),
        (
            lambda: photometric_loss(torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 4), ssim_weight=2.0),
            "ssim_weight",
        ),
        (lambda: smoothness_loss(torch.rand(1, 1, 4, 4), order=3), "order"),
        (lambda: smoothness_loss(torch.rand(1, 1, 4, 4), torch.rand(1, 3, 4, 5)), "image"),
        (lambda: smoothness_loss(torch.rand(1, 1, 2, 4), order=2), "values"),
        (lambda: smoothness_loss(torch.rand(1, 1, 4, 4), alpha=-1.0), "alpha"),
        (lambda: gradient_matching_loss(torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 5)), "target"),
        (lambda: explainability_loss(torch.rand(2, 4, 4)), "mask"),
    ],
)
def test_bad_inputs_name_the_argument(call, name):
    with pytest.raises((ValueError, TypeError), match=name):
        call()
