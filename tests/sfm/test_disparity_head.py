"""DispNet's disparity head (``head`` / ``TrainConfig.disparity_head``): the formulas, and a run keeps it."""

import json
import math

import numpy as np
import pytest
import torch
from PIL import Image

from depthnormal.sfm import DispNet, TrainConfig, load_config, train
from depthnormal.sfm.cli import main
from depthnormal.sfm.evaluate import evaluate_dataset
from depthnormal.sfm.predict import predict_depth
from depthnormal.sfm.restore import read_run_checkpoint
from depthnormal.synthetic import SyntheticEvaluation, render_sequence
from depthnormal.synthetic.export import write_frames


def _outputs_and_disparities(head):
    """The prediction layers' raw outputs and the disparities DispNet returns from them."""
    torch.manual_seed(0)
    net = DispNet(width=0.125, head=head)
    raw = []
    for layer in net.predictions:
        layer.register_forward_hook(lambda module, inputs, output: raw.append(output))
    disparities = net(torch.rand(2, 3, 32, 64))
    return raw[::-1], disparities  # the net returns the finest scale first


@pytest.mark.parametrize("head", ["sigmoid", "exp"])
def test_each_head_is_its_formula_of_the_raw_outputs(head):
    raw, disparities = _outputs_and_disparities(head)
    assert len(raw) == len(disparities) == 4
    for x, disparity in zip(raw, disparities, strict=True):
        if head == "sigmoid":
            expected = 10.0 * torch.sigmoid(x) + 0.01
        else:
            expected = 5.01 * torch.exp(x.clamp(-math.log(1000.0), math.log(1000.0)))
        torch.testing.assert_close(disparity, expected, rtol=1e-6, atol=0.0)


def test_the_heads_agree_where_the_network_starts():
    # x = 0 is depth 0.2 for both, so the two heads start training at the same depth.
    x = torch.zeros(1, 1, 2, 2)
    for head in ("sigmoid", "exp"):
        assert torch.allclose(DispNet(width=0.125, head=head)._disparity(x), torch.full_like(x, 5.01))


def test_the_exp_head_does_not_saturate_in_log_disparity():
    # d log(disparity) / dx: exactly 1 for the exp head at every x inside its bound; the sigmoid
    # head's vanishes at the top (the saturation a smoothness term drives it into).
    x = torch.linspace(-6.0, 6.0, 25, dtype=torch.float64, requires_grad=True)
    exp_head, sigmoid_head = DispNet(width=0.125, head="exp"), DispNet(width=0.125)
    (grad,) = torch.autograd.grad(torch.log(exp_head._disparity(x)).sum(), x)
    torch.testing.assert_close(grad, torch.ones_like(grad))
    (grad,) = torch.autograd.grad(torch.log(sigmoid_head._disparity(x)).sum(), x)
    sigma = torch.sigmoid(x.detach())
    torch.testing.assert_close(grad, 10 * sigma * (1 - sigma) / (10 * sigma + 0.01))
    assert float(grad[-1]) < 3e-3  # x = 6: saturated


def test_the_exp_head_is_finite_and_bounded_for_any_output():
    x = torch.tensor([-1e4, -100.0, 0.0, 100.0, 1e4])
    disparity = DispNet(width=0.125, head="exp")._disparity(x)
    assert bool(torch.isfinite(disparity).all())
    torch.testing.assert_close(disparity[[0, 1]], torch.full((2,), 5.01e-3))
    torch.testing.assert_close(disparity[[3, 4]], torch.full((2,), 5010.0))


def test_bad_head_is_refused_naming_it():
    with pytest.raises(ValueError, match="head must be 'sigmoid' or 'exp', got 'softplus'"):
        DispNet(head="softplus")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="disparity_head must be one of"):
        TrainConfig(disparity_head="softplus")  # type: ignore[arg-type]


def test_a_run_keeps_its_head_through_checkpoint_evaluation_and_resume(tiny, tmp_path, capsys):
    config = tiny(tmp_path, disparity_head="exp", stage2_steps=0)
    result = train(config, progress=False)
    assert result.disp_net.head == "exp"
    assert load_config(tmp_path / "run" / "config.json").disparity_head == "exp"
    restored = read_run_checkpoint(result.checkpoint, resume=False)
    net = DispNet(width=restored.config.net_width, head=restored.config.disparity_head)
    net.load_state_dict(restored.disp_net)
    image = torch.rand(1, 3, 32, 104)
    assert torch.equal(net.eval()(image)[0], result.disp_net.eval()(image)[0])
    # The command line's evaluation rebuilds the run's head: a sigmoid net would score otherwise.
    assert main(["evaluate", str(result.checkpoint), "--scenes", "2"]) == 0
    capsys.readouterr()
    saved = json.loads((tmp_path / "run" / "eval_synthetic" / "metrics.json").read_text())["results"]["model"]
    scenes = SyntheticEvaluation(2, 1, 32, 104, families=config.families, base_seed=config.seed)
    expected = evaluate_dataset(result.disp_net, scenes)
    assert saved["abs_rel"] == pytest.approx(expected["abs_rel"], rel=1e-6)
    video = write_frames(tmp_path / "video", render_sequence("room", 2, 3, height=32, width=104))
    out = tmp_path / "predicted"
    argv = [
        "predict",
        str(result.checkpoint),
        "--data-dir",
        str(video.frames),
        "--out",
        str(out),
        "--no-normals",
    ]
    assert main(argv) == 0
    capsys.readouterr()
    image = torch.from_numpy(
        np.asarray(Image.open(video.frames / f"{video.names[0]}.png"), dtype=np.float32) / 255
    )
    expected_depth = predict_depth(result.disp_net, image.permute(2, 0, 1), (32, 104))[0].numpy()
    assert np.allclose(np.load(out / "depth" / f"{video.names[0]}.npy"), expected_depth, rtol=1e-5)
    with pytest.raises(ValueError, match=r"different configuration: \['disparity_head'\]"):
        train(tiny(tmp_path / "again"), resume=result.checkpoint, progress=False)


def test_configurations_from_before_the_head_load_with_the_sigmoid(tmp_path):
    old = TrainConfig(seed=4).to_dict()
    del old["disparity_head"]
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"format": 3, "depthnormal_version": "0.1.0", **old}))
    assert load_config(path) == TrainConfig(seed=4)
    assert load_config(path).disparity_head == "sigmoid"
