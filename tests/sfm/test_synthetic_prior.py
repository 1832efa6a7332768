"""``prior_sequences``: synthetic street snippets trained beside a video's own."""

import json

import pytest
import torch

from depthnormal.sfm import TrainConfig, load_config
from depthnormal.sfm.cli import main
from depthnormal.sfm.data import FrameFolder, build_datasets, with_synthetic_prior
from depthnormal.sfm.data.prior import PRIOR_FRAMES
from depthnormal.sfm.step import collate
from depthnormal.synthetic import SyntheticSnippets, render_sequence
from depthnormal.synthetic.export import write_frames

H, W = 24, 72


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    return write_frames(tmp_path_factory.mktemp("video"), render_sequence("room", 2, 6, height=32, width=96))


def test_the_prior_is_the_video_then_street_snippets(video):
    config = TrainConfig(
        data="frames", data_dir=str(video.frames), height=H, width=W, prior_sequences=2, seed=5
    )
    train_set, val_set = build_datasets(config)
    frames = FrameFolder(video.frames, size=(H, W))
    street = SyntheticSnippets(2, PRIOR_FRAMES, 3, H, W, families=("street",), base_seed=5)
    assert val_set is None
    assert len(train_set) == len(frames) + len(street) == len(frames) + 2 * (PRIOR_FRAMES - 2)
    for i in range(len(train_set)):
        item = train_set[i]
        expected = frames[i] if i < len(frames) else street[i - len(frames)]
        assert sorted(item) == ["intrinsics", "sources", "target"]
        for key in item:
            assert torch.equal(item[key], expected[key])
    # A video snippet and a street snippet share a batch whichever comes first.
    for order in ([0, len(frames)], [len(frames), 0]):
        batch = collate([train_set[i] for i in order])
        assert sorted(batch) == ["intrinsics", "sources", "target"]
        assert batch["sources"].shape == (2, 2, 3, H, W)
    # Street intrinsics are the renderer's, video intrinsics the rescaled calibration.
    assert not torch.equal(train_set[0]["intrinsics"], train_set[len(frames)]["intrinsics"])


def test_without_the_prior_the_video_alone(video):
    config = TrainConfig(data="frames", data_dir=str(video.frames), height=H, width=W)
    train_set, _ = build_datasets(config)
    assert isinstance(train_set, FrameFolder)


def test_sequence_length_and_seed_carry_over():
    video = [
        {"target": torch.zeros(3, 8, 16), "sources": torch.zeros(4, 3, 8, 16), "intrinsics": torch.eye(3)}
    ]
    five = with_synthetic_prior(video, 1, (8, 16), sequence_length=5, seed=3)
    assert len(five) == 1 + PRIOR_FRAMES - 4
    assert five[1]["sources"].shape == (4, 3, 8, 16)
    other_seed = with_synthetic_prior(video, 1, (8, 16), sequence_length=5, seed=4)
    assert not torch.equal(five[1]["target"], other_seed[1]["target"])


def test_train_with_a_prior_from_the_command_line(video, tmp_path):
    argv = [
        "train", "--data", "frames", "--data-dir", str(video.frames), "--height", str(H), "--width", str(W),
        "--net-width", "0.125", "--stage1-steps", "2", "--stage2-steps", "1", "--val-every", "0",
        "--preview-every", "0", "--checkpoint-every", "0", "--no-progress", "--prior-sequences", "2",
        "--out-dir", str(tmp_path / "run"),
    ]  # fmt: skip
    assert main(argv) == 0
    assert load_config(tmp_path / "run" / "config.json").prior_sequences == 2
    assert len((tmp_path / "run" / "train.csv").read_text().splitlines()) == 1 + 3


def test_a_prior_needs_frames_and_a_count(tmp_path, one_line_error):
    assert main(["train", "--prior-sequences", "4", "--out-dir", str(tmp_path / "r")]) == 2
    assert "--prior-sequences applies only to --data frames, not --data synthetic" in one_line_error()
    with pytest.raises(ValueError, match="prior_sequences must be >= 0, got -1"):
        TrainConfig(data="frames", data_dir="v", prior_sequences=-1)
    assert not (tmp_path / "r").exists()


def test_configurations_from_before_the_prior_load_without_it(tmp_path):
    old = TrainConfig(data="frames", data_dir="v", seed=4).to_dict()
    del old["prior_sequences"], old["prior_scenes"]
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"format": 3, "depthnormal_version": "0.1.0", **old}))
    assert load_config(path) == TrainConfig(data="frames", data_dir="v", seed=4)
