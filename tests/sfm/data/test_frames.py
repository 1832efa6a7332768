"""The frames loader: items against the rendered frames, strides, static frames, layouts, malformed input."""

import itertools
import shutil

import numpy as np
import pytest
import torch
from PIL import Image

from depthnormal.formats import DataFileError
from depthnormal.geometry import scale_intrinsics
from depthnormal.sfm.calibration import parse_intrinsics, read_calibration
from depthnormal.sfm.data._io import read_image, resize
from depthnormal.sfm.data.frames import (
    STATIC_THRESHOLD,
    FrameFolder,
    _small,
    frame_changes,
    keyframes,
    list_sequences,
)
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames
from depthnormal.viz import to_uint8

H, W = 16, 48


@pytest.fixture(scope="module")
def room():
    return render_sequence("room", 0, 7, height=H, width=W)


@pytest.fixture(scope="module")
def video(room, tmp_path_factory):
    """A 7-frame room video written as a frames folder (PNG, calibration.txt)."""
    return write_frames(tmp_path_factory.mktemp("video"), room, depth_png=False)


def _uint8(image):
    return torch.from_numpy(to_uint8(image)).permute(2, 0, 1).float() / 255.0


def test_items_are_the_rendered_frames_in_time_order(room, video):
    data = FrameFolder(video.frames)
    assert len(data) == 5
    assert data.size == (H, W)
    for index, t in enumerate(range(1, 6)):
        item = data[index]
        assert set(item) == {"target", "sources", "intrinsics"}
        assert torch.equal(item["target"], _uint8(room.images[t]))
        assert torch.equal(
            item["sources"], torch.stack([_uint8(room.images[t - 1]), _uint8(room.images[t + 1])])
        )
    assert torch.allclose(data[0]["intrinsics"], room.intrinsics.float(), rtol=1e-6)


def test_resized_items_and_intrinsics_follow_the_library_rule(room, video):
    data = FrameFolder(video.frames, size=(8, 24), sequence_length=5)
    assert len(data) == 3
    frame = read_image(video.frames / "000002.png")
    expected = (resize(frame, (8, 24)) * 255).round() / 255
    assert torch.equal(data[0]["target"], expected)
    assert torch.allclose(data[0]["intrinsics"], scale_intrinsics(room.intrinsics.float(), (2.0, 2.0)))
    assert data[0]["sources"].shape == (4, 3, 8, 24)


def test_strides_give_the_snippets_of_each(room, video):
    data = FrameFolder(video.frames, strides=(1, 3))
    assert data.snippets == [(0, t, 1) for t in range(1, 6)] + [(0, 3, 3)]
    last = data[len(data) - 1]
    assert torch.equal(last["target"], _uint8(room.images[3]))
    assert torch.equal(last["sources"], torch.stack([_uint8(room.images[0]), _uint8(room.images[6])]))
    with pytest.raises(ValueError, match="strides must be distinct"):
        FrameFolder(video.frames, strides=(2, 2))
    with pytest.raises(
        DataFileError, match=r"frames: has 7 frames; a snippet of 3 frames at stride 4 needs 9"
    ):
        FrameFolder(video.frames, strides=(1, 4))


# Per-frame exposure: 1, or drifting by 3-10 % from frame to frame as a phone's automatic exposure.
DRIFTING_EXPOSURE = [1.0, 1.08, 0.99, 1.05, 0.95, 1.04, 0.97, 1.07, 0.98]


@pytest.mark.parametrize("exposure", [[1.0] * 9, DRIFTING_EXPOSURE], ids=["fixed", "drifting exposure"])
def test_static_frame_dropping_drops_exactly_the_inserted_duplicates(tmp_path, exposure):
    street = render_sequence("street", 3, 5, height=64, width=256)
    order = [0, 0, 1, 2, 2, 2, 3, 4, 4]  # a frame at rest repeats, with fresh sensor noise each time
    generator = torch.Generator().manual_seed(0)
    folder = tmp_path / "video"
    folder.mkdir()
    for k, t in enumerate(order):
        exposed = exposure[k] * street.images[t]
        noisy = (exposed + (2 / 255) * torch.randn(exposed.shape, generator=generator)).clamp(0, 1)
        Image.fromarray(to_uint8(noisy)).save(folder / f"{k:03d}.png")
    calibration = tmp_path / "cam.txt"
    K = street.intrinsics
    calibration.write_text(f"{K[0, 0]} {K[1, 1]} {K[0, 2]} {K[1, 2]}\n")
    every = FrameFolder(folder, calibration=calibration)
    changes = frame_changes(every._frames[0])
    repeats = torch.tensor([b == a for a, b in itertools.pairwise(order)])
    assert changes[repeats].max() < STATIC_THRESHOLD < changes[~repeats].min()
    if exposure == DRIFTING_EXPOSURE:  # unmatched, the exposure alone would keep every repeat
        small = _small(every._frames[0])
        raw = (small[1:] - small[:-1]).abs().flatten(1).mean(dim=1)
        assert raw[repeats].min() > STATIC_THRESHOLD
    dropped = FrameFolder(folder, calibration=calibration, static_threshold=STATIC_THRESHOLD)
    assert dropped.kept == [[0, 2, 3, 6, 7]]
    assert [dropped.frame_path(0, k).name for k in range(5)] == [
        "000.png",
        "002.png",
        "003.png",
        "006.png",
        "007.png",
    ]
    assert len(dropped) == 3
    assert torch.equal(dropped[0]["target"], every._frames[0][2].float() / 255)
    with pytest.raises(DataFileError, match=r"has 5 frames \(5 of 9 kept as not static\); .* needs 7"):
        FrameFolder(folder, calibration=calibration, static_threshold=STATIC_THRESHOLD, strides=3)


def test_keyframes_compare_with_the_last_kept_frame():
    # A slow drift: each step is below the threshold, the accumulated change is not. The left
    # half brightens as the right half darkens, so the mean (and the exposure gain, 1) stays.
    steps = torch.arange(6, dtype=torch.uint8).view(6, 1, 1, 1) * 2
    frames = torch.cat([(50 + steps).expand(6, 3, 4, 2), (50 - steps).expand(6, 3, 4, 2)], dim=-1)
    assert keyframes(frames, 3.5 / 255) == [0, 2, 4]
    assert keyframes(frames, 0.0) == list(range(6))
    with pytest.raises(ValueError, match="static_threshold"):
        keyframes(frames, -1.0)


def test_greyscale_frames_are_read_as_rgb(room, video, tmp_path):
    folder = tmp_path / "grey"
    folder.mkdir()
    for path in sorted(video.frames.glob("*.png"))[:3]:
        Image.open(path).convert("L").save(folder / path.name)
    shutil.copy(video.calibration, folder)
    item = FrameFolder(folder)[0]
    grey = np.asarray(Image.open(folder / "000001.png"), dtype=np.float32) / 255
    assert torch.equal(item["target"], torch.from_numpy(grey).expand(3, H, W))


def test_several_sequences_with_their_own_calibration_and_size(room, tmp_path):
    small = write_frames(tmp_path / "a", room, depth=False, depth_png=False)
    other = render_sequence("street", 1, 4, height=24, width=72)
    large = write_frames(tmp_path / "b", other, depth=False, depth_png=False)
    root = tmp_path / "root"
    root.mkdir()
    shutil.move(small.frames, root / "seq2")
    shutil.move(large.frames, root / "seq10")
    assert [s.name for s in list_sequences(root)] == ["seq2", "seq10"]  # natural order
    with pytest.raises(ValueError, match=r"differ in size \(seq2: 16x48, seq10: 24x72\): give a size"):
        FrameFolder(root)
    data = FrameFolder(root, size=(8, 24))
    assert len(data) == 5 + 2
    assert torch.allclose(data[0]["intrinsics"], scale_intrinsics(room.intrinsics.float(), 2.0))
    assert torch.allclose(data[6]["intrinsics"], scale_intrinsics(other.intrinsics.float(), 3.0))
    assert torch.allclose(data[6]["target"], resize(_uint8(other.images[2]), (8, 24)), atol=0.5 / 255 + 1e-6)
    # Given intrinsics apply to every sequence (and are checked against each size).
    with pytest.raises(ValueError, match=r"principal point .* outside the 16x48 frames"):
        FrameFolder(root, "30,30,60,11.5", size=(8, 24))


def test_natural_order_and_ignored_files(tmp_path):
    for name in ("f10.png", "f9.jpg", "f1.JPEG", ".hidden.png", "notes.txt"):
        Image.new("RGB", (8, 4)).save(tmp_path / name, format="PNG" if "png" in name else "JPEG")
    (sequence,) = list_sequences(tmp_path)
    assert [p.name for p in sequence.frames] == ["f1.JPEG", "f9.jpg", "f10.png"]


# Malformed input.


def test_a_frame_of_another_size_is_named_with_both_sizes(video, tmp_path):
    folder = tmp_path / "frames"
    shutil.copytree(video.frames, folder)
    Image.new("RGB", (40, 16)).save(folder / "000003.png")
    with pytest.raises(
        DataFileError, match=r"000003\.png: is 16x40 \(HxW\), but the other frames .* are 16x48"
    ):
        FrameFolder(folder)


def test_intrinsics_with_a_missing_or_bad_value():
    with pytest.raises(ValueError, match=r"cx is missing in '500,500,,8'"):
        parse_intrinsics("500,500,,8")
    with pytest.raises(ValueError, match="got 3 values in '500,500,8'"):
        parse_intrinsics("500,500,8")
    with pytest.raises(ValueError, match="fy is not a number, got 'x'"):
        parse_intrinsics("500,x,8,8")
    with pytest.raises(ValueError, match="focal lengths fx, fy must be positive"):
        parse_intrinsics("500,-1,8,8")
    with pytest.raises(ValueError, match="fx must be finite"):
        parse_intrinsics("inf,1,8,8")


def test_calibration_files_are_checked(tmp_path, video):
    path = tmp_path / "calibration.txt"
    for text, message in (
        ("500 500 8", "got 3 value"),
        ("500, 500, , 8", "a value is missing"),
        ("500 500 8 eight", "got 'eight'"),
        ("1 2 3 4 5 6 7 8 9", "is not a pinhole matrix"),
        ("0 500 8 8", "focal lengths fx, fy must be positive"),
    ):
        path.write_text(text)
        with pytest.raises(DataFileError, match=message) as err:
            read_calibration(path)
        assert str(err.value).startswith(str(path))
    path.write_text("500,0,7.5\n0,500,7.5\n0,0,1\n")
    assert read_calibration(path).tolist() == [[500, 0, 7.5], [0, 500, 7.5], [0, 0, 1]]
    path.write_text("500 500 200 8")
    with pytest.raises(DataFileError, match=r"calibration\.txt: the principal point .* outside the 16x48"):
        FrameFolder(video.frames, calibration=path)


def test_intrinsics_must_be_given_once(video, tmp_path):
    folder = tmp_path / "frames"
    shutil.copytree(video.frames, folder)
    (folder / "calibration.txt").unlink()
    with pytest.raises(ValueError, match=r"frames: no intrinsics: give them"):
        FrameFolder(folder)
    with pytest.raises(ValueError, match="not both"):
        FrameFolder(folder, "20,20,20,8", calibration=video.calibration)
    assert torch.equal(FrameFolder(folder, (20, 20, 20, 8))[0]["intrinsics"], parse_intrinsics("20,20,20,8"))


def test_one_frame_empty_and_mixed_folders(video, tmp_path):
    one = tmp_path / "one"
    one.mkdir()
    shutil.copy(video.frames / "000000.png", one)
    with pytest.raises(DataFileError, match=r"one: has 1 frame; a snippet of 3 frames at stride 1 needs 3"):
        FrameFolder(one, "20,20,20,8")
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "readme.txt").write_text("no frames")
    with pytest.raises(DataFileError, match=r"empty: holds no PNG or JPEG frames"):
        FrameFolder(empty, "20,20,20,8")
    with pytest.raises(FileNotFoundError, match="missing not found"):
        FrameFolder(tmp_path / "missing", "20,20,20,8")
    with pytest.raises(DataFileError, match="is a file, not a folder"):
        FrameFolder(video.calibration, "20,20,20,8")
    mixed = tmp_path / "mixed"
    shutil.copytree(video.frames, mixed)
    shutil.copytree(video.frames, mixed / "inner")
    with pytest.raises(DataFileError, match=r"mixed: holds both frames and folders of frames \(inner/\)"):
        FrameFolder(mixed)


def test_corrupt_and_truncated_frames_are_named(video, tmp_path):
    folder = tmp_path / "frames"
    shutil.copytree(video.frames, folder)
    (folder / "000004.png").write_bytes(b"not an image")
    with pytest.raises(DataFileError, match=r"000004\.png: is not an image file"):
        FrameFolder(folder)
    data = (video.frames / "000004.png").read_bytes()
    (folder / "000004.png").write_bytes(data[: len(data) // 2])  # the header survives, the pixels do not
    with pytest.raises(DataFileError, match=r"000004\.png: is a corrupt or truncated image"):
        FrameFolder(folder)


def test_bad_options(video):
    with pytest.raises(ValueError, match="sequence_length must be odd"):
        FrameFolder(video.frames, sequence_length=4)
    with pytest.raises(ValueError, match="strides must be >= 1"):
        FrameFolder(video.frames, strides=0)
    with pytest.raises(ValueError, match="static_threshold must be a finite number >= 0"):
        FrameFolder(video.frames, static_threshold=float("nan"))
