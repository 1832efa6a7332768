"""The depth-reversal check (depthnormal.sfm.reversal)."""

from __future__ import annotations

import pytest
import torch

from benchmarks import depth_ambiguity
from benchmarks.hand_held import hand_held_video
from depthnormal.metrics import depth_order
from depthnormal.sfm import TrainConfig
from depthnormal.sfm.reversal import check_reversal, check_run_reversal, refitted_photometric, reverse_depth
from depthnormal.sfm.step import build_models

_K = torch.tensor([[30.0, 0.0, 15.5], [0.0, 30.0, 11.5], [0.0, 0.0, 1.0]])


def test_reversing_twice_gives_the_depth_back_and_reverses_its_order() -> None:
    depth = 2.0 + torch.rand(2, 1, 5, 7, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    fixation = torch.tensor([2.5, 2.8], dtype=torch.float64).view(2, 1, 1, 1)  # depth < 2 fixation: no clamp
    reversed_depth = reverse_depth(depth, fixation)
    assert torch.allclose(reverse_depth(reversed_depth, fixation), depth, rtol=1e-12)
    assert float(depth_order(reversed_depth, depth)) == pytest.approx(-1.0)
    # By default each image is reflected about its median inverse depth (35 pixels: one median),
    # which stays where it is.
    inverse = 1.0 / reverse_depth(depth)
    assert torch.allclose(inverse.flatten(1).median(1).values, (1.0 / depth).flatten(1).median(1).values)


def test_the_reversal_of_a_point_beyond_twice_the_fixation_is_far_not_behind_the_camera() -> None:
    depth = torch.tensor([1.0, 2.0, 5.0, 8.0]).view(1, 1, 2, 2)
    reversed_depth = reverse_depth(depth, fixation=2.0)
    assert bool((reversed_depth > 0).all())
    assert bool(reversed_depth.isfinite().all())
    assert float(reversed_depth.max()) == pytest.approx(80.0)  # a tenth of the smallest inverse depth


def test_refitting_recovers_a_pose_and_never_ends_above_its_start() -> None:
    video = hand_held_video(0, frames=30, speed=1.0, static=0, size=(48, 64))
    batch = depth_ambiguity.snippets(video, 6, [6, 12], size=(48, 64))
    args = (batch["target"], batch["sources"], batch["intrinsics"], batch["depth"])
    at_truth = refitted_photometric(*args, batch["poses"], steps=1)
    moved = batch["poses"].clone()
    moved[..., 0, 3] += 0.05  # 5 cm off sideways
    off = refitted_photometric(*args, moved, steps=1)
    refitted = refitted_photometric(*args, moved, steps=80)
    assert off > 1.1 * at_truth
    assert refitted < off
    assert refitted - at_truth < 0.5 * (off - at_truth)


def test_on_a_room_the_true_depth_explains_the_frames_better_than_its_reversal() -> None:
    video = hand_held_video(0, frames=30, speed=1.0, static=0, size=(48, 64))
    batch = depth_ambiguity.snippets(video, 6, [6, 12, 17], size=(48, 64))
    mean = batch["depth"].mean(dim=(-2, -1), keepdim=True)
    poses = batch["poses"].clone()
    poses[..., :3, 3] /= mean.view(-1, 1, 1)  # the normalized depth's scale
    check = check_reversal(
        batch["target"], batch["sources"], batch["intrinsics"], batch["depth"] / mean, poses, steps=40
    )
    assert check.own < 0.97 * check.reversed
    assert not check.prefers_reversal
    assert float(depth_order(check.reversed_depth, batch["depth"])) < -0.9


def test_a_run_is_checked_at_the_scale_it_trained_at() -> None:
    disp_net, pose_net = build_models(TrainConfig(net_width=0.125))
    frames = torch.rand(2, 3, 3, 24, 32, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    depth, check = check_run_reversal(disp_net, pose_net, frames[:, 1], frames[:, ::2], _K, steps=2)
    assert depth.dtype == torch.float64
    assert depth.shape == (2, 1, 24, 32)
    assert torch.allclose(depth.mean(dim=(-2, -1)), torch.ones(2, 1, dtype=torch.float64))
    assert check.reversed_depth.shape == depth.shape
    assert check.prefers_reversal == (check.reversed < check.own)


@pytest.mark.parametrize(
    ("change", "error", "match"),
    [
        ({"depth": -torch.ones(1, 1, 24, 32)}, ValueError, "depth"),
        ({"steps": 0}, ValueError, "steps"),
        ({"lr": 0.0}, ValueError, "lr"),
        ({"lr": "fast"}, TypeError, "lr"),
    ],
)
def test_bad_input_is_refused_naming_it(change: dict, error: type, match: str) -> None:
    frames = torch.rand(1, 3, 3, 24, 32, generator=torch.Generator().manual_seed(2))
    arguments = {
        "target": frames[:, 1],
        "sources": frames[:, ::2],
        "intrinsics": _K,
        "depth": torch.ones(1, 1, 24, 32),
        "poses": torch.eye(4).expand(1, 2, 4, 4),
        "steps": 1,
        "lr": 2e-3,
    }
    arguments.update(change)
    with pytest.raises(error, match=match):
        check_reversal(**arguments)
