"""``--distortion`` through ``depthnormal train / evaluate / predict`` on a frames folder."""

import json

import numpy as np
import pytest
import torch

from depthnormal.sfm import load_checkpoint, load_config
from depthnormal.sfm.cli import _attach_number_lists, main
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.evaluate import evaluate_dataset
from depthnormal.sfm.lens import undistortion
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames

H, W = 32, 48
LENS = "-0.25,0.08,0,0"
TINY = ("--height", "24", "--width", "48", "--net-width", "0.125", "--stage1-steps", "2",
        "--stage2-steps", "1", "--val-every", "0", "--preview-every", "0", "--checkpoint-every", "0",
        "--no-progress")  # fmt: skip


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    return write_frames(tmp_path_factory.mktemp("video"), render_sequence("room", 4, 6, height=H, width=W))


@pytest.fixture(scope="module")
def run(video, tmp_path_factory):
    """A run trained on the undistorted video (the value given after a space, minus sign first)."""
    out = tmp_path_factory.mktemp("run") / "run"
    argv = ["train", "--data", "frames", "--data-dir", str(video.frames), *TINY, "--out-dir", str(out)]
    assert main([*argv, "--distortion", LENS]) == 0
    return out


def test_training_keeps_the_lens_in_its_configuration(run):
    assert load_config(run / "config.json").distortion == LENS
    assert load_checkpoint(run / "checkpoint.pt")["config"]["distortion"] == LENS


def test_a_value_with_a_leading_minus_is_attached_to_its_option():
    assert _attach_number_lists(["--distortion", "-0.1,0,0,0", "--seed", "-1"]) == [
        "--distortion=-0.1,0,0,0",
        "--seed",
        "-1",
    ]
    assert _attach_number_lists(["--distortion", "0.1,0,0,0"]) == ["--distortion", "0.1,0,0,0"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--data", "frames", "--distortion", "-0.25,0.08"],
            "distortion must be k1,k2,p1,p2[,k3[,k4,k5,k6]] (4, 5 or 8 comma-separated numbers",
        ),
        (["--distortion", LENS], "--distortion applies only to --data frames, not --data synthetic"),
        (["--data", "frames", "--distortion", "-3,0,0,0"], "the model folds the view over itself"),
    ],
)
def test_bad_lenses_stop_training_with_one_line(video, tmp_path, argv, message, one_line_error):
    frames = ["--data-dir", str(video.frames)] if "frames" in argv else []
    assert main(["train", *argv, *frames, *TINY, "--out-dir", str(tmp_path / "r")]) == 2
    assert message in one_line_error()


def test_evaluate_scores_the_undistorted_frames_as_the_library_does(run, video, tmp_path):
    argv = ["evaluate", str(run / "checkpoint.pt"), "--data", "frames", "--data-dir", str(video.frames)]
    argv += ["--depth-dir", str(video.depth), "--out", str(tmp_path), "--distortion", LENS]
    assert main(argv) == 0
    saved = json.loads((tmp_path / "eval_frames" / "metrics.json").read_text())
    assert saved["info"]["distortion"] == LENS
    from depthnormal.sfm.restore import read_run_checkpoint

    net = read_run_checkpoint(run / "checkpoint.pt", resume=False).depth_network()
    data = FrameFolderEvaluation(video.frames, video.depth, distortion=LENS)
    expected = evaluate_dataset(net, data, input_size=(24, 48))
    assert saved["results"]["model"]["abs_rel"] == pytest.approx(expected["abs_rel"], rel=1e-6)
    plain = evaluate_dataset(net, FrameFolderEvaluation(video.frames, video.depth), input_size=(24, 48))
    assert plain["abs_rel"] != pytest.approx(expected["abs_rel"], rel=1e-6)


def test_evaluate_refuses_a_lens_for_other_data(run, tmp_path, one_line_error):
    argv = ["evaluate", str(run / "checkpoint.pt"), "--distortion", LENS, "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "--distortion applies only to --data frames, not --data synthetic" in one_line_error()


def test_predict_undistorts_even_without_normals(run, video, tmp_path, one_line_error):
    argv = ["predict", str(run / "checkpoint.pt"), "--data-dir", str(video.frames)]
    assert main([*argv, "--out", str(tmp_path / "a"), "--no-normals", "--distortion", LENS]) == 0
    assert not (tmp_path / "a" / "normals").exists()
    K = FrameFolderEvaluation(video.frames, video.depth).intrinsics[0]
    lens = undistortion(K, torch.tensor([-0.25, 0.08, 0.0, 0.0]), (H, W))
    text = (tmp_path / "a" / "calibration.txt").read_text().splitlines()[1]
    values = [float(v) for v in text.split()]
    assert np.allclose(values, lens.intrinsics[[0, 1, 0, 1], [0, 1, 2, 2]].numpy())
    assert main([*argv, "--out", str(tmp_path / "b"), "--distortion", "0,0"]) == 2
    assert "got 2 values in '0,0'" in one_line_error()
    assert not (tmp_path / "b").exists()
