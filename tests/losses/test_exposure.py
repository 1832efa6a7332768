"""Exposure gains, and the objective's match_exposure: a source's brightness no longer matters."""

import dataclasses

import pytest
import torch
from losses.test_objective import K, pyramid, scene
from losses.test_views import inputs

from depthnormal.losses import DEFAULT_MAX_GAIN, DepthNormalLoss, ObjectiveConfig, exposure_gain

# Per view and channel: a brighter red, darker green and blue in view 0; the reverse-ish in view 1.
GAINS = torch.tensor([[1.15, 0.9, 0.95], [0.85, 1.1, 1.05]], dtype=torch.float64).view(1, 2, 3, 1, 1)


def test_the_gain_is_the_ratio_of_means_over_the_valid_pixels():
    g = torch.Generator().manual_seed(0)
    target = torch.rand(2, 3, 9, 11, generator=g, dtype=torch.float64)
    gains = torch.tensor([[1.3, 0.7, 1.0], [0.55, 1.9, 1.2]], dtype=torch.float64).view(2, 3, 1, 1)
    valid = torch.rand(2, 1, 9, 11, generator=g) > 0.4
    # Outside the valid pixels the prediction is anything: it must not count.
    prediction = torch.where(valid, target / gains, 5.0 * torch.rand(2, 3, 9, 11, generator=g))
    torch.testing.assert_close(exposure_gain(prediction, target, valid), gains, rtol=1e-12, atol=0)
    assert not torch.allclose(exposure_gain(prediction, target), gains, atol=0.05)
    # Against a literal computation of the means over all pixels.
    literal = torch.tensor(
        [[float(target[b, c].mean() / prediction[b, c].mean()) for c in range(3)] for b in range(2)]
    )
    torch.testing.assert_close(exposure_gain(prediction, target).view(2, 3), literal.double().clamp(0.5, 2.0))


def test_gains_are_clamped_and_one_where_nothing_is_seen():
    target = torch.full((1, 3, 4, 4), 0.6)
    prediction = torch.stack([target[0, 0] / 3.0, target[0, 1] * 3.0, torch.zeros(4, 4)]).unsqueeze(0)
    gains = exposure_gain(prediction, target).flatten().tolist()
    assert gains == pytest.approx([DEFAULT_MAX_GAIN, 1 / DEFAULT_MAX_GAIN, 1.0])
    assert exposure_gain(prediction, target, max_gain=4.0).flatten().tolist() == pytest.approx(
        [3.0, 1 / 3, 1.0]
    )
    nothing_valid = torch.zeros(1, 1, 4, 4, dtype=torch.bool)
    assert exposure_gain(prediction, target, nothing_valid).flatten().tolist() == [1.0, 1.0, 1.0]


def test_gains_carry_no_gradient_and_half_precision_sums_do_not_overflow():
    target = torch.full((1, 3, 512, 512), 0.9, dtype=torch.float16)  # a sum of 2.4e5 > 65504
    prediction = (target * 0.8).requires_grad_()
    gains = exposure_gain(prediction, target)
    assert gains.dtype == torch.float16
    assert not gains.requires_grad
    torch.testing.assert_close(gains.float(), torch.full((1, 3, 1, 1), 1.25), rtol=2e-3, atol=0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_gain": 1.0}, "max_gain"),
        ({"valid": torch.ones(1, 1, 4, 5, dtype=torch.bool)}, "valid"),
        ({"target": torch.ones(1, 1, 4, 4)}, "target"),
    ],
)
def test_bad_arguments_are_named(kwargs, message):
    arguments = {"prediction": torch.ones(1, 3, 4, 4), "target": torch.ones(1, 3, 4, 4), **kwargs}
    with pytest.raises(ValueError, match=message):
        exposure_gain(**arguments)


def _loss_and_gradients(config, target, sources, depths, poses, logits):
    depths = [d.clone().requires_grad_(True) for d in depths]
    total, terms = DepthNormalLoss(config)(target, sources, depths, poses, K, logits)
    total.backward()
    return total.detach(), {k: v.detach() for k, v in terms.items()}, [d.grad for d in depths]


@pytest.mark.parametrize("depth_normal", [False, True], ids=["Eq. 7", "Eq. 9"])
@pytest.mark.parametrize("options", [{}, {"automask": True}, {"automask": True, "min_reprojection": True}])
def test_matched_exposure_makes_the_objective_blind_to_a_sources_brightness(depth_normal, options):
    # Bilinear warping is linear, so a source scaled by g warps to g times the warp; its gain is
    # then 1/g times the unscaled one's, and the loss and its gradient are the same.
    target, sources, depths, poses, logits = inputs()
    config = ObjectiveConfig(depth_normal=depth_normal, ssim_weight=0.85, match_exposure=True, **options)
    total, terms, grads = _loss_and_gradients(config, target, sources, depths, poses, logits)
    total_exposed, terms_exposed, grads_exposed = _loss_and_gradients(
        config, target, sources * GAINS, depths, poses, logits
    )
    assert float(total_exposed) == pytest.approx(float(total), rel=1e-10)
    for name in terms:
        assert float(terms_exposed[name]) == pytest.approx(float(terms[name]), rel=1e-10, abs=1e-15)
    for a, b in zip(grads_exposed, grads, strict=True):
        assert float(b.abs().max()) > 0
        torch.testing.assert_close(a, b, rtol=1e-8, atol=1e-14)
    # Without the option the brightness change is an error the depth is asked to explain.
    plain = dataclasses.replace(config, match_exposure=False)
    exposed = _loss_and_gradients(plain, target, sources * GAINS, depths, poses, logits)[1]
    unexposed = _loss_and_gradients(plain, target, sources, depths, poses, logits)[1]
    assert float(exposed["photometric"]) > 1.1 * float(unexposed["photometric"])


def test_at_the_true_depth_matched_sources_explain_the_target_despite_their_exposure():
    target, sources, depth, poses = scene()
    depths = pyramid(depth)
    config = ObjectiveConfig(depth_normal=False, smoothness_weight=0.0, match_exposure=True)
    _, matched = DepthNormalLoss(config)(target, sources * GAINS, depths, poses, K)
    _, plain = DepthNormalLoss(dataclasses.replace(config, match_exposure=False))(
        target, sources * GAINS, depths, poses, K
    )
    _, unexposed = DepthNormalLoss(dataclasses.replace(config, match_exposure=False))(
        target, sources, depths, poses, K
    )
    # The warp's own interpolation error stays; the exposure's is gone.
    assert float(matched["photometric"]) < 1.05 * float(unexposed["photometric"])
    assert float(plain["photometric"]) > 2.0 * float(unexposed["photometric"])
