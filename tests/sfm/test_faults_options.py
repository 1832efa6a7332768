"""Fault injection: options checked before work, options that do not apply, the CLI's surface.

Bad options stop before any work with one line; an option that does not apply to
the chosen data is an error; every option has help; evaluate's KITTI crops,
caps and baseline are what they say; the console script works on a base install
(no Pillow) and says what to install where it needs Pillow; under torchrun only
rank 0 prints.
"""

import argparse
import dataclasses
import importlib.util
import json
import os
import pathlib
import re
import subprocess
import sys

import pytest
import torch

import depthnormal
from depthnormal.sfm import TrainConfig, load_checkpoint, save_checkpoint, save_config, train
from depthnormal.sfm import evaluate as evaluate_module
from depthnormal.sfm.cli import build_parser, main
from depthnormal.sfm.data import prepare_kitti

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def kitti(raw_tree, kitti_size, tmp_path_factory):
    """``(raw root, prepared root, checkpoint)``: a tiny run trained on prepared KITTI trees."""
    root, _, _ = raw_tree
    base = tmp_path_factory.mktemp("kitti")
    prepared = base / "prepared"
    prepare_kitti(root, prepared, height=kitti_size[0], width=kitti_size[1], val_fraction=0.5)
    config = TrainConfig(
        data="kitti",
        data_dir=str(prepared),
        height=kitti_size[0],
        width=kitti_size[1],
        net_width=0.125,
        stage1_steps=2,
        stage2_steps=1,
        batch_size=2,
        val_every=0,
        preview_every=0,
        out_dir=str(base / "run"),
    )
    return root, prepared, train(config, progress=False).checkpoint


# ---------------------------------------------------------------- checked before work


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--log-every", "0"], "log_every must be >= 1, got 0"),
        (["--max-ratio", "0.5"], "max_ratio must be a finite number > 1.0, got 0.5"),
        (["--checkpoint-every", "-1"], "checkpoint_every must be >= 0, got -1"),
        (["--num-workers", "-2"], "num_workers must be >= 0, got -2"),
        (["--max-minutes", "0"], "max_minutes must be positive or None, got 0.0"),
        (["--beta1", "1"], "beta1 and beta2 must lie in [0, 1), got 1.0 and 0.999"),
    ],
)
def test_bad_options_stop_before_any_work(options, message, tiny_train, tmp_path, one_line_error):
    run = tmp_path / "run"
    assert main(tiny_train(run, *options)) == 2
    assert message in one_line_error()
    assert not run.exists()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            ["--frame-stride", "2"],
            "--frame-stride applies only to --data synthetic and frames, not --data kitti",
        ),
        (["--family", "room"], "--family applies only to --data synthetic, not --data kitti"),
        (
            ["--frame-stride", "1", "--train-sequences", "4"],
            "--train-sequences applies only to --data synthetic; --frame-stride applies only to "
            "--data synthetic and frames, not --data kitti",
        ),
    ],
)
def test_synthetic_options_with_kitti_data_are_errors(options, message, tmp_path, one_line_error):
    run = tmp_path / "run"
    argv = ["train", "--data", "kitti", "--data-dir", str(tmp_path), *options, "--out-dir", str(run)]
    assert main(argv) == 2
    assert message in one_line_error()
    assert not run.exists()


def test_switching_the_data_of_a_config_json_drops_the_other_datas_fields(tmp_path):
    from depthnormal.sfm.commands import _config_from_args

    synthetic = save_config(tmp_path / "synthetic.json", TrainConfig(family="mixed", frame_stride=2))
    kitti = save_config(tmp_path / "kitti.json", TrainConfig(data="kitti", data_dir="prepared"))

    def parse(*argv):
        return _config_from_args(build_parser().parse_args(["train", *argv]))

    to_kitti = parse("--config", str(synthetic), "--data", "kitti", "--data-dir", "prepared")
    assert (to_kitti.family, to_kitti.frame_stride, to_kitti.data_dir) == ("street", 1, "prepared")
    to_synthetic = parse("--config", str(kitti), "--data", "synthetic", "--family", "room")
    assert (to_synthetic.data_dir, to_synthetic.family) == (None, "room")


def test_a_data_dir_without_kitti_data_is_an_error(tmp_path, one_line_error):
    run = tmp_path / "run"
    assert main(["train", "--data-dir", str(tmp_path), "--out-dir", str(run)]) == 2
    assert "--data-dir applies only to --data kitti" in one_line_error()
    assert not run.exists()


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_device_cuda_without_cuda_stops_before_any_work(tiny_train, tmp_path, one_line_error):
    run = tmp_path / "run"
    assert main(tiny_train(run, "--device", "cuda")) == 2
    assert "device 'cuda' was asked for, but" in one_line_error()
    assert not run.exists()


@pytest.mark.parametrize("flag", ["--compile", "--compile-objective"])
def test_compiling_where_torch_compile_cannot_work_stops_before_any_work(
    flag, tiny_train, tmp_path, monkeypatch, one_line_error
):
    def broken_compile(fn, *args, **kwargs):
        def run(*inputs):
            raise RuntimeError("No working C++ compiler found\n(a long inductor traceback)")

        return run

    monkeypatch.setattr(torch, "compile", broken_compile)
    run = tmp_path / "run"
    assert main(tiny_train(run, flag)) == 2
    message = one_line_error()
    assert f"{flag} was asked for, but torch.compile does not work here" in message
    assert "(No working C++ compiler found)" in message  # the first line of what torch raised
    assert f"run without {flag}" in message
    assert not run.exists()


def test_unknown_devices_are_refused(tmp_path, capsys, one_line_error):
    with pytest.raises(SystemExit) as exc:
        main(["train", "--device", "tpu"])
    assert exc.value.code == 2
    assert "argument --device: invalid choice: 'tpu'" in capsys.readouterr().err
    config = tmp_path / "config.json"
    save_config(config, TrainConfig())
    config.write_text(config.read_text().replace('"device": "cpu"', '"device": "tpu"'))
    assert main(["train", "--config", str(config), "--out-dir", str(tmp_path / "run")]) == 2
    assert "device must be one of ('cpu', 'cuda'), got 'tpu'" in one_line_error()
    assert not (tmp_path / "run").exists()


def test_a_config_file_holding_a_json_list_is_one_line(tmp_path, one_line_error):
    listed = tmp_path / "config.json"
    listed.write_text(json.dumps([TrainConfig().to_dict()]))
    assert main(["train", "--config", str(listed), "--out-dir", str(tmp_path / "run")]) == 2
    assert one_line_error() == (
        f"depthnormal train: error: {listed} is not a depthnormal config.json "
        "(it holds a JSON list, not an object)"
    )


def test_options_that_apply_to_other_data_are_errors_in_the_configuration_too():
    frames_or_synthetic = r"^frame_stride applies only to data='synthetic' or 'frames', not data='kitti'"
    with pytest.raises(ValueError, match=frames_or_synthetic):
        TrainConfig(data="kitti", data_dir="prepared", frame_stride=2)
    with pytest.raises(ValueError, match=r"^data_dir applies only to data='kitti'"):
        TrainConfig(data_dir="prepared")
    TrainConfig(data="kitti", data_dir="prepared")  # the defaults of the synthetic fields are fine


# ---------------------------------------------------------------- the command line itself


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"depthnormal {depthnormal.__version__}\n"


def subcommands():
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {"depthnormal": parser, **action.choices}


@pytest.mark.parametrize("name", sorted(subcommands()))
def test_every_option_has_help_choices_and_a_readable_metavar(name):
    parser = subcommands()[name]
    text = " ".join(parser.format_help().split())
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        label = action.option_strings[0] if action.option_strings else action.dest
        assert action.help, f"{name} {label} has no help"
        assert len(action.help) > 10, f"{name} {label}: help {action.help!r}"
        if action.choices is not None:
            assert "{" + ",".join(map(str, action.choices)) + "}" in text, (
                f"{name} {label}: choices not listed"
            )
        metavar = action.metavar
        if action.nargs != 0 and action.choices is None:
            assert isinstance(metavar, str), f"{name} {label} has no metavar"
            assert re.fullmatch(r"[A-Z][A-Z0-9_]*", metavar), f"{name} {label}: metavar {metavar!r}"
            assert not metavar.startswith(("TRAIN_", "OBJECTIVE_")), f"{name} {label}: metavar {metavar!r}"
    # Help text of the dataclass options comes from their documentation.
    if name == "train":
        assert "--seed N seed of the weights and of the batch order. (default: 0)" in text
        assert "--frame-stride N frames between neighboring frames of a synthetic snippet" in text


def test_evaluate_help_names_both_crops_unambiguously(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "2000")  # no wrapping inside "kitti-eigen"
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--crop {garg,eigen-0.3324,none}" in text
    assert "default: garg on kitti-eigen" in text
    assert "garg: rows 153-371 of 375" in text
    assert "eigen-0.3324: rows 124-342 of 375" in text
    assert "monodepth2 calls the garg crop its 'eigen' split" in text


def test_the_console_script_works_without_pillow_and_says_what_to_install(
    kitti, tiny_train, tmp_path, monkeypatch, capsys, one_line_error
):
    root, prepared, checkpoint = kitti
    monkeypatch.setitem(sys.modules, "PIL", None)  # a base install: no Pillow
    monkeypatch.setitem(sys.modules, "PIL.Image", None)
    out = tmp_path / "render"
    assert main(["render", "--frames", "1", "--height", "16", "--width", "48", "--out", str(out)]) == 0
    assert (out / "panel.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    needs = "needs Pillow, which is not installed: pip install 'depthnormal[sfm]'"
    for argv in (
        ["prepare-kitti", str(root), str(tmp_path / "prepared")],
        ["train", "--data", "kitti", "--data-dir", str(prepared), "--out-dir", str(tmp_path / "run")],
        ["evaluate", str(checkpoint), "--data", "kitti-val", "--data-dir", str(prepared), "--out", str(out)],
    ):
        assert main(argv) == 2
        assert needs in one_line_error()
    assert not (tmp_path / "prepared").exists()
    assert not (tmp_path / "run").exists()
    assert not (out / "eval_kitti-val").exists()
    # Synthetic training and evaluation need no Pillow either.
    run = tmp_path / "synthetic"
    assert main(tiny_train(run, "--stage1-steps", "1", "--stage2-steps", "1")) == 0
    assert main(["evaluate", str(run / "checkpoint.pt"), "--scenes", "1"]) == 0


def test_under_torchrun_only_rank_0_prints(tiny_flags, tmp_path):
    run = tmp_path / "run"
    flags = tiny_flags
    flags[flags.index("--stage1-steps") + 1] = "2"
    flags[flags.index("--stage2-steps") + 1] = "1"
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_port", "29563"]
    cmd += ["-m", "depthnormal.sfm.cli", "train", *flags, "--batch-size", "2", "--out-dir", str(run)]
    done = subprocess.run(
        cmd, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"), timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    lines = [line for line in done.stdout.splitlines() if "trained" in line]
    assert len(lines) == 1, done.stdout
    assert re.fullmatch(
        rf"trained 3 steps in [\d.]+ min; checkpoint: {re.escape(str(run))}/checkpoint.pt", lines[0]
    )
    assert "None" not in done.stdout


# ---------------------------------------------------------------- evaluate


def test_evaluate_on_synthetic_scenes_works_for_a_kitti_checkpoint(kitti, tmp_path, capsys):
    _, _, checkpoint = kitti
    assert main(["evaluate", str(checkpoint), "--scenes", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| constant (median-scaled) |" in out
    saved = json.loads((tmp_path / "eval_synthetic" / "metrics.json").read_text())
    assert saved["info"]["scenes"] == 1
    assert "train_mean_depth" not in saved["info"]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            ["--data", "kitti-val", "--data-dir", "p", "--scenes", "2"],
            "--scenes applies only to --data synthetic",
        ),
        (["--crop", "garg"], "--crop applies only to --data kitti-eigen and kitti-val, not --data synthetic"),
        (["--data-dir", "p"], "--data-dir applies only to --data kitti-eigen and kitti-val"),
        (["--data", "kitti-val", "--data-dir", "p", "--file-list", "f"], "--file-list applies only to"),
        (["--data", "kitti-eigen", "--data-dir", "p"], "--data kitti-eigen needs --data-dir"),
        (["--min-depth", "50", "--max-depth", "40"], "--min-depth must be below --max-depth"),
    ],
)
def test_evaluate_options_that_do_not_apply_are_errors(
    stage1_run, options, message, tmp_path, one_line_error
):
    assert main(["evaluate", str(stage1_run.checkpoint), *options, "--out", str(tmp_path)]) == 2
    assert message in one_line_error()
    assert not list(tmp_path.iterdir())


def test_kitti_val_takes_the_depth_caps_and_labels_its_baseline(kitti, tmp_path, capsys):
    _, prepared, checkpoint = kitti
    results = {}
    for cap in ("80", "20"):
        out = tmp_path / cap
        argv = [
            "evaluate",
            str(checkpoint),
            "--data",
            "kitti-val",
            "--data-dir",
            str(prepared),
            "--out",
            str(out),
        ]
        assert main([*argv, "--max-depth", cap, "--min-depth", "0.5"]) == 0
        results[cap] = json.loads((out / "eval_kitti-val" / "metrics.json").read_text())
    capsys.readouterr()
    assert (results["20"]["info"]["max_depth"], results["20"]["info"]["min_depth"]) == (20.0, 0.5)
    assert results["20"]["results"]["model"] != results["80"]["results"]["model"]
    # No hard-coded "train-set mean": the constant is labelled as what it is.
    assert set(results["80"]["results"]) == {"model", "constant (median-scaled)"}
    assert results["80"]["info"]["crop"].startswith("none")


@pytest.mark.parametrize(("option", "crop"), [([], "garg"), (["--crop", "eigen-0.3324"], "eigen")])
def test_kitti_eigen_defaults_to_the_garg_crop(kitti, option, crop, tmp_path, monkeypatch, capsys):
    root, _, checkpoint = kitti
    seen = []
    real = evaluate_module.depth_metrics

    def spy(*args, **kwargs):
        seen.append(kwargs["crop"])
        return real(*args, **kwargs)

    monkeypatch.setattr(evaluate_module, "depth_metrics", spy)
    file_list = tmp_path / "eigen.txt"
    file_list.write_text("2011_09_26/2011_09_26_drive_0002_sync/image_02/data/0000000001.png\n")
    argv = ["evaluate", str(checkpoint), "--data", "kitti-eigen", "--data-dir", str(root)]
    assert main([*argv, "--file-list", str(file_list), "--out", str(tmp_path), *option]) == 0
    assert set(seen) == {crop}
    info = json.loads((tmp_path / "eval_kitti-eigen" / "metrics.json").read_text())["info"]
    assert info["crop"].startswith(f"{option[1] if option else 'garg'}: rows ")


def test_the_kitti_example_defaults_to_the_garg_crop():
    spec = importlib.util.spec_from_file_location("kitti_pipeline", ROOT / "examples" / "kitti_pipeline.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    args = example.build_parser().parse_args(["--raw", "raw", "--eigen-list", "list.txt"])
    assert args.crop == "garg"
    assert example.KITTI_CROPS[args.crop] == "garg"
    assert (
        example.build_parser().parse_args(["--raw", "r", "--eigen-list", "l", "--crop", "eigen-0.3324"]).crop
    )


def test_a_checkpoint_edited_to_claim_kitti_data_evaluates_on_synthetic_scenes(stage1_run, tmp_path):
    state = load_checkpoint(stage1_run.checkpoint)
    state["config"] = dataclasses.asdict(
        dataclasses.replace(
            TrainConfig.from_dict(state["config"]),
            data="kitti",
            data_dir="prepared",
            train_sequences=48,
            frames_per_sequence=10,
            val_sequences=4,
        )
    )
    edited = save_checkpoint(tmp_path / "kitti.pt", state)
    assert main(["evaluate", str(edited), "--scenes", "1"]) == 0
