"""A video file as a frames folder: ``depthnormal extract-frames VIDEO --out DIR``.

Training, evaluation and prediction read folders of frames
(:mod:`~depthnormal.sfm.data.frames`); a video becomes one by decoding every frame
(or every ``every``-th) to a PNG, ``frame_000000.png``, ``frame_000001.png``, ...,
at the video's own resolution -- so the intrinsics of the camera that shot it apply
unchanged -- with lossless PNG so that no second compression is added to the
video's. Decoding uses PyAV (``pip install depthnormal[video]``), whose wheels carry
FFmpeg's libraries: nothing is downloaded when it runs.

The frame rate stays the video's: a phone's 30 frames a second move the camera a
fraction of a pixel between frames, which is what ``--frame-stride``/``--frame-strides``
and ``--static-threshold`` of ``depthnormal train --data frames`` are for; ``every``
only thins what is written.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from depthnormal._checks import check_positive_int
from depthnormal.formats import DataFileError
from depthnormal.sfm.argtypes import positive_int
from depthnormal.sfm.data.frames import list_frames
from depthnormal.sfm.preflight import MissingDependencyError
from depthnormal.viz import save_png

__all__ = ["add_extract_frames", "extract_frames"]


def _av():  # type: ignore[no-untyped-def]
    try:
        import av
    except ImportError:
        raise MissingDependencyError(
            "reading a video file needs PyAV: pip install 'depthnormal[video]' (or pip install av)"
        ) from None
    return av


def extract_frames(
    video: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    every: int = 1,
    max_frames: int | None = None,
) -> list[Path]:
    """Write the frames of a video file as PNGs into ``out`` (see the module notes).

    Args:
        video: a video file FFmpeg can decode (MP4, MOV, AVI, MKV, ...).
        out: the frames folder to write (created); it must not hold frames already.
        every: keep every this-many-th frame (1: all).
        max_frames: stop after writing this many (None: the whole video).

    Returns:
        The written files, in time order.

    Raises:
        FileNotFoundError: if ``video`` does not exist.
        ~depthnormal.formats.DataFileError: if it is not a video FFmpeg can decode, has no
            video stream, or holds fewer than 3 frames to write (a snippet needs 3).
        ValueError: if ``out`` already holds frames, or on bad options.
        ~depthnormal.sfm.preflight.MissingDependencyError: without PyAV.

    Example:
        >>> import tempfile, pathlib
        >>> import av, numpy as np
        >>> with tempfile.TemporaryDirectory() as d:
        ...     video = pathlib.Path(d) / "clip.mp4"
        ...     with av.open(str(video), "w") as container:
        ...         stream = container.add_stream("mpeg4", rate=10)
        ...         stream.width, stream.height, stream.pix_fmt = 32, 16, "yuv420p"
        ...         for k in range(6):
        ...             pixels = np.full((16, 32, 3), 40 * k, np.uint8)
        ...             container.mux(stream.encode(av.VideoFrame.from_ndarray(pixels, format="rgb24")))
        ...         container.mux(stream.encode())
        ...     written = extract_frames(video, pathlib.Path(d) / "frames", every=2)
        ...     [p.name for p in written]
        ['frame_000000.png', 'frame_000002.png', 'frame_000004.png']
    """
    av = _av()
    video, out = Path(video), Path(out)
    every = check_positive_int(every, "every")
    if max_frames is not None and max_frames < 3:
        raise ValueError(f"max_frames must be at least 3 (a snippet's frames) or None, got {max_frames}")
    if not video.exists():
        raise FileNotFoundError(f"{video} not found (a video file)")
    if video.is_dir():
        raise DataFileError(video, "is a folder: give a video file (a frames folder needs no extraction)")
    if out.is_dir() and list_frames(out):
        raise ValueError(f"{out} already holds frames: give an empty or new --out folder")
    try:
        container = av.open(str(video))
    except (av.error.FFmpegError, UnicodeDecodeError) as err:
        raise DataFileError(video, f"is not a video FFmpeg can read ({_reason(err)})") from None
    written: list[Path] = []
    with container:
        if not container.streams.video:
            raise DataFileError(video, "has no video stream")
        out.mkdir(parents=True, exist_ok=True)
        try:
            for index, frame in enumerate(container.decode(video=0)):
                if index % every:
                    continue
                path = out / f"frame_{index:06d}.png"
                save_png(path, np.ascontiguousarray(frame.to_ndarray(format="rgb24")))
                written.append(path)
                if max_frames is not None and len(written) == max_frames:
                    break
        except av.error.FFmpegError as err:
            if not written:
                raise DataFileError(video, f"cannot be decoded ({_reason(err)})") from None
            # A truncated file: the frames before the damage are kept, as players do.
    if len(written) < 3:
        raise DataFileError(
            video, f"gave {len(written)} frame(s) to write (every {every}); a training snippet needs 3"
        )
    return written


def _reason(err: BaseException) -> str:
    return str(err).splitlines()[0][:120] if str(err) else type(err).__name__


def add_extract_frames(subparsers: argparse._SubParsersAction) -> None:
    """Register ``extract-frames`` with the subparsers of ``depthnormal``."""
    p = subparsers.add_parser(
        "extract-frames",
        allow_abbrev=False,
        help="a video file as a frames folder (PNG frames, for --data frames)",
        description=(
            "Decode a video file into a folder of PNG frames at the video's resolution, the input of "
            "depthnormal train/evaluate/predict --data frames. Needs PyAV (pip install 'depthnormal[video]')."
        ),
    )
    p.add_argument("video", type=Path, metavar="VIDEO", help="the video file (MP4, MOV, AVI, MKV, ...)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="the frames folder (created)")
    p.add_argument(
        "--every", type=positive_int, default=1, metavar="N", help="keep every N-th frame (default: 1)"
    )
    p.add_argument("--max-frames", type=positive_int, metavar="N", help="stop after N frames (default: all)")
    p.set_defaults(run=_run_extract_frames)


def _run_extract_frames(args: argparse.Namespace) -> int:
    from depthnormal.sfm.rundir import check_writable_folder

    _av()  # the missing package is named before any work
    check_writable_folder(args.out, "--out")
    written = extract_frames(args.video, args.out, every=args.every, max_frames=args.max_frames)
    print(f"wrote {len(written)} frames to {args.out} ({written[0].name} ... {written[-1].name})")
    return 0
