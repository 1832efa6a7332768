import pytest
import torch

from depthnormal.sfm.models import DispNet, PoseExpNet, check_image_size, count_parameters, disparity_to_depth


def test_full_width_parameter_counts():
    # SfMLearner's DispNet and PoseExpNet: the paper quotes 34 million in total.
    disp, pose = count_parameters(DispNet()), count_parameters(PoseExpNet(num_sources=2))
    assert disp == 31_596_900
    assert pose == 2_576_996
    assert 33.5e6 < disp + pose < 34.5e6


def test_width_multiplier_scales_parameters_quadratically():
    full = count_parameters(DispNet(1.0))
    quarter = count_parameters(DispNet(0.25))
    assert 0.05 * full < quarter < 0.08 * full  # ~1/16 for a width of 1/4


def test_dispnet_scales_range_and_depth():
    torch.manual_seed(0)
    net = DispNet(width=0.125)
    disps = net(torch.rand(2, 3, 64, 208))
    assert [tuple(d.shape) for d in disps] == [(2, 1, 64 // 2**s, 208 // 2**s) for s in range(4)]
    for d in disps:
        assert bool((d > 0.01).all())
        assert bool((d < 10.01).all())
        depth = disparity_to_depth(d)
        assert bool((depth > 1 / 10.01).all())
        assert bool((depth < 100).all())


def test_dispnet_gradients_reach_every_parameter():
    torch.manual_seed(1)
    net = DispNet(width=0.125)
    loss = sum(d.mean() for d in net(torch.rand(1, 3, 32, 64)))
    loss.backward()
    assert all(p.grad is not None and bool(torch.isfinite(p.grad).all()) for p in net.parameters())


def test_posenet_shapes_scale_and_gradients():
    torch.manual_seed(2)
    net = PoseExpNet(num_sources=2, width=0.25)
    target, sources = torch.rand(2, 3, 64, 208), torch.rand(2, 2, 3, 64, 208)
    pose, logits = net(target, sources)
    assert pose.shape == (2, 2, 6)
    assert float(pose.detach().abs().max()) < 0.1  # the 0.01 output scaling keeps initial poses small
    assert [tuple(m.shape) for m in logits] == [(2, 2, 64 // 2**s, 208 // 2**s) for s in range(4)]
    (pose.sum() + sum(m.mean() for m in logits)).backward()
    assert all(p.grad is not None for p in net.parameters())
    no_mask = PoseExpNet(num_sources=4, width=0.25, explainability=False)
    pose4, none = no_mask(target, torch.rand(2, 4, 3, 64, 208))
    assert pose4.shape == (2, 4, 6)
    assert none is None


def test_translation_scale_scales_the_translations_only():
    torch.manual_seed(3)
    paper = PoseExpNet(num_sources=2, width=0.25)
    larger = PoseExpNet(num_sources=2, width=0.25, translation_scale=0.1)
    larger.load_state_dict(paper.state_dict())  # the scale is configuration, not a weight
    target, sources = torch.rand(1, 3, 32, 104), torch.rand(1, 2, 3, 32, 104)
    with torch.no_grad():
        a, _ = paper(target, sources)
        b, _ = larger(target, sources)
    torch.testing.assert_close(b[..., :3], 10 * a[..., :3])
    torch.testing.assert_close(b[..., 3:], a[..., 3:])


def test_posenet_depends_on_the_source_order():
    torch.manual_seed(3)
    net = PoseExpNet(width=0.25)
    target, sources = torch.rand(1, 3, 32, 64), torch.rand(1, 2, 3, 32, 64)
    a, _ = net(target, sources)
    b, _ = net(target, sources.flip(1))
    assert not torch.allclose(a, b.flip(1))


@pytest.mark.parametrize(("h", "w"), [(100, 416), (128, 410), (0, 64)])
def test_image_size_must_be_a_multiple_of_8(h, w):
    with pytest.raises(ValueError, match="multiple of 8"):
        check_image_size(h, w)


def test_bad_inputs():
    with pytest.raises(ValueError, match="image"):
        DispNet(0.25)(torch.rand(1, 1, 32, 64))
    with pytest.raises(ValueError, match="sources"):
        PoseExpNet(width=0.25)(torch.rand(1, 3, 32, 64), torch.rand(1, 3, 3, 32, 64))
    with pytest.raises(ValueError, match="width"):
        DispNet(0.0)
    with pytest.raises(ValueError, match="num_sources"):
        PoseExpNet(num_sources=0)
    with pytest.raises(ValueError, match="translation_scale"):
        PoseExpNet(translation_scale=0.0)
