import dataclasses
import json
import typing

import pytest

from depthnormal.losses import ObjectiveConfig
from depthnormal.sfm import PAPER, QUICK, TrainConfig, save_config
from depthnormal.sfm.cli import build_parser, main
from depthnormal.sfm.commands import _config_from_args
from depthnormal.sfm.config import Device, Family


def parse(*argv: str) -> TrainConfig:
    return _config_from_args(build_parser().parse_args(["train", *argv]))


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "--data", "kitti"], "data_dir"),
        (["train", "--data", "kitti", "--data-dir", "/nonexistent/prepared"], "train.txt not found"),
        (["train", "--height", "100"], "multiple of 8"),
        (["train", "--stage1-steps", "0", "--stage2-steps", "0"], "stage1_steps"),
        (["train", "--sequence-length", "4"], "sequence_length must be odd and >= 3, got 4"),
        (["train", "--smoothness-order", "3"], "smoothness_order"),
        (["evaluate", "/nonexistent/checkpoint.pt"], "checkpoint not found"),
        (
            ["prepare-kitti", "/nonexistent/raw", "/nonexistent/out", "--sequence-length", "2"],
            "sequence_length",
        ),
    ],
)
def test_bad_configurations_stop_with_a_clear_message(argv, message, capsys, tmp_path):
    assert main([*argv, "--out-dir", str(tmp_path)] if argv[0] == "train" else argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1
    assert not (tmp_path / "checkpoint.pt").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--family", "desert"], "argument --family: invalid choice: 'desert'"),
        (["--device", "tpu"], "argument --device: invalid choice: 'tpu'"),
        (["--data", "nyu"], "argument --data: invalid choice: 'nyu'"),
        (["--learning-rate-typo", "1e-3"], "unrecognized arguments"),
        (["--recipe", "paper", "--config", "config.json"], "not allowed with argument"),
    ],
)
def test_bad_options_are_argparse_errors(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train", *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def train_help(capsys) -> str:
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    return " ".join(capsys.readouterr().out.split())


def test_choices_come_from_the_literal_types(capsys):
    text = train_help(capsys)
    assert "--family {" + ",".join(typing.get_args(Family)) + "}" in text
    assert "--device {" + ",".join(typing.get_args(Device)) + "}" in text


def test_every_field_is_an_option(capsys):
    # Scalar TrainConfig fields and every ObjectiveConfig field (the Table 1 switches) keep their flags.
    assert parse("--no-depth-normal").objective.depth_normal is False
    assert parse("--smoothness-alpha", "0").objective.smoothness_alpha == 0.0
    assert parse("--layer-alpha", "0").objective.layer_alpha == 0.0
    assert parse("--no-normal-smoothness").objective.normal_smoothness is False
    assert parse("--gradient-weight", "0.3").objective.gradient_weight == 0.3
    assert parse("--neighbors", "4").objective.neighbors == 4
    assert parse("--no-normalize-depth", "--family", "mixed", "--max-grad-norm", "2").families == (
        "street",
        "room",
    )
    assert parse("--data-dir", "x", "--data", "kitti").data_dir == "x"
    help_text = train_help(capsys)
    for f in dataclasses.fields(ObjectiveConfig):
        assert "--" + f.name.replace("_", "-") in help_text
    for f in dataclasses.fields(TrainConfig):
        if f.name != "objective":
            assert "--" + f.name.replace("_", "-") in help_text


def test_cli_recipe_then_config_then_options(tmp_path):
    paper = parse("--recipe", "paper", "--ssim-weight", "0.5")
    assert paper == dataclasses.replace(PAPER, objective=ObjectiveConfig(ssim_weight=0.5))
    assert parse() == QUICK
    saved = save_config(tmp_path / "config.json", dataclasses.replace(PAPER, stage1_steps=11))
    # A saved config is complete: it replaces the recipe, options override it.
    loaded = parse("--config", str(saved), "--stage2-steps", "3", "--no-depth-normal")
    assert loaded == dataclasses.replace(
        PAPER, stage1_steps=11, stage2_steps=3, objective=ObjectiveConfig(depth_normal=False)
    )


def test_empty_kitti_dataset_stops_before_training(tmp_path, capsys):
    (tmp_path / "train.txt").write_text("")
    assert (
        main(["train", "--data", "kitti", "--data-dir", str(tmp_path), "--out-dir", str(tmp_path / "r")]) == 2
    )
    assert "lists no snippets" in capsys.readouterr().err


def test_cli_train_then_evaluate_synthetic(tmp_path, capsys):
    run = tmp_path / "run"
    args = [
        "train",
        "--height",
        "32",
        "--width",
        "104",
        "--train-sequences",
        "2",
        "--frames-per-sequence",
        "6",
        "--val-sequences",
        "1",
        "--net-width",
        "0.125",
        "--stage1-steps",
        "3",
        "--stage2-steps",
        "2",
        "--out-dir",
        str(run),
        "--no-progress",
        "--no-normal-smoothness",
        "--layer-alpha",
        "0",
    ]
    assert main(args) == 0
    saved = json.loads((run / "config.json").read_text())
    objective = saved["objective"]
    # the quick recipe's ...
    assert (objective["ssim_weight"], objective["smoothness_weight"], objective["normal_weight"]) == (
        0.85,
        0.01,
        0.02,
    )
    # ... and the command line's
    assert (objective["normal_smoothness"], objective["layer_alpha"]) == (False, 0.0)
    assert objective == dataclasses.asdict(
        dataclasses.replace(QUICK.objective, normal_smoothness=False, layer_alpha=0.0)
    )
    assert main(["evaluate", str(run / "checkpoint.pt"), "--scenes", "2"]) == 0
    out = capsys.readouterr().out
    assert "| model |" in out
    assert "| constant (train-set mean) |" in out
    results = json.loads((run / "eval_synthetic" / "metrics.json").read_text())["results"]
    assert set(results) == {"model", "constant (train-set mean)"}
    assert results["model"]["images"] == 2.0


def test_cli_prepare_train_and_evaluate_on_kitti_trees(raw_tree, kitti_size, tmp_path, capsys):
    root, _, _ = raw_tree
    h, w = (str(n) for n in kitti_size)
    prepared = tmp_path / "prepared"
    argv = ["prepare-kitti", str(root), str(prepared), "--height", h, "--width", w, "--val-fraction", "0.5"]
    assert main(argv) == 0
    assert "Eigen test drives" in capsys.readouterr().out
    run = tmp_path / "run"
    assert (
        main(
            [
                "train",
                "--data",
                "kitti",
                "--data-dir",
                str(prepared),
                "--height",
                h,
                "--width",
                w,
                "--net-width",
                "0.125",
                "--stage1-steps",
                "2",
                "--stage2-steps",
                "1",
                "--batch-size",
                "2",
                "--out-dir",
                str(run),
                "--no-progress",
            ]
        )
        == 0
    )
    file_list = tmp_path / "eigen.txt"
    file_list.write_text("2011_09_26/2011_09_26_drive_0002_sync/image_02/data/0000000001.png\n")
    assert (
        main(
            [
                "evaluate",
                str(run / "checkpoint.pt"),
                "--data",
                "kitti-eigen",
                "--data-dir",
                str(root),
                "--file-list",
                str(file_list),
                "--no-baseline",
            ]
        )
        == 0
    )
    assert (
        main(["evaluate", str(run / "checkpoint.pt"), "--data", "kitti-val", "--data-dir", str(prepared)])
        == 0
    )
    out = capsys.readouterr().out
    assert out.count("| model |") == 2
    assert (run / "eval_kitti-eigen" / "metrics.md").is_file()
