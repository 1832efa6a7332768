"""``prior_scenes``: synthetic rooms walked through, beside or instead of the street prior."""

import pytest
import torch

from depthnormal.sfm import TrainConfig, load_config
from depthnormal.sfm.cli import main
from depthnormal.sfm.data import FrameFolder, build_datasets, walked_rooms, with_synthetic_prior
from depthnormal.sfm.data.prior import (
    _ROOM_SEED_STRIDE,
    PRIOR_FRAMES,
    PRIOR_ROOM_SEEDS,
    WALK_STEP,
    _walked_room,
)
from depthnormal.synthetic import make_scene, render_frame, render_sequence
from depthnormal.synthetic.export import write_frames

H, W = 24, 32
K = torch.tensor([[20.0, 0.0, 15.5], [0.0, 20.0, 11.5], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    return write_frames(tmp_path_factory.mktemp("video"), render_sequence("room", 2, 6, height=32, width=96))


def test_the_camera_walks_forward_on_its_hand_held_path():
    seed = PRIOR_ROOM_SEEDS + 3
    standing, standing_angles = make_scene("room", seed).trajectory.centers_and_angles(PRIOR_FRAMES)
    centers, angles = _walked_room(seed).trajectory.centers_and_angles(PRIOR_FRAMES)
    forward = WALK_STEP * torch.arange(PRIOR_FRAMES, dtype=torch.float64)
    torch.testing.assert_close(centers - standing, torch.stack([0 * forward, 0 * forward, forward], 1))
    torch.testing.assert_close(angles, standing_angles)


def test_the_walk_stays_in_free_space():
    # Every frame of the first rooms of several seeds sees nothing nearer than 30 cm.
    for seed in (0, 1, 7):
        for i in range(12):
            scene = _walked_room(PRIOR_ROOM_SEEDS + seed + _ROOM_SEED_STRIDE * i)
            poses = scene.trajectory.world_to_camera(PRIOR_FRAMES)
            for k in (0, PRIOR_FRAMES - 1):
                assert render_frame(scene, poses[k], K.double(), H, W).depth.min() > 0.3


def test_snippets_are_consecutive_frames_of_each_room():
    rooms = walked_rooms(2, (H, W), K)
    per_room = PRIOR_FRAMES - 2
    assert len(rooms) == 2 * per_room
    scene = _walked_room(PRIOR_ROOM_SEEDS).to(torch.float32)
    poses = scene.trajectory.world_to_camera(PRIOR_FRAMES).to(torch.float32)
    frames = [render_frame(scene, poses[k], K, H, W).image for k in range(PRIOR_FRAMES)]
    for t in range(1, PRIOR_FRAMES - 1):
        item = rooms[t - 1]
        assert sorted(item) == ["intrinsics", "sources", "target"]
        assert torch.equal(item["target"], frames[t])
        assert torch.equal(item["sources"], torch.stack([frames[t - 1], frames[t + 1]]))
        assert torch.equal(item["intrinsics"], K)
    # The second room is another room, not the first one again.
    assert not torch.equal(rooms[per_room]["target"], rooms[0]["target"])
    # Five-frame snippets: two frames before the target, then two after, the farthest first.
    five = walked_rooms(1, (H, W), K, sequence_length=5)
    assert len(five) == PRIOR_FRAMES - 4
    assert torch.equal(five[0]["target"], frames[2])
    assert torch.equal(five[0]["sources"], torch.stack([frames[0], frames[1], frames[3], frames[4]]))


def test_neighbouring_seeds_draw_other_rooms():
    first = [item["target"] for item in walked_rooms(3, (H, W), K, seed=0)[:: PRIOR_FRAMES - 2]]
    second = [item["target"] for item in walked_rooms(3, (H, W), K, seed=1)[:: PRIOR_FRAMES - 2]]
    assert not any(torch.equal(a, b) for a in first for b in second)


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="count"):
        walked_rooms(0, (H, W), K)
    with pytest.raises(ValueError, match=r"intrinsics must have shape \(3, 3\)"):
        walked_rooms(1, (H, W), torch.eye(4))
    with pytest.raises(ValueError, match="sequence_length must be <= 10"):
        walked_rooms(1, (H, W), K, sequence_length=11)
    with pytest.raises(ValueError, match="seed must be >= 0"):
        walked_rooms(1, (H, W), K, seed=-1)
    with pytest.raises(ValueError, match="scenes must be one of"):
        with_synthetic_prior([], 1, (H, W), scenes="forest")  # type: ignore[arg-type]


@pytest.mark.parametrize("scenes", ["rooms", "street+rooms"])
def test_the_prior_scenes_of_a_run(video, scenes):
    config = TrainConfig(
        data="frames", data_dir=str(video.frames), height=H, width=W, prior_sequences=2, seed=5,
        prior_scenes=scenes,
    )  # fmt: skip
    train_set, _ = build_datasets(config)
    frames = FrameFolder(video.frames, size=(H, W))
    camera = frames[0]["intrinsics"]
    rooms = walked_rooms(2, (H, W), camera, seed=5)
    street = len(with_synthetic_prior(frames, 2, (H, W), seed=5)) - len(frames)
    assert len(train_set) == len(frames) + (street if scenes == "street+rooms" else 0) + len(rooms)
    first_room = len(train_set) - len(rooms)
    for j, room in enumerate(rooms):
        for key in room:
            assert torch.equal(train_set[first_room + j][key], room[key])
    # The rooms are seen through the video's camera at the training size.
    assert torch.equal(train_set[first_room]["intrinsics"], camera)
    if scenes == "street+rooms":  # the street sequences sit between the video and the rooms
        assert not torch.equal(train_set[len(frames)]["intrinsics"], camera)


def test_prior_scenes_from_the_command_line(video, tmp_path, one_line_error):
    argv = [
        "train", "--data", "frames", "--data-dir", str(video.frames), "--height", str(H), "--width", str(W),
        "--net-width", "0.125", "--stage1-steps", "1", "--stage2-steps", "1", "--val-every", "0",
        "--preview-every", "0", "--checkpoint-every", "0", "--no-progress", "--prior-sequences", "1",
        "--prior-scenes", "street+rooms", "--out-dir", str(tmp_path / "run"),
    ]  # fmt: skip
    assert main(argv) == 0
    config = load_config(tmp_path / "run" / "config.json")
    assert (config.prior_scenes, config.prior_sequences) == ("street+rooms", 1)
    # Rooms without a count, or for data that is not a video, are refused before any work.
    at = argv.index("--prior-sequences")
    no_count = argv[:at] + argv[at + 2 : -1] + [str(tmp_path / "refused")]
    assert main(no_count) == 2
    assert "prior_scenes='street+rooms' needs prior_sequences" in one_line_error()
    assert main(["train", "--prior-scenes", "rooms", "--out-dir", str(tmp_path / "refused")]) == 2
    assert "--prior-scenes applies only to --data frames, not --data synthetic" in one_line_error()
    assert not (tmp_path / "refused").exists()
