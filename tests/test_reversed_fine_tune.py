"""Turning an inverted run round in training (benchmarks.reversed_fine_tune)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch

from benchmarks import reversed_fine_tune
from depthnormal.metrics import depth_order
from depthnormal.sfm.cli import main
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.evaluate import evaluate_dataset
from depthnormal.sfm.models import disparity_to_depth
from depthnormal.sfm.restore import read_run_checkpoint
from depthnormal.sfm.reversal import ReversedDepthNetwork
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames

TINY = ["--net-width", "0.125", "--stage1-steps", "2", "--stage2-steps", "1", "--val-every", "0",
        "--preview-every", "0", "--checkpoint-every", "0", "--no-progress"]  # fmt: skip


@pytest.fixture(scope="module")
def videos(tmp_path_factory) -> Path:
    """A run trained on a room video, beside that video and a held-out one as the study exports them."""
    out = tmp_path_factory.mktemp("videos")
    for name, seed in (("train_video", 2), ("test_video", 3)):
        write_frames(out / name, render_sequence("room", seed, 6, height=24, width=72))
    frames = str(out / "train_video" / "frames")
    argv = ["train", "--data", "frames", "--data-dir", frames, "--height", "24", "--width", "72"]
    assert main([*argv, *TINY, "--out-dir", str(out / "run")]) == 0
    return out


def test_distillation_teaches_the_network_its_reversed_depth(videos: Path) -> None:
    run = read_run_checkpoint(videos / "run" / "checkpoint.pt", resume=False, pose=True)
    student, losses = reversed_fine_tune.distil_reversal(run, 60, batch_size=2)
    assert len(losses) == 60
    assert sum(losses[-10:]) < 0.5 * sum(losses[:10])
    image = FrameFolderEvaluation(videos / "train_video" / "frames", videos / "train_video" / "depth")[0]
    x = image["image"][None]
    with torch.no_grad():
        own = disparity_to_depth(run.depth_network()(x)[0])
        wanted = disparity_to_depth(ReversedDepthNetwork(run.depth_network())(x)[0])
        learned = disparity_to_depth(student(x)[0])
    # Ranked against the run's own depth (where the student started: +1), the student's
    # has turned the reversal's way round.
    assert float(depth_order(wanted, own)) == pytest.approx(-1.0)
    assert float(depth_order(learned, own)) < 0.0


def test_the_table_scores_the_run_as_evaluate_does(videos: Path, tmp_path: Path, capsys) -> None:
    checkpoint = videos / "run" / "checkpoint.pt"
    argv = [str(checkpoint), "--videos", str(videos), "--out", str(tmp_path), "--check-stride", "2"]
    reversed_fine_tune.main([*argv, "--distil-steps", "3", "--stage1-steps", "2", "--stage2-steps", "1"])
    printed = capsys.readouterr().out
    rows = re.findall(r"^\| ([a-z].*?) +\| ([0-9.]+) +\| ([+-][0-9.]+) +\| ([0-9.]+) ", printed, re.M)
    names = [row[0] for row in rows]
    assert names[0] == "the run"
    assert names[1].startswith("its reversal")
    assert len(names) == 6
    run = read_run_checkpoint(checkpoint, resume=False).depth_network()
    evaluation = FrameFolderEvaluation(videos / "test_video" / "frames", videos / "test_video" / "depth")
    held_out = evaluate_dataset(run, evaluation, input_size=(24, 72))
    assert float(rows[0][3]) == pytest.approx(held_out["abs_rel"], abs=5e-4)
    assert (tmp_path / "fine_tuned" / "checkpoint.pt").is_file()
    assert (tmp_path / "continued" / "checkpoint.pt").is_file()
