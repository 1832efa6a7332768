"""The reversal check that ends ``train --data frames``, and ``evaluate``/``predict`` following its record."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from depthnormal.metrics import depth_order
from depthnormal.sfm import load_checkpoint, save_checkpoint
from depthnormal.sfm.cli import main
from depthnormal.sfm.reversal import ReversalCheck, reverse_depth
from depthnormal.sfm.reversal_command import CHECK_DEFAULTS, check_run_frames
from depthnormal.sfm.reversal_record import REVERSAL_FILE, checkpoint_digest, depth_orientation, write_check
from depthnormal.sfm.rundir import RUN_FILES
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames

TINY = ["--net-width", "0.125", "--stage1-steps", "2", "--stage2-steps", "1", "--val-every", "0",
        "--preview-every", "0", "--checkpoint-every", "0", "--no-progress"]  # fmt: skip
FRAMES = ["--data", "frames", "--height", "24", "--width", "72"]
PREFERS_REVERSAL = ReversalCheck(0.2, 0.1, torch.ones(1, 1, 1, 1))
KEEPS = ReversalCheck(0.1, 0.2, torch.ones(1, 1, 1, 1))


@pytest.fixture(scope="module")
def short_video(tmp_path_factory):
    """A 6-frame room video: too short for the check's stride of 16."""
    return write_frames(tmp_path_factory.mktemp("short"), render_sequence("room", 2, 6, height=24, width=72))


@pytest.fixture(scope="module")
def short_run(short_video, tmp_path_factory) -> tuple[Path, str]:
    """A tiny run on the short video and what its training printed (no check: the video is too short)."""
    out = tmp_path_factory.mktemp("run") / "run"
    argv = ["train", *FRAMES, "--data-dir", str(short_video.frames), *TINY, "--out-dir", str(out)]
    printed = io.StringIO()  # a module fixture has no capsys
    with contextlib.redirect_stdout(printed):
        assert main(argv) == 0
    return out, printed.getvalue()


def _copy_run(run: Path, to: Path) -> Path:
    shutil.copytree(run, to)
    return to / "checkpoint.pt"


def _evaluate(checkpoint: Path, video, out: Path, *options: str) -> dict:
    argv = ["evaluate", str(checkpoint), "--data", "frames", "--data-dir", str(video.frames)]
    argv += ["--depth-dir", str(video.depth), "--max-depth", "6"]
    assert main([*argv, *options, "--out", str(out)]) == 0
    return json.loads((out / "eval_frames" / "metrics.json").read_text())


def _record(check: ReversalCheck, checkpoint: Path) -> Path:
    return write_check(check, checkpoint, checkpoint.parent, data_dir=None, **CHECK_DEFAULTS)


# ------------------------------------------------------------ the check at the end of training


def test_training_on_frames_ends_with_the_check_recorded_beside_the_checkpoint(
    short_video, tmp_path, capsys, monkeypatch
) -> None:
    small = {"stride": 2, "snippets": 2, "steps": 3}  # what the 6-frame video allows, quickly
    for name, value in small.items():
        monkeypatch.setitem(CHECK_DEFAULTS, name, value)
    out = tmp_path / "run"
    argv = ["train", *FRAMES, "--data-dir", str(short_video.frames), *TINY, "--out-dir", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    record = json.loads((out / REVERSAL_FILE).read_text())
    assert record["checkpoint_sha256"] == checkpoint_digest(out / "checkpoint.pt")
    check = check_run_frames(out / "checkpoint.pt", **small)  # the command's own check, again
    assert (record["own"], record["reversed"]) == pytest.approx((check.own, check.reversed), rel=1e-9)
    assert record["prefers_reversal"] == check.prefers_reversal
    assert {name: record[name] for name in small} == small
    assert f"the run's depth {check.own:.4f}, its reversal {check.reversed:.4f}" in printed
    assert f"wrote {out / REVERSAL_FILE}" in printed
    # --overwrite clears the old run's record with its other files; --no-check-reversal writes none
    assert REVERSAL_FILE in RUN_FILES
    assert main([*argv, "--overwrite", "--no-check-reversal"]) == 0
    assert (out / "checkpoint.pt").is_file()
    assert not (out / REVERSAL_FILE).exists()
    assert "reversal check" not in capsys.readouterr().out


def test_a_video_too_short_for_the_check_keeps_its_run_and_says_so(short_run) -> None:
    run, printed = short_run
    assert (run / "checkpoint.pt").is_file()
    assert not (run / REVERSAL_FILE).exists()
    assert "reversal check skipped: " in printed
    assert "at stride 16" in printed
    assert f"depthnormal check-reversal {run / 'checkpoint.pt'} --stride N" in printed


def test_synthetic_training_runs_no_check(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    synthetic = ["--height", "24", "--width", "72", "--train-sequences", "1", "--frames-per-sequence", "4"]
    assert (
        main(["train", *synthetic, "--val-sequences", "0", "--batch-size", "2", *TINY, "--out-dir", str(out)])
        == 0
    )
    assert not (out / REVERSAL_FILE).exists()
    assert "reversal check" not in capsys.readouterr().out


# ------------------------------------------------------------ evaluate and predict follow the record


def test_evaluate_follows_the_check_recorded_for_its_checkpoint(short_run, short_video, tmp_path, capsys):
    checkpoint = _copy_run(short_run[0], tmp_path / "run")
    unchecked = _evaluate(checkpoint, short_video, tmp_path / "unchecked")
    assert "no reversal check beside the checkpoint" in capsys.readouterr().out
    reversed_ = _evaluate(checkpoint, short_video, tmp_path / "reversed", "--reverse-depth")
    _record(PREFERS_REVERSAL, checkpoint)
    followed = _evaluate(checkpoint, short_video, tmp_path / "followed")
    assert "the model's depth reversed: the run's reversal check prefers it" in capsys.readouterr().out
    assert followed["results"] == reversed_["results"]
    assert followed["results"]["model"] != unchecked["results"]["model"]
    assert followed["info"]["depth"].startswith("reversed about each image's median inverse depth (the run's")
    as_trained = _evaluate(checkpoint, short_video, tmp_path / "as_trained", "--as-trained")
    assert as_trained["results"] == unchecked["results"]
    assert as_trained["info"]["depth"] == "as trained (--as-trained)"
    _record(KEEPS, checkpoint)
    kept = _evaluate(checkpoint, short_video, tmp_path / "kept")
    assert kept["results"] == unchecked["results"]
    assert kept["info"]["depth"].startswith("as trained (the run's reversal check")
    assert "reversal check kept it" in capsys.readouterr().out


def test_a_record_of_another_checkpoint_is_ignored_with_a_note(short_run, short_video, tmp_path, capsys):
    checkpoint = _copy_run(short_run[0], tmp_path / "run")
    unchecked = _evaluate(checkpoint, short_video, tmp_path / "unchecked")
    _record(PREFERS_REVERSAL, checkpoint)
    state = load_checkpoint(checkpoint)
    save_checkpoint(checkpoint, {**state, "step": state["step"] - 1})  # another checkpoint of the run
    capsys.readouterr()
    later = _evaluate(checkpoint, short_video, tmp_path / "later")
    ignored = f"{checkpoint.parent / REVERSAL_FILE} checked another checkpoint: ignored"
    assert ignored in capsys.readouterr().out
    assert later["results"] == unchecked["results"]
    assert "depth" not in later["info"]
    record = json.loads((checkpoint.parent / REVERSAL_FILE).read_text())
    del record["checkpoint_sha256"]  # a record without a digest cannot be matched to its checkpoint
    (checkpoint.parent / REVERSAL_FILE).write_text(json.dumps(record))
    assert not depth_orientation(checkpoint).reverse


def test_a_record_that_is_not_a_check_is_an_error_naming_it(short_run, short_video, tmp_path, one_line_error):
    checkpoint = _copy_run(short_run[0], tmp_path / "run")
    (checkpoint.parent / REVERSAL_FILE).write_text("[1, 2]")
    argv = ["evaluate", str(checkpoint), "--data", "frames", "--data-dir", str(short_video.frames)]
    argv += ["--depth-dir", str(short_video.depth), "--out", str(tmp_path)]
    assert main(argv) == 2
    assert f"{checkpoint.parent / REVERSAL_FILE} is not a reversal check's record" in one_line_error()
    assert main([*argv, "--as-trained"]) == 0


def test_predict_follows_the_record_and_the_options_override_it(short_run, short_video, tmp_path, capsys):
    checkpoint = _copy_run(short_run[0], tmp_path / "run")
    argv = ["predict", str(checkpoint), "--data-dir", str(short_video.frames), "--no-normals", "--out"]
    assert main([*argv, str(tmp_path / "own")]) == 0
    _record(PREFERS_REVERSAL, checkpoint)
    assert main([*argv, str(tmp_path / "followed")]) == 0
    assert "(depth reversed)" in capsys.readouterr().out
    assert main([*argv, str(tmp_path / "as_trained"), "--as-trained"]) == 0
    for name in sorted(p.name for p in (tmp_path / "own" / "depth").glob("*.npy")):
        own, followed, as_trained = (
            torch.from_numpy(np.load(tmp_path / d / "depth" / name))[None, None]
            for d in ("own", "followed", "as_trained")
        )
        assert torch.allclose(followed, reverse_depth(own), rtol=1e-5)
        assert float(depth_order(followed, own)) == pytest.approx(-1.0)
        assert torch.equal(as_trained, own)
    with pytest.raises(SystemExit):
        main([*argv, str(tmp_path / "both"), "--as-trained", "--reverse-depth"])
    assert "not allowed with argument" in capsys.readouterr().err


def test_the_options_decide_without_reading_the_record(tmp_path) -> None:
    checkpoint = tmp_path / "checkpoint.pt"
    (tmp_path / REVERSAL_FILE).write_text("not json")  # never read
    assert depth_orientation(checkpoint, reverse_depth=True).reverse
    assert not depth_orientation(checkpoint, as_trained=True).reverse
    with pytest.raises(ValueError, match="give --reverse-depth or --as-trained, not both"):
        depth_orientation(checkpoint, reverse_depth=True, as_trained=True)
