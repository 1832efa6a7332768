"""Depth and normals for every frame of a folder, from a trained depth network (``depthnormal predict``).

For each frame the network sees the frame resized to its training size (area
averaging, as in evaluation); its depth is resized back to the frame's resolution
(bilinear) and written as:

* ``depth/<frame>.npy`` -- float32 ``(H, W)``, **relative** depth: monocular training
  cannot recover the scale of the scene, so the values are metres only up to an
  unknown factor per video (with the quick recipe's normalized depth, the mean of each
  map is about 1). Multiply by a known distance over the predicted one, or
  median-scale against ground truth as ``depthnormal evaluate`` does;
* ``depth_color/<frame>.png`` -- inverse depth colour-mapped
  (:func:`~depthnormal.viz.depth_to_rgb`, near is bright; 2nd-98th percentiles of
  each frame);
* ``normals/<frame>.png`` -- the normals of the predicted depth
  (:func:`~depthnormal.geometry.depth_to_normal`, which needs the intrinsics) as
  :func:`~depthnormal.viz.normals_to_rgb` colours (blue faces the camera). Normals do
  not depend on the unknown scale.

A folder of sequence folders gives the same three folders under ``<out>/<sequence>/``.

With a lens's ``distortion`` (:mod:`~depthnormal.sfm.lens`), each frame is undistorted
first, as training and evaluation read it, and the maps are those of the undistorted
view, whose intrinsics are written beside them as ``calibration.txt`` (``fx fy cx cy``).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from depthnormal.geometry.depth_to_normal import depth_to_normal
from depthnormal.sfm.calibration import CALIBRATION_FILE, folder_intrinsics
from depthnormal.sfm.data._io import read_image
from depthnormal.sfm.data.frames import list_sequences
from depthnormal.sfm.lens import Undistortion, undistortions
from depthnormal.sfm.models import disparity_to_depth
from depthnormal.sfm.reversal_record import add_orientation_options, oriented_depth_network
from depthnormal.viz import depth_to_rgb, normals_to_rgb, save_png


@dataclass(frozen=True)
class Predictions:
    """What :func:`predict_frames` wrote.

    Attributes:
        frames: frames predicted.
        folders: the output folders holding ``depth/``, ``depth_color/`` and ``normals/``
            (one per sequence).
        normals: whether normals were written.

    Example:
        >>> Predictions(3, (Path("out"),), True).frames
        3
    """

    frames: int
    folders: tuple[Path, ...]
    normals: bool


def predict_depth(disp_net: nn.Module, image: Tensor, input_size: tuple[int, int]) -> Tensor:
    """Relative depth ``(1, H, W)`` of one ``(3, H, W)`` image at its own resolution.

    Args:
        disp_net: the depth network, in eval mode.
        image: RGB in [0, 1].
        input_size: ``(h, w)`` the network was trained at.

    Returns:
        The network's depth, resized bilinearly to the image's size.

    Example:
        >>> from depthnormal.sfm import DispNet
        >>> predict_depth(DispNet(width=0.125).eval(), torch.rand(3, 20, 30), (16, 48)).shape
        torch.Size([1, 20, 30])
    """
    with torch.no_grad():
        x = F.interpolate(image[None], size=input_size, mode="area")
        depth = disparity_to_depth(disp_net(x)[0])
        return F.interpolate(depth, size=image.shape[-2:], mode="bilinear", align_corners=False)[0]


def predict_frames(
    disp_net: nn.Module,
    input_size: tuple[int, int],
    root: str | os.PathLike[str],
    out: str | os.PathLike[str],
    intrinsics: str | Tensor | Sequence[float] | None = None,
    *,
    calibration: str | os.PathLike[str] | None = None,
    distortion: str | Tensor | Sequence[float] | None = None,
    normals: bool = True,
) -> Predictions:
    """Write depth and normals of every frame of a frames folder (see the module notes).

    Args:
        disp_net: the depth network, in eval mode.
        input_size: ``(h, w)`` it was trained at.
        root: a folder of frames, or a folder of sequence folders.
        out: the output folder (created).
        intrinsics: ``"fx,fy,cx,cy"`` at the frames' resolution, for the normals
            (default: ``calibration.txt`` beside the frames).
        calibration: a calibration file instead.
        distortion: the lens's coefficients ``k1,k2,p1,p2[,k3]`` (OpenCV's order): undistort
            each frame first (this needs the intrinsics too). None: pinhole frames.
        normals: write the normals (they need the intrinsics).

    Returns:
        A :class:`Predictions`.

    Raises:
        ~depthnormal.formats.DataFileError: on a frame that is not an image or of another size than its
            sequence, or a bad calibration file (before anything is written), or a frame that cannot
            be decoded (when it is reached).
        ValueError: on missing or malformed intrinsics (when ``normals`` or ``distortion``), or
            malformed ``distortion``.

    Example:
        >>> import tempfile
        >>> from depthnormal.sfm import DispNet
        >>> from depthnormal.synthetic import render_sequence
        >>> from depthnormal.synthetic.export import write_frames
        >>> with tempfile.TemporaryDirectory() as d:
        ...     video = write_frames(f"{d}/video", render_sequence("room", 0, 2, height=16, width=48))
        ...     done = predict_frames(DispNet(width=0.125).eval(), (16, 48), video.frames, f"{d}/out")
        ...     sorted(p.name for p in (done.folders[0] / "depth").iterdir())
        ['000000.npy', '000001.npy']
    """
    root, out = Path(root), Path(out)
    sequences = list_sequences(root)
    sizes = [s.size for s in sequences]
    cameras: list[Tensor | None] = [None] * len(sequences)
    lenses: list[Undistortion | None] = [None] * len(sequences)
    if normals or distortion is not None:
        stored = folder_intrinsics(root, [s.folder for s in sequences], sizes, intrinsics, calibration)
        lenses = undistortions(stored, sizes, distortion)
        cameras = [K if lens is None else lens.intrinsics for K, lens in zip(stored, lenses, strict=True)]
    nested = len(sequences) > 1 or sequences[0].folder != root
    folders = []
    count = 0
    for sequence, K, lens in zip(sequences, cameras, lenses, strict=True):
        folder = out / sequence.name if nested else out
        for name in ("depth", "depth_color") + (("normals",) if normals else ()):
            (folder / name).mkdir(parents=True, exist_ok=True)
        if lens is not None:
            fx, fy, cx, cy = (float(lens.intrinsics[i, j]) for i, j in ((0, 0), (1, 1), (0, 2), (1, 2)))
            (folder / CALIBRATION_FILE).write_text(
                f"# the undistorted view of these maps: fx fy cx cy\n{fx!r} {fy!r} {cx!r} {cy!r}\n"
            )
        for path in sequence.frames:
            image = read_image(path)
            image = image if lens is None else lens.image(image)
            depth = predict_depth(disp_net, image, input_size)
            np.save(folder / "depth" / f"{path.stem}.npy", depth[0].numpy().astype(np.float32))
            save_png(folder / "depth_color" / f"{path.stem}.png", depth_to_rgb(depth))
            if normals and K is not None:
                normal_map = depth_to_normal(depth[None], K, image[None])[0]
                save_png(folder / "normals" / f"{path.stem}.png", normals_to_rgb(normal_map))
            count += 1
        folders.append(folder)
    return Predictions(count, tuple(folders), normals)


def add_predict(subparsers: argparse._SubParsersAction) -> None:
    """Register ``predict`` with the subparsers of ``depthnormal``."""
    p = subparsers.add_parser(
        "predict",
        allow_abbrev=False,
        help="depth and normals for every frame of a folder",
        description=(
            "Predict depth for every frame of a frames folder (or a folder of sequence folders) with a "
            "checkpoint's depth network, and write depth/<frame>.npy (relative depth: monocular training "
            "leaves the scale unknown), depth_color/<frame>.png and normals/<frame>.png."
        ),
    )
    p.add_argument("checkpoint", type=Path, metavar="CHECKPOINT", help="a checkpoint.pt of depthnormal train")
    p.add_argument("--data-dir", type=Path, required=True, metavar="DIR", help="the frames folder")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="the output folder")
    p.add_argument(
        "--intrinsics",
        metavar="INTRINSICS",
        help="the camera as fx,fy,cx,cy at the frames' resolution, for the normals (default: "
        "calibration.txt beside the frames)",
    )
    p.add_argument(
        "--calibration", type=Path, metavar="FILE", help="a calibration file instead: fx fy cx cy, or K's 9"
    )
    p.add_argument(
        "--distortion",
        metavar="COEFFICIENTS",
        help="the lens's distortion (OpenCV's order): undistort each frame first; the maps are of the "
        "undistorted view, whose intrinsics go to calibration.txt beside them",
    )
    p.add_argument(
        "--no-normals",
        action="store_true",
        help="write depth only (no intrinsics needed without --distortion)",
    )
    add_orientation_options(p, "write")
    p.add_argument(
        "--overwrite", action="store_true", help="write into an --out folder that exists and is not empty"
    )
    p.set_defaults(run=_run_predict)


def _run_predict(args: argparse.Namespace) -> int:
    from depthnormal.sfm.lens import parse_distortion
    from depthnormal.sfm.preflight import require_pillow
    from depthnormal.sfm.restore import read_run_checkpoint
    from depthnormal.sfm.rundir import check_writable_folder

    given_camera = args.intrinsics is not None or args.calibration is not None
    if args.no_normals and args.distortion is None and given_camera:
        raise ValueError(
            "--intrinsics and --calibration are for the normals and --distortion: leave them out with "
            "--no-normals alone"
        )
    if args.distortion is not None:
        parse_distortion(args.distortion)
    if args.intrinsics is not None and args.calibration is not None:
        raise ValueError("give --intrinsics or --calibration, not both")
    require_pillow("reading the frames")
    out: Path = args.out
    check_writable_folder(out, "--out")
    if out.is_dir() and any(out.iterdir()) and not args.overwrite:
        raise ValueError(f"--out {out} exists and is not empty: choose another folder, or give --overwrite")
    restored = read_run_checkpoint(args.checkpoint, resume=False)
    config = restored.config
    disp_net, orientation = oriented_depth_network(args, restored)
    done = predict_frames(
        disp_net,
        (config.height, config.width),
        args.data_dir,
        out,
        args.intrinsics,
        calibration=args.calibration,
        distortion=args.distortion,
        normals=not args.no_normals,
    )
    what = "depth/, depth_color/" + (" and normals/" if done.normals else "")
    size = f"{config.height}x{config.width}"
    print(
        f"predicted {done.frames} frames at {size} (checkpoint step {restored.step}); wrote {what} "
        f"under {out}{' (depth reversed)' if orientation.reverse else ''}. Depth is relative: monocular "
        "training leaves its scale unknown"
    )
    if orientation.note:
        print(orientation.note)
    return 0
