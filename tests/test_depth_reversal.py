"""The depth-reversal table of trained runs (benchmarks.depth_reversal)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from benchmarks import depth_ambiguity, depth_reversal
from benchmarks.hand_held import hand_held_video
from depthnormal.geometry.pose import pose_vec_to_matrix
from depthnormal.sfm import TrainConfig, save_checkpoint
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.evaluate import evaluate_dataset
from depthnormal.sfm.step import build_models
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames


def test_the_rows_score_the_truth_and_a_saved_run_and_its_reversal(tmp_path: Path) -> None:
    config = TrainConfig(net_width=0.125)
    disp_net, pose_net = build_models(config)
    checkpoint = save_checkpoint(
        tmp_path / "runs" / "tiny" / "checkpoint.pt",
        {
            "step": 0,
            "config": config.to_dict(),
            "disp_net": disp_net.state_dict(),
            "pose_net": pose_net.state_dict(),
        },
    )
    video = hand_held_video(1, frames=24, speed=1.0, static=0, size=(48, 64))
    truth, row = depth_reversal.reversal_rows([checkpoint], video, start=0, stride=4, count=2, steps=3)
    assert truth[0] == "true depth"
    assert (truth[4], truth[5]) == ("0.000", "+1.00")  # the truth, median-scaled, against itself
    assert float(truth[7]) < -0.9
    name, own, reversal, lower, _, rho, _, reversed_rho = row
    assert name == "tiny"
    assert lower == ("own" if float(own) <= float(reversal) else "reversed")
    # An untrained network's depth stays near its mean: reversing it clamps nothing and flips its order.
    assert float(reversed_rho) == pytest.approx(-float(rho), abs=0.011)
    # The refitted loss is no higher than the loss at the run's own poses.
    batch = depth_ambiguity.snippets(video, 4, depth_ambiguity.spaced_targets(video, 4, 0, 2))
    depth, check = depth_reversal.run_reversal_check(checkpoint, batch, steps=3)
    assert f"{check.own:.4f}" == own
    with torch.no_grad():
        pose_vec, _ = pose_net.eval()(batch["target"].float(), batch["sources"].float())
    poses = pose_vec_to_matrix(pose_vec.double(), "euler")
    assert check.own <= float(depth_ambiguity.photometric(batch, depth, poses)) + 1e-9


def test_the_whole_video_rows_score_every_frame_as_the_study_does(tmp_path: Path) -> None:
    config = TrainConfig(net_width=0.125)
    disp_net, _ = build_models(config)
    state = {"step": 0, "config": config.to_dict(), "disp_net": disp_net.state_dict()}
    checkpoint = save_checkpoint(tmp_path / "runs" / "tiny" / "checkpoint.pt", state)
    for name, seed in (("train_video", 1), ("test_video", 2)):
        write_frames(tmp_path / name, render_sequence("room", seed, 4, height=32, width=48), depth_png=False)
    rows = depth_reversal.whole_video_rows([checkpoint], (24, 32))
    assert [row[:2] for row in rows] == [["tiny", "train_video"], ["tiny", "test_video"]]
    for row, name in zip(rows, ("train_video", "test_video"), strict=True):
        evaluation = FrameFolderEvaluation(tmp_path / name / "frames", tmp_path / name / "depth")
        items = [evaluation[i] for i in range(len(evaluation))]
        expected = evaluate_dataset(disp_net.eval(), items, input_size=(24, 32))
        assert row[2] == f"{expected['abs_rel']:.4f}"
        assert float(row[5]) == pytest.approx(-float(row[3]), abs=0.011)  # the reversal flips the order
