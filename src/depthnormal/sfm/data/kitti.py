"""KITTI: raw drives to SfMLearner's prepared format, its loaders, and the Eigen test split.

**Prepared format** (SfMLearner, Zhou et al. 2017), written by
:func:`prepare_kitti` and read by :class:`KittiPrepared`: one folder per drive and
camera (``2011_09_26_drive_0001_sync_02``), in it one horizontal strip per snippet
(``0000000042.jpg``: the ``L`` frames side by side in time order, the target in
the middle) and its intrinsics (``0000000042_cam.txt``: the 9 entries of K,
row-major, comma-separated, at the strip's frame size), plus ``train.txt`` and
``val.txt`` at the root listing ``folder frame`` lines. For validation snippets the
preparer also writes the Velodyne ground truth at the output size
(``0000000042_depth.npy``), so the validation set has metrics.

**Which frames.** Drives of the 28 Eigen test scenes are left out, as in
SfMLearner. A target frame whose vehicle speed (from ``oxts``: forward and lateral
velocity) is below ``min_speed`` counts as static and is left out too (the paper
follows Zhou et al. in excluding static frames; they used optical flow, we use the
recorded speed, which needs no extra model). Both color cameras are used,
independently, as in the paper.

**Resizing.** Frames are resized with bilinear anti-aliased interpolation with
``align_corners=False`` and the intrinsics with the library's one rule,
:func:`~depthnormal.geometry.scale_intrinsics`.

**Eigen test split** (:class:`KittiEigenTest`): the 697 images of Eigen et al.
(2014), given as a file list (SfMLearner's ``test_files_eigen.txt`` format, one
``<date>/<drive>/image_02/data/<frame>.png`` per line, or ``<date>/<drive> <frame>``).
Ground-truth depth is the Velodyne scan projected into the image
(:func:`~depthnormal.formats.kitti.project_velodyne`), ground-truth normals
come from the depth-to-normal layer on the inpainted ground truth, as the paper
does (our inpainting is :func:`~depthnormal.inpaint.inpaint_depth`, an
image-guided smooth fill of inverse depth in the spirit of the NYUv2 toolbox's
colorization fill that the paper used), and
both are evaluated only where a laser point landed.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor
from torch.utils.data import Dataset

from depthnormal.formats.kitti import (
    project_velodyne,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
)
from depthnormal.geometry.camera import scale_intrinsics
from depthnormal.geometry.depth_to_normal import depth_to_normal
from depthnormal.inpaint import inpaint_depth

__all__ = [
    "EIGEN_TEST_SCENES",
    "KittiEigenTest",
    "KittiPrepared",
    "KittiPreparedEvaluation",
    "PrepareSummary",
    "prepare_kitti",
    "projection_for_size",
]

#: The 28 drives of the Eigen et al. (2014) test split, excluded from training.
EIGEN_TEST_SCENES: frozenset[str] = frozenset(
    [
        f"2011_09_26_drive_{n:04d}"
        for n in (2, 9, 13, 20, 23, 27, 29, 36, 46, 48, 52, 56, 59, 64, 84, 86, 93, 96, 101, 106, 117)
    ]
    + [
        "2011_09_28_drive_0002",
        "2011_09_29_drive_0071",
        "2011_09_30_drive_0016",
        "2011_09_30_drive_0018",
        "2011_09_30_drive_0027",
        "2011_10_03_drive_0027",
        "2011_10_03_drive_0047",
    ]
)


def _pil():
    try:
        from PIL import Image
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError("the KITTI tools need Pillow: pip install depthnormal[sfm]") from err
    return Image


def _read_image(path: Path) -> Tensor:
    """``(3, H, W)`` float32 in [0, 1]."""
    with _pil().open(path) as im:
        array = np.asarray(im.convert("RGB"), dtype=np.float32) / 255.0
    return torch.from_numpy(array).permute(2, 0, 1).contiguous()


def _resize(image: Tensor, size: tuple[int, int]) -> Tensor:
    if tuple(image.shape[-2:]) == size:
        return image
    return F.interpolate(image[None], size=size, mode="bilinear", align_corners=False, antialias=True)[0]


def _save_image(path: Path, image: Tensor, quality: int = 95) -> None:
    array = (image.clamp(0, 1).permute(1, 2, 0).numpy() * 255.0 + 0.5).astype(np.uint8)
    options = {"quality": quality} if path.suffix == ".jpg" else {}
    _pil().fromarray(array).save(path, **options)


def _read_cam(path: Path) -> Tensor:
    values = [float(v) for v in path.read_text().replace("\n", ",").split(",") if v.strip()]
    if len(values) != 9:
        raise ValueError(f"{path} must hold 9 comma-separated intrinsics, got {len(values)} values")
    return torch.tensor(values, dtype=torch.float32).view(3, 3)


def _drive_name(drive_dir: Path) -> str:
    """``2011_09_26_drive_0001`` from ``.../2011_09_26_drive_0001_sync``."""
    return drive_dir.name.removesuffix("_sync")


def _speeds(drive_dir: Path, count: int) -> np.ndarray | None:
    """Planar vehicle speed (m/s) per frame from oxts (fields vf, vl at 8, 9), or None."""
    files = sorted((drive_dir / "oxts" / "data").glob("*.txt"))
    if len(files) < count:
        return None
    speeds = []
    for f in files[:count]:
        fields = f.read_text().split()
        speeds.append(float(np.hypot(float(fields[8]), float(fields[9]))))
    return np.asarray(speeds)


def _in_val(folder: str, frame: str, val_fraction: float, seed: int) -> bool:
    digest = hashlib.sha256(f"{seed}/{folder}/{frame}".encode()).digest()
    return int.from_bytes(digest[:8], "little") / 2**64 < val_fraction


def projection_for_size(
    projection: np.ndarray, from_size: tuple[int, int], to_size: tuple[int, int]
) -> np.ndarray:
    """A ``(3, 4)`` projection to pixels re-expressed for an image resized to ``to_size``.

    The resize (``align_corners=False``) maps pixel ``u`` to ``(u + 0.5) s - 0.5`` with
    ``s = W' / W``; on homogeneous pixels that is a scale and a shift of the rows, so the
    third row -- the depth -- is unchanged. It is :func:`~depthnormal.geometry.scale_intrinsics`
    for a full projection matrix.

    Example:
        >>> P = np.array([[100.0, 0, 50, 0], [0, 100, 20, 0], [0, 0, 1, 0]])
        >>> projection_for_size(P, (40, 100), (20, 50))[:2, :3]
        array([[50.  ,  0.  , 24.75],
               [ 0.  , 50.  ,  9.75]])
    """
    s_y, s_x = to_size[0] / from_size[0], to_size[1] / from_size[1]
    to_output = np.array([[s_x, 0, 0.5 * s_x - 0.5], [0, s_y, 0.5 * s_y - 0.5], [0, 0, 1]])
    return to_output @ np.asarray(projection, dtype=np.float64)


@dataclass
class PrepareSummary:
    """What :func:`prepare_kitti` wrote.

    Attributes:
        train: number of training snippets.
        val: number of validation snippets.
        skipped_test_drives: drives left out as Eigen test scenes.
        skipped_static: target frames left out as static.
        folders: snippet folders written.
    """

    train: int
    val: int
    skipped_test_drives: list[str]
    skipped_static: int
    folders: list[str]


def prepare_kitti(
    raw_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    height: int = 128,
    width: int = 416,
    sequence_length: int = 3,
    cameras: Sequence[int] = (2, 3),
    min_speed: float = 1.0,
    val_fraction: float = 0.1,
    seed: int = 0,
    image_format: str = "jpg",
) -> PrepareSummary:
    """Convert KITTI raw drives into SfMLearner's prepared format (see the module notes).

    Args:
        raw_dir: root of the raw data (``<date>/<date>_drive_<NNNN>_sync/...`` and
            ``<date>/calib_*.txt``).
        out_dir: where to write.
        height: output frame height.
        width: output frame width.
        sequence_length: frames per snippet (odd).
        cameras: color cameras to use (2 left, 3 right).
        min_speed: target frames slower than this (m/s) are static and left out.
        val_fraction: share of snippets (by a hash of drive and frame) for ``val.txt``.
        seed: seed of that split.
        image_format: ``"jpg"`` (SfMLearner's) or ``"png"``.

    Returns:
        A :class:`PrepareSummary`.

    Raises:
        FileNotFoundError: if ``raw_dir`` holds no drive.
        ValueError: on bad options.
    """
    raw, out = Path(raw_dir), Path(out_dir)
    if sequence_length < 3 or sequence_length % 2 == 0:
        raise ValueError(f"sequence_length must be odd and >= 3, got {sequence_length}")
    if image_format not in ("jpg", "png"):
        raise ValueError(f"image_format must be 'jpg' or 'png', got {image_format!r}")
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must lie in [0, 1), got {val_fraction}")
    drives = sorted(p for p in raw.glob("*/*_sync") if p.is_dir())
    if not drives:
        raise FileNotFoundError(f"no KITTI drives (<date>/<date>_drive_NNNN_sync) under {raw}")
    out.mkdir(parents=True, exist_ok=True)
    half = sequence_length // 2
    train_lines: list[str] = []
    val_lines: list[str] = []
    skipped_test: list[str] = []
    skipped_static = 0
    folders: list[str] = []
    for drive in drives:
        if _drive_name(drive) in EIGEN_TEST_SCENES:
            skipped_test.append(_drive_name(drive))
            continue
        for camera in cameras:
            frames = sorted((drive / f"image_{camera:02d}" / "data").glob("*.png"))
            if len(frames) < sequence_length:
                continue
            calib = read_kitti_calibration(drive.parent, camera=camera)
            full_h, full_w = _read_image(frames[0]).shape[-2:]
            K = scale_intrinsics(
                torch.from_numpy(calib.intrinsics).float(), (full_h / height, full_w / width)
            )
            speeds = _speeds(drive, len(frames))
            folder = f"{drive.name}_{camera:02d}"
            target_dir = out / folder
            target_dir.mkdir(exist_ok=True)
            folders.append(folder)
            cache: dict[int, Tensor] = {}
            for t in range(half, len(frames) - half):
                if speeds is not None and speeds[t] < min_speed:
                    skipped_static += 1
                    continue
                for i in range(t - half, t + half + 1):
                    if i not in cache:
                        cache[i] = _resize(_read_image(frames[i]), (height, width))
                for i in list(cache):
                    if i < t - half:
                        del cache[i]
                strip = torch.cat([cache[i] for i in range(t - half, t + half + 1)], dim=2)
                name = frames[t].stem
                _save_image(target_dir / f"{name}.{image_format}", strip)
                (target_dir / f"{name}_cam.txt").write_text(
                    ",".join(f"{v:.9g}" for v in K.flatten().tolist())
                )
                if _in_val(folder, name, val_fraction, seed):
                    val_lines.append(f"{folder} {name}")
                    scan = drive / "velodyne_points" / "data" / f"{name}.bin"
                    if scan.is_file():
                        P_out = projection_for_size(
                            velodyne_to_image(calib), (full_h, full_w), (height, width)
                        )
                        depth = project_velodyne(read_velodyne(scan), P_out, height, width)
                        np.save(target_dir / f"{name}_depth.npy", depth.astype(np.float32))
                else:
                    train_lines.append(f"{folder} {name}")
    (out / "train.txt").write_text("".join(f"{line}\n" for line in train_lines))
    (out / "val.txt").write_text("".join(f"{line}\n" for line in val_lines))
    return PrepareSummary(len(train_lines), len(val_lines), skipped_test, skipped_static, folders)


class KittiPrepared(Dataset):
    """Training snippets in SfMLearner's prepared format.

    Args:
        root: the prepared root (holds ``train.txt`` / ``val.txt``).
        split: ``"train"`` or ``"val"``.
        sequence_length: frames per strip.
        size: ``(H, W)`` to return; strips of another frame size are resized and
            their intrinsics rescaled.

    Item (a dict): ``target`` ``(3, H, W)``, ``sources`` ``(S, 3, H, W)`` (frames in
    time order without the target), ``intrinsics`` ``(3, 3)``.

    Raises:
        FileNotFoundError: if the split list is missing.
        ValueError: if the split is empty or a strip has the wrong width.
    """

    def __init__(
        self,
        root: str | os.PathLike[str],
        split: str = "train",
        sequence_length: int = 3,
        size: tuple[int, int] | None = None,
    ) -> None:
        self.root = Path(root)
        if split not in ("train", "val"):
            raise ValueError(f"split must be 'train' or 'val', got {split!r}")
        listing = self.root / f"{split}.txt"
        if not listing.is_file():
            raise FileNotFoundError(f"{listing} not found: run depthnormal prepare-kitti first")
        self.items = [line.split() for line in listing.read_text().splitlines() if line.strip()]
        if not self.items:
            raise ValueError(f"{listing} lists no snippets")
        self.sequence_length = sequence_length
        self.size = size

    def __len__(self) -> int:
        return len(self.items)

    def _strip(self, folder: str, frame: str) -> Path:
        for ext in ("jpg", "png"):
            path = self.root / folder / f"{frame}.{ext}"
            if path.is_file():
                return path
        raise FileNotFoundError(f"no strip {folder}/{frame}.jpg or .png under {self.root}")

    def frames(self, index: int) -> tuple[Tensor, Tensor]:
        """All frames ``(L, 3, h, w)`` of snippet ``index`` at the stored size, and its K."""
        folder, frame = self.items[index]
        strip = _read_image(self._strip(folder, frame))
        h, total_w = strip.shape[-2:]
        if total_w % self.sequence_length:
            raise ValueError(
                f"{folder}/{frame}: strip width {total_w} is not a multiple of "
                f"sequence_length {self.sequence_length}"
            )
        w = total_w // self.sequence_length
        frames = strip.view(3, h, self.sequence_length, w).permute(2, 0, 1, 3).contiguous()
        return frames, _read_cam(self.root / folder / f"{frame}_cam.txt")

    def __getitem__(self, index: int) -> dict[str, Any]:
        frames, K = self.frames(index)
        h, w = frames.shape[-2:]
        if self.size is not None and (h, w) != tuple(self.size):
            frames = F.interpolate(
                frames, size=self.size, mode="bilinear", align_corners=False, antialias=True
            )
            K = scale_intrinsics(K, (h / self.size[0], w / self.size[1]))
        half = self.sequence_length // 2
        order = [i for i in range(self.sequence_length) if i != half]
        return {"target": frames[half], "sources": frames[order], "intrinsics": K}


def _normals_from_sparse(depth: Tensor, intrinsics: Tensor, image: Tensor) -> Tensor:
    """Normals of inpainted sparse depth (the paper's normal ground truth), ``(3, H, W)``."""
    known = depth > 0
    if not bool(known.any()):
        return torch.zeros(3, *depth.shape[-2:])
    filled = inpaint_depth(depth[None], known[None], image[None])
    return depth_to_normal(filled, intrinsics, image[None])[0]


class KittiPreparedEvaluation(Dataset):
    """Validation snippets of a prepared root that have Velodyne ground truth.

    Item: ``image`` (the target) ``(3, H, W)``, ``depth`` ``(1, H, W)`` (0 without a
    laser point), ``valid`` ``(1, H, W)``, ``normals`` ``(3, H, W)``, ``intrinsics``.
    """

    def __init__(self, root: str | os.PathLike[str], split: str = "val", sequence_length: int = 3) -> None:
        self.snippets = KittiPrepared(root, split, sequence_length)
        self.indices = [
            i
            for i, (folder, frame) in enumerate(self.snippets.items)
            if (self.snippets.root / folder / f"{frame}_depth.npy").is_file()
        ]
        if not self.indices:
            raise ValueError(f"no {split} snippet under {root} has ground-truth depth (*_depth.npy)")

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, index: int) -> dict[str, Any]:
        i = self.indices[index]
        frames, K = self.snippets.frames(i)
        folder, frame = self.snippets.items[i]
        depth = torch.from_numpy(np.load(self.snippets.root / folder / f"{frame}_depth.npy")).float()[None]
        image = frames[self.snippets.sequence_length // 2]
        return {
            "image": image,
            "depth": depth,
            "valid": depth > 0,
            "normals": _normals_from_sparse(depth, K, image),
            "intrinsics": K,
        }


def _parse_eigen_line(line: str) -> tuple[str, str, str]:
    """``(date, drive_sync, frame)`` from either file-list format."""
    parts = line.split()
    if len(parts) >= 2 and "/" in parts[0] and not parts[0].endswith(".png"):
        date, drive = parts[0].split("/")[:2]
        return date, drive, parts[1]
    path = Path(parts[0])
    # <date>/<drive>/image_02/data/<frame>.png
    return path.parts[0], path.parts[1], path.stem


class KittiEigenTest(Dataset):
    """The Eigen test split with Velodyne ground-truth depth and normals.

    Args:
        raw_dir: root of the KITTI raw data.
        file_list: path of the list of test images (see the module notes), or the
            lines themselves.
        camera: color camera of the images (2).

    Item: ``image`` ``(3, H, W)`` at the original resolution, ``depth`` ``(1, H, W)``
    (0 where no laser point landed), ``valid`` ``(1, H, W)``, ``normals``
    ``(3, H, W)``, ``intrinsics`` ``(3, 3)`` of that resolution. Evaluate with
    ``crop="eigen"``, ``max_depth=80`` and the network's input size.
    """

    def __init__(
        self,
        raw_dir: str | os.PathLike[str],
        file_list: str | os.PathLike[str] | Sequence[str],
        camera: int = 2,
    ) -> None:
        self.raw = Path(raw_dir)
        if isinstance(file_list, (str, os.PathLike)) and Path(file_list).is_file():
            lines = Path(file_list).read_text().splitlines()
        elif isinstance(file_list, (str, os.PathLike)):
            raise FileNotFoundError(f"file list not found: {file_list}")
        else:
            lines = list(file_list)
        self.entries = [_parse_eigen_line(line) for line in lines if line.strip()]
        if not self.entries:
            raise ValueError("the Eigen file list is empty")
        self.camera = camera

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, index: int) -> dict[str, Any]:
        date, drive, frame = self.entries[index]
        drive_dir = self.raw / date / drive
        image = _read_image(drive_dir / f"image_{self.camera:02d}" / "data" / f"{frame}.png")
        h, w = image.shape[-2:]
        calib = read_kitti_calibration(self.raw / date, camera=self.camera)
        scan = read_velodyne(drive_dir / "velodyne_points" / "data" / f"{frame}.bin")
        depth = torch.from_numpy(project_velodyne(scan, velodyne_to_image(calib), h, w)).float()[None]
        K = torch.from_numpy(calib.intrinsics).float()
        return {
            "image": image,
            "depth": depth,
            "valid": depth > 0,
            "normals": _normals_from_sparse(depth, K, image),
            "intrinsics": K,
        }
