"""A video file as a frames folder: ``depthnormal extract-frames``."""

import sys

import numpy as np
import pytest
import torch

from depthnormal.sfm.cli import main
from depthnormal.sfm.data import frames as frames_module
from depthnormal.sfm.data._io import read_image
from depthnormal.sfm.data.frames import FrameFolder
from depthnormal.sfm.preflight import MissingDependencyError
from depthnormal.sfm.video import extract_frames
from depthnormal.synthetic import render_sequence

av = pytest.importorskip("av")


def write_video(path, images: torch.Tensor) -> None:
    """``(T, 3, H, W)`` images in [0, 1] as an MPEG-4 file at a high bit rate."""
    with av.open(str(path), "w") as container:
        stream = container.add_stream("mpeg4", rate=10)
        stream.height, stream.width = images.shape[-2:]
        stream.pix_fmt, stream.bit_rate = "yuv420p", 8_000_000
        for image in images:
            pixels = (image.permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
            container.mux(stream.encode(av.VideoFrame.from_ndarray(pixels, format="rgb24")))
        container.mux(stream.encode())


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    sequence = render_sequence("room", 0, 8, height=48, width=64)
    path = tmp_path_factory.mktemp("video") / "clip.mp4"
    write_video(path, sequence.images)
    return path, sequence


def test_every_frame_comes_back_in_order_at_the_video_resolution(clip, tmp_path):
    path, sequence = clip
    written = extract_frames(path, tmp_path / "frames")
    assert [p.name for p in written] == [f"frame_{k:06d}.png" for k in range(8)]
    decoded = torch.stack([read_image(p) for p in written])
    assert decoded.shape == sequence.images.shape
    # Lossy video: each frame is close to its own rendering, and closer to it than to its neighbours.
    errors = (decoded[:, None] - sequence.images[None]).abs().mean(dim=(2, 3, 4))
    assert float(errors.diagonal().max()) < 0.03
    assert torch.equal(errors.argmin(dim=1), torch.arange(8))


def test_every_and_max_frames_thin_the_output(clip, tmp_path):
    path, _ = clip
    assert [p.name for p in extract_frames(path, tmp_path / "a", every=3)] == [
        "frame_000000.png",
        "frame_000003.png",
        "frame_000006.png",
    ]
    assert len(extract_frames(path, tmp_path / "b", max_frames=4)) == 4


def test_the_extracted_folder_trains_as_frames(clip, tmp_path):
    path, sequence = clip
    extract_frames(path, tmp_path / "frames")
    K = sequence.intrinsics
    data = FrameFolder(tmp_path / "frames", [float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])])
    assert len(data) == 6
    assert tuple(data[0]["sources"].shape) == (2, 3, 48, 64)
    assert frames_module.list_frames(tmp_path / "frames")[0].name == "frame_000000.png"


def test_the_command_writes_the_frames(clip, tmp_path, capsys):
    path, _ = clip
    assert main(["extract-frames", str(path), "--out", str(tmp_path / "frames"), "--every", "2"]) == 0
    assert "wrote 4 frames" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: d / "missing.mp4", "not found"),
        (
            lambda d: (d / "notes.mp4").write_text("not a video") and d / "notes.mp4",
            "is not a video FFmpeg can read",
        ),
        (lambda d: d, "is a folder"),
    ],
    ids=["missing", "text", "folder"],
)
def test_a_bad_video_is_one_line(make, message, tmp_path, one_line_error):
    video = make(tmp_path)
    assert main(["extract-frames", str(video), "--out", str(tmp_path / "frames")]) == 2
    line = one_line_error()
    assert message in line, line
    assert str(video) in line
    assert not (tmp_path / "frames").exists()


def test_a_two_frame_video_and_a_used_folder_are_refused(clip, tmp_path, one_line_error):
    short = tmp_path / "short.mp4"
    write_video(short, render_sequence("room", 1, 2, height=48, width=64).images)
    assert main(["extract-frames", str(short), "--out", str(tmp_path / "a")]) == 2
    assert "gave 2 frame(s) to write (every 1); a training snippet needs 3" in one_line_error()
    path, _ = clip
    extract_frames(path, tmp_path / "b")
    before = sorted(p.stat().st_mtime_ns for p in (tmp_path / "b").iterdir())
    assert main(["extract-frames", str(path), "--out", str(tmp_path / "b")]) == 2
    assert "already holds frames" in one_line_error()
    assert sorted(p.stat().st_mtime_ns for p in (tmp_path / "b").iterdir()) == before


def test_without_pyav_the_command_says_what_to_install(clip, tmp_path, monkeypatch, one_line_error):
    monkeypatch.setitem(sys.modules, "av", None)
    path, _ = clip
    with pytest.raises(MissingDependencyError, match=r"pip install 'depthnormal\[video\]'"):
        extract_frames(path, tmp_path / "frames")
    assert main(["extract-frames", str(path), "--out", str(tmp_path / "frames")]) == 2
    assert "needs PyAV" in one_line_error()
    assert not (tmp_path / "frames").exists()
