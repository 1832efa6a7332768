"""``depthnormal check-reversal`` and ``--reverse-depth`` of evaluate and predict."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from depthnormal.metrics import depth_order
from depthnormal.sfm import DispNet, TrainConfig, load_checkpoint, save_checkpoint
from depthnormal.sfm.cli import main
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.evaluate import evaluate_predictor
from depthnormal.sfm.models import disparity_to_depth
from depthnormal.sfm.predict import predict_depth
from depthnormal.sfm.reversal import ReversedDepthNetwork, reverse_depth
from depthnormal.sfm.reversal_command import REVERSAL_FILE, check_run_frames
from depthnormal.sfm.step import build_models
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames

SIZE = (24, 72)  # the frames are stored at the training size: no resizing anywhere
TINY = ["--net-width", "0.125", "--stage1-steps", "2", "--stage2-steps", "1", "--val-every", "0",
        "--preview-every", "0", "--checkpoint-every", "0", "--no-progress"]  # fmt: skip
CHECK = ["--stride", "2", "--snippets", "2", "--steps", "2"]


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    """A 6-frame room video with its calibration.txt and ground-truth depth."""
    return write_frames(tmp_path_factory.mktemp("video"), render_sequence("room", 2, 6, height=24, width=72))


@pytest.fixture(scope="module")
def run(video, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "run"
    argv = ["train", "--data", "frames", "--data-dir", str(video.frames), "--height", "24", "--width", "72"]
    assert main([*argv, *TINY, "--out-dir", str(out)]) == 0
    return out


def _disp_net(run: Path) -> DispNet:
    state = load_checkpoint(run / "checkpoint.pt")
    net = DispNet(width=state["config"]["net_width"])
    net.load_state_dict(state["disp_net"])
    return net.eval()


# ------------------------------------------------------------ the reversed network


def test_each_image_is_reversed_on_its_own() -> None:
    near = torch.tensor([1.0, 2.0, 9.0]).view(1, 1, 1, 3)  # 9 m lies past twice the median's 2 m
    far = torch.tensor([10.0, 20.0, 400.0]).view(1, 1, 1, 3)
    together = reverse_depth(torch.cat([near, far]))
    assert torch.equal(together[:1], reverse_depth(near))
    assert torch.equal(together[1:], reverse_depth(far))
    assert float(together[0, 0, 0, 0]) == pytest.approx(90.0)  # a tenth of this image's inverse 1/9


def test_the_reversed_network_reverses_every_scale_and_twice_gives_the_network_back() -> None:
    torch.manual_seed(0)
    disp_net = DispNet(width=0.125).eval()
    images = torch.rand(2, 3, 32, 32)
    with torch.no_grad():
        own = disp_net(images)
        flipped = ReversedDepthNetwork(disp_net)(images)
        back = ReversedDepthNetwork(ReversedDepthNetwork(disp_net))(images)
    assert len(flipped) == len(own)
    for d, r, b in zip(own, flipped, back, strict=True):
        assert torch.allclose(disparity_to_depth(r), reverse_depth(disparity_to_depth(d)), rtol=1e-6)
        assert torch.allclose(b, d, rtol=1e-4)
        ranks = d.flatten(1).argsort(dim=1)  # the reversal orders every image the other way round
        assert torch.equal(r.flatten(1).argsort(dim=1, descending=True), ranks)


# ------------------------------------------------------------ check-reversal


def test_check_reversal_prints_and_records_the_check_of_the_library(run, tmp_path, capsys) -> None:
    assert main(["check-reversal", str(run / "checkpoint.pt"), *CHECK, "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    check = check_run_frames(run / "checkpoint.pt", stride=2, snippets=2, steps=2)
    assert f"the run's depth {check.own:.4f}, its reversal {check.reversed:.4f}" in printed
    verdict = "likely inverted" if check.prefers_reversal else "better than its reversal"
    assert verdict in printed
    record = json.loads((tmp_path / REVERSAL_FILE).read_text())
    assert (record["own"], record["reversed"]) == pytest.approx((check.own, check.reversed), rel=1e-12)
    assert record["prefers_reversal"] == check.prefers_reversal
    assert (record["stride"], record["snippets"], record["steps"]) == (2, 2, 2)


def test_a_run_trained_from_memory_is_checked_on_the_folder_given(run, video, tmp_path, one_line_error):
    state = load_checkpoint(run / "checkpoint.pt")
    memory = dataclasses.replace(TrainConfig.from_dict(state["config"]), data="synthetic", data_dir=None)
    checkpoint = save_checkpoint(tmp_path / "memory" / "checkpoint.pt", {**state, "config": memory.to_dict()})
    assert main(["check-reversal", str(checkpoint), *CHECK]) == 2
    assert "trained on --data synthetic, not on a frames folder" in one_line_error()
    assert not (tmp_path / "memory" / REVERSAL_FILE).exists()
    assert main(["check-reversal", str(checkpoint), *CHECK, "--data-dir", str(video.frames)]) == 0
    record = json.loads((tmp_path / "memory" / REVERSAL_FILE).read_text())
    own = check_run_frames(run / "checkpoint.pt", stride=2, snippets=2, steps=2)
    assert record["own"] == pytest.approx(own.own, rel=1e-12)  # the same frames, the same networks
    assert record["data_dir"] == str(video.frames)


def test_check_reversal_refuses_what_it_cannot_check(run, tmp_path, capsys, one_line_error) -> None:
    assert main(["check-reversal", str(tmp_path / "none.pt")]) == 2
    assert "checkpoint not found" in one_line_error()
    assert main(["check-reversal", str(run / "checkpoint.pt"), "--stride", "16"]) == 2
    assert f"{run / 'checkpoint.pt'}: " in (error := one_line_error())
    assert "at stride 16" in error
    with pytest.raises(SystemExit):
        main(["check-reversal", str(run / "checkpoint.pt"), "--snippets", "0"])
    assert "argument --snippets: must be a positive integer, got 0" in capsys.readouterr().err
    with pytest.raises(ValueError, match="steps must be at least 1"):
        check_run_frames(run / "checkpoint.pt", steps=0)
    config = TrainConfig(net_width=0.125)
    disp_net, pose_net = build_models(config)
    state = {"step": 0, "config": config.to_dict(), "disp_net": disp_net.state_dict()}
    state["pose_net"] = pose_net.state_dict()
    synthetic = save_checkpoint(tmp_path / "s" / "checkpoint.pt", state)
    assert main(["check-reversal", str(synthetic)]) == 2
    assert "not on a frames folder" in one_line_error()


# ------------------------------------------------------------ --reverse-depth


def test_evaluate_with_reverse_depth_scores_the_reversed_depth(run, video, tmp_path, capsys) -> None:
    argv = ["evaluate", str(run / "checkpoint.pt"), "--data", "frames", "--data-dir", str(video.frames)]
    argv += ["--depth-dir", str(video.depth), "--max-depth", "6"]
    assert main([*argv, "--out", str(tmp_path / "own")]) == 0
    assert main([*argv, "--reverse-depth", "--out", str(tmp_path / "rev")]) == 0
    assert "the model's depth reversed (--reverse-depth)" in capsys.readouterr().out
    own, rev = (json.loads((tmp_path / d / "eval_frames/metrics.json").read_text()) for d in ("own", "rev"))
    assert "depth" not in own["info"]
    assert "reversed" in rev["info"]["depth"]
    disp_net = _disp_net(run)
    data = FrameFolderEvaluation(video.frames, video.depth)

    def reversed_prediction(images: torch.Tensor, _: object) -> torch.Tensor:
        return reverse_depth(torch.stack([predict_depth(disp_net, image, SIZE) for image in images]))

    expected = evaluate_predictor(reversed_prediction, data, max_depth=6.0)
    for name in ("abs_rel", "a1", "normal_median"):
        assert rev["results"]["model"][name] == pytest.approx(expected[name], rel=1e-5)
    assert rev["results"]["model"]["abs_rel"] != pytest.approx(own["results"]["model"]["abs_rel"], rel=1e-3)
    assert rev["results"]["model"]["depth_order"] == pytest.approx(-own["results"]["model"]["depth_order"])
    constant = "constant (median-scaled)"
    assert rev["results"][constant] == own["results"][constant]


def test_predict_with_reverse_depth_writes_the_reversed_depth(run, video, tmp_path, capsys) -> None:
    argv = ["predict", str(run / "checkpoint.pt"), "--data-dir", str(video.frames), "--no-normals"]
    assert main([*argv, "--out", str(tmp_path / "own")]) == 0
    assert main([*argv, "--reverse-depth", "--out", str(tmp_path / "rev")]) == 0
    assert "(depth reversed)" in capsys.readouterr().out
    names = sorted(p.name for p in (tmp_path / "own" / "depth").glob("*.npy"))
    assert len(names) == 6
    for name in names:
        own = torch.from_numpy(np.load(tmp_path / "own" / "depth" / name))[None, None]
        rev = torch.from_numpy(np.load(tmp_path / "rev" / "depth" / name))[None, None]
        assert torch.allclose(rev, reverse_depth(own), rtol=1e-5)
        assert float(depth_order(rev, own)) == pytest.approx(-1.0)
