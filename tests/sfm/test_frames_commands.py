"""``depthnormal train / evaluate / predict`` on a frames folder, through the command line."""

import json
import shutil

import numpy as np
import pytest
import torch
from PIL import Image

from depthnormal.sfm import DispNet, TrainConfig, load_checkpoint, load_config, save_config
from depthnormal.sfm.cli import main
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.evaluate import constant_predictor, evaluate_dataset, evaluate_predictor
from depthnormal.sfm.predict import predict_depth
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames

H, W = 32, 96  # the frames as stored
SIZE = ("--height", "24", "--width", "72")  # the training size
TINY = ("--net-width", "0.125", "--stage1-steps", "2", "--stage2-steps", "1", "--val-every", "0",
        "--preview-every", "0", "--checkpoint-every", "0", "--no-progress")  # fmt: skip


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    """A 6-frame room video with its calibration.txt and ground truth (.npy and 16-bit PNG)."""
    return write_frames(tmp_path_factory.mktemp("video"), render_sequence("room", 2, 6, height=H, width=W))


def train_argv(frames, run, *more):
    return [
        "train",
        "--data",
        "frames",
        "--data-dir",
        str(frames),
        *SIZE,
        *TINY,
        "--out-dir",
        str(run),
        *more,
    ]


@pytest.fixture(scope="module")
def run(video, tmp_path_factory):
    """A run trained on the video (calibration.txt found beside the frames), strides 1 and 2."""
    out = tmp_path_factory.mktemp("run") / "run"
    assert main(train_argv(video.frames, out, "--frame-strides", "1", "2", "--static-threshold", "0")) == 0
    return out


def _disp_net(run):
    state = load_checkpoint(run / "checkpoint.pt")
    net = DispNet(width=state["config"]["net_width"])
    net.load_state_dict(state["disp_net"])
    return net.eval()


def test_train_on_frames_keeps_the_options_in_config_and_checkpoint(run, video):
    config = load_config(run / "config.json")
    assert (config.data, config.data_dir, config.frame_strides) == ("frames", str(video.frames), (1, 2))
    assert (config.static_threshold, config.intrinsics, config.calibration) == (0.0, None, None)
    assert TrainConfig.from_dict(load_checkpoint(run / "checkpoint.pt")["config"]) == config
    steps = [line.split(",")[0] for line in (run / "train.csv").read_text().splitlines()[1:]]
    assert steps == ["1", "2", "3"]


def test_train_with_given_intrinsics_or_calibration(video, tmp_path):
    K = video.calibration.read_text().splitlines()[1].split()
    assert (
        main(
            train_argv(
                video.frames,
                tmp_path / "a",
                "--intrinsics",
                ",".join(K),
                "--frame-stride",
                "2",
                "--batch-size",
                "2",
            )
        )
        == 0
    )
    assert load_config(tmp_path / "a" / "config.json").intrinsics == ",".join(K)
    shutil.copy(video.calibration, tmp_path / "cam.txt")
    assert main(train_argv(video.frames, tmp_path / "b", "--calibration", str(tmp_path / "cam.txt"))) == 0


@pytest.mark.parametrize(
    ("more", "message"),
    [
        (("--intrinsics", "100,100,,12"), "cx is missing in '100,100,,12'"),
        (("--intrinsics", "1,1,1,1", "--calibration", "c.txt"), "give intrinsics or calibration, not both"),
        (
            ("--frame-stride", "2", "--frame-strides", "1", "2"),
            "give frame_stride or frame_strides, not both",
        ),
        (("--family", "room"), "--family applies only to --data synthetic, not --data frames"),
        (
            ("--intrinsics", "1,1,1,1000"),
            "principal point (cx, cy) = (1, 1000) lies outside the 32x96 frames",
        ),
        (("--frame-strides", "3"), "has 6 frames; a snippet of 3 frames at stride 3 needs 7"),
    ],
)
def test_bad_frames_options_stop_before_any_work(video, tmp_path, more, message, one_line_error):
    assert main(train_argv(video.frames, tmp_path / "run", *more)) == 2
    assert message in one_line_error()
    assert not (tmp_path / "run").exists()


def test_frames_options_with_other_data_are_errors(tmp_path, one_line_error):
    argv = [
        "train",
        "--intrinsics",
        "1,1,1,1",
        "--static-threshold",
        "0.003",
        "--out-dir",
        str(tmp_path / "r"),
    ]
    assert main(argv) == 2
    assert (
        "--intrinsics, --static-threshold apply only to --data frames, not --data synthetic"
        in one_line_error()
    )
    argv = [
        "train",
        "--data",
        "kitti",
        "--data-dir",
        "p",
        "--frame-strides",
        "1",
        "2",
        "--out-dir",
        str(tmp_path),
    ]
    assert main(argv) == 2
    assert "--frame-strides applies only to --data frames, not --data kitti" in one_line_error()
    assert main(["train", "--data", "frames", "--out-dir", str(tmp_path / "r")]) == 2
    assert "data='frames' needs data_dir (the frames folder)" in one_line_error()
    assert not (tmp_path / "r").exists()


def test_malformed_frames_folders_are_one_line_errors(video, tmp_path, one_line_error):
    odd = tmp_path / "odd"
    shutil.copytree(video.frames, odd)
    Image.new("RGB", (W, H + 1)).save(odd / "000004.png")
    assert main(train_argv(odd, tmp_path / "run")) == 2
    assert f"{odd / '000004.png'}: is 33x96 (HxW), but the other frames" in one_line_error()
    one = tmp_path / "one"
    one.mkdir()
    shutil.copy(video.frames / "000000.png", one)
    shutil.copy(video.calibration, one)
    assert main(train_argv(one, tmp_path / "run")) == 2
    assert f"{one}: has 1 frame; a snippet of 3 frames at stride 1 needs 3" in one_line_error()
    assert not (tmp_path / "run").exists()


# ---------------------------------------------------------------- evaluate


def test_evaluate_on_frames_is_the_evaluation_of_the_library(run, video, tmp_path, capsys):
    argv = ["evaluate", str(run / "checkpoint.pt"), "--data", "frames", "--data-dir", str(video.frames)]
    assert main([*argv, "--depth-dir", str(video.depth), "--max-depth", "6", "--out", str(tmp_path)]) == 0
    assert "| constant (median-scaled) |" in capsys.readouterr().out
    saved = json.loads((tmp_path / "eval_frames" / "metrics.json").read_text())
    assert saved["info"]["depth_dir"] == str(video.depth)
    assert saved["info"]["max_depth"] == 6.0
    data = FrameFolderEvaluation(video.frames, video.depth)
    model = evaluate_dataset(_disp_net(run), data, input_size=(24, 72), max_depth=6.0)
    constant = evaluate_predictor(constant_predictor(1.0), data, max_depth=6.0)
    for name in ("abs_rel", "a1", "normal_median"):
        assert saved["results"]["model"][name] == pytest.approx(model[name], rel=1e-6)
        assert saved["results"]["constant (median-scaled)"][name] == pytest.approx(constant[name], rel=1e-6)
    assert saved["results"]["model"]["images"] == 6


def test_evaluate_reads_16_bit_png_ground_truth_with_its_scale(run, video, tmp_path, one_line_error):
    argv = ["evaluate", str(run / "checkpoint.pt"), "--data", "frames", "--data-dir", str(video.frames)]
    png = [*argv, "--depth-dir", str(video.depth_png), "--out", str(tmp_path)]
    assert main(png) == 2
    assert "000000.png: a 16-bit PNG depth map needs a depth scale" in one_line_error()
    assert main([*png, "--depth-scale", "1000"]) == 0
    from_png = json.loads((tmp_path / "eval_frames" / "metrics.json").read_text())["results"]["model"]
    assert main([*argv, "--depth-dir", str(video.depth), "--out", str(tmp_path / "npy")]) == 0
    from_npy = json.loads((tmp_path / "npy" / "eval_frames" / "metrics.json").read_text())["results"]["model"]
    assert from_png["abs_rel"] == pytest.approx(from_npy["abs_rel"], abs=1e-3)  # millimetre rounding only


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            ["--data", "frames", "--data-dir", "f"],
            "--data frames needs --data-dir (the frames) and --depth-dir",
        ),
        (["--depth-dir", "d"], "--depth-dir applies only to --data frames, not --data synthetic"),
        (["--data", "kitti-val", "--data-dir", "p", "--depth-scale", "5"], "--depth-scale applies only to"),
        (["--intrinsics", "1,1,1,1"], "--intrinsics applies only to --data frames"),
    ],
)
def test_evaluate_frames_options_that_do_not_apply(run, options, message, tmp_path, one_line_error):
    assert main(["evaluate", str(run / "checkpoint.pt"), *options, "--out", str(tmp_path)]) == 2
    assert message in one_line_error()
    assert not list(tmp_path.iterdir())


def test_evaluate_names_a_bad_ground_truth_file(run, video, tmp_path, one_line_error):
    depth = tmp_path / "depth"
    shutil.copytree(video.depth, depth)
    np.save(depth / "000003.npy", np.ones((H - 1, W), dtype=np.float32))
    argv = ["evaluate", str(run / "checkpoint.pt"), "--data", "frames", "--data-dir", str(video.frames)]
    assert main([*argv, "--depth-dir", str(depth), "--out", str(tmp_path / "e")]) == 2
    assert (
        f"{depth / '000003.npy'}: ground-truth depth must have its frame's shape (32, 96)" in one_line_error()
    )
    (depth / "000003.npy").rename(depth / "frame3.npy")
    assert main([*argv, "--depth-dir", str(depth), "--out", str(tmp_path / "e")]) == 2
    assert "frame3.npy: matches no frame: no frame3.png" in one_line_error()


# ---------------------------------------------------------------- predict


def test_predict_writes_depth_and_normals_for_every_frame(run, video, tmp_path, capsys):
    out = tmp_path / "pred"
    assert (
        main(["predict", str(run / "checkpoint.pt"), "--data-dir", str(video.frames), "--out", str(out)]) == 0
    )
    assert "Depth is relative" in capsys.readouterr().out
    net = _disp_net(run)
    for name in video.names:
        depth = np.load(out / "depth" / f"{name}.npy")
        image = torch.from_numpy(np.asarray(Image.open(video.frames / f"{name}.png"), dtype=np.float32) / 255)
        expected = predict_depth(net, image.permute(2, 0, 1), (24, 72))[0].numpy()
        assert depth.shape == (H, W)
        assert np.allclose(depth, expected, rtol=1e-5)
        for folder in ("depth_color", "normals"):
            assert np.asarray(Image.open(out / folder / f"{name}.png")).shape == (H, W, 3)


def test_predict_refuses_what_it_cannot_do(run, video, tmp_path, one_line_error):
    argv = ["predict", str(run / "checkpoint.pt"), "--data-dir"]
    frames = tmp_path / "frames"
    shutil.copytree(video.frames, frames)
    (frames / "calibration.txt").unlink()
    assert main([*argv, str(frames), "--out", str(tmp_path / "a")]) == 2
    assert "no intrinsics: give them" in one_line_error()
    assert not (tmp_path / "a").exists()
    assert main([*argv, str(frames), "--out", str(tmp_path / "a"), "--no-normals"]) == 0
    assert not (tmp_path / "a" / "normals").exists()
    assert main([*argv, str(frames), "--out", str(tmp_path / "a"), "--no-normals"]) == 2
    assert "exists and is not empty: choose another folder, or give --overwrite" in one_line_error()
    assert (
        main([*argv, str(frames), "--out", str(tmp_path / "b"), "--no-normals", "--intrinsics", "1,1,1,1"])
        == 2
    )
    assert "leave them out with --no-normals" in one_line_error()


# ---------------------------------------------------------------- configurations from before the frames data


def test_configurations_without_the_frames_fields_still_load(tmp_path, stage1_run):
    old = TrainConfig(seed=4).to_dict()
    for name in ("intrinsics", "calibration", "frame_strides", "static_threshold"):
        del old[name]
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"format": 3, "depthnormal_version": "0.1.0", **old}))
    assert load_config(path) == TrainConfig(seed=4)
    state = torch.load(stage1_run.checkpoint, weights_only=True)
    for name in ("intrinsics", "calibration", "frame_strides", "static_threshold"):
        del state["config"][name]
    torch.save(state, tmp_path / "old.pt")
    assert TrainConfig.from_dict(load_checkpoint(tmp_path / "old.pt")["config"]) == stage1_run_config(
        stage1_run
    )
    save_config(tmp_path / "again.json", TrainConfig(data="frames", data_dir="v", frame_strides=(1, 4)))
    assert load_config(tmp_path / "again.json").frame_strides == (1, 4)


def stage1_run_config(result):
    return load_config(result.checkpoint.parent / "config.json")
