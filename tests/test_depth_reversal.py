"""The depth-reversal check of trained runs (benchmarks.depth_reversal)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from benchmarks import depth_ambiguity, depth_reversal
from benchmarks.hand_held import hand_held_video
from depthnormal.metrics import depth_order
from depthnormal.sfm import TrainConfig, save_checkpoint
from depthnormal.sfm.step import build_models


def test_reversing_twice_gives_the_depth_back_and_reverses_its_order() -> None:
    depth = 2.0 + torch.rand(2, 1, 6, 8, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    fixation = torch.tensor([2.5, 2.8], dtype=torch.float64).view(2, 1, 1, 1)  # depth < 2 fixation: no clamp
    reversed_depth = depth_ambiguity.mirrored_depth(depth, fixation)
    assert torch.allclose(depth_ambiguity.mirrored_depth(reversed_depth, fixation), depth, rtol=1e-12)
    assert float(depth_order(reversed_depth, depth)) == pytest.approx(-1.0)
    # The fixated depth is its own reflection.
    assert float(depth_ambiguity.mirrored_depth(torch.tensor(2.5), 2.5)) == pytest.approx(2.5)


def test_on_a_room_the_true_depth_explains_the_frames_better_than_its_reversal() -> None:
    video = hand_held_video(0, frames=30, speed=1.0, static=0, size=(48, 64))
    batch = depth_ambiguity.snippets(video, 6, [6, 12, 17], size=(48, 64))
    depth = batch["depth"] / batch["depth"].mean(dim=(-2, -1), keepdim=True)
    poses = batch["poses"].clone()
    poses[..., :3, 3] /= batch["depth"].mean(dim=(-2, -1)).view(-1, 1, 1)  # the normalized depth's scale
    check = depth_reversal.reversal_check(depth, poses, batch, steps=40)
    assert check.own < 0.97 * check.reversed
    assert float(depth_order(check.reversed_depth, depth)) < -0.9


def test_the_rows_score_a_saved_run_and_its_reversal(tmp_path: Path) -> None:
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
    # The fitted loss is no higher than the loss at the run's own poses.
    batch = depth_ambiguity.snippets(video, 4, depth_ambiguity.spaced_targets(video, 4, 0, 2))
    depth, poses = depth_reversal.run_depth_and_poses(checkpoint, batch)
    with torch.no_grad():
        assert float(own) <= float(depth_ambiguity.photometric(batch, depth, poses)) + 5e-5
