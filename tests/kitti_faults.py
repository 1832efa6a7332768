"""Helpers of the data fault-injection tests: paths in a KITTI raw tree, broken files, argv.

The fixtures they go with (``raw``, ``prepared``, ``checkpoint``) are in tests/sfm/conftest.py.
"""

from pathlib import Path

from depthnormal.sfm.cli import main

DATE = "2011_09_26"
TRAIN_DRIVES = ("2011_09_26_drive_0001_sync", "2011_09_26_drive_0003_sync")
TEST_DRIVE = "2011_09_26_drive_0002_sync"  # an Eigen test scene
EIGEN_LINE = f"{DATE}/{TEST_DRIVE}/image_02/data/0000000001.png"


def cli_error(capsys, argv: list[str]) -> str:
    """Run the command line; assert exit status 2, one line on stderr, no traceback; the line."""
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def frame_path(root: Path, drive: str, frame: int, camera: int = 2) -> Path:
    return root / DATE / drive / f"image_{camera:02d}" / "data" / f"{frame:010d}.png"


def scan_path(root: Path, drive: str, frame: int) -> Path:
    return root / DATE / drive / "velodyne_points" / "data" / f"{frame:010d}.bin"


def oxts_path(root: Path, drive: str, frame: int) -> Path:
    return root / DATE / drive / "oxts" / "data" / f"{frame:010d}.txt"


def corrupt_image(path: Path, how: str) -> None:
    data = bytearray(path.read_bytes())
    if how == "truncated":
        path.write_bytes(bytes(data[: len(data) // 2]))
    elif how == "garbage":
        path.write_bytes(b"this is not an image\n")
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "bitflip":  # a damaged byte inside the compressed pixels
        start = data.index(b"IDAT")
        data[start + 20] ^= 0xFF
        path.write_bytes(bytes(data))
    else:  # pragma: no cover
        raise AssertionError(how)


IMAGE_FAULTS = ["truncated", "garbage", "empty", "bitflip"]
IMAGE_MESSAGE = r"(is a corrupt or truncated image|is not an image file)"


def edit_line(path: Path, key: str, new: str | None) -> int:
    """Replace (or, with None, delete) the line ``key: ...``; its 1-based number."""
    lines = path.read_text().splitlines()
    number = next(i for i, line in enumerate(lines) if line.startswith(f"{key}:"))
    if new is None:
        del lines[number]
    else:
        lines[number] = new
    path.write_text("\n".join(lines) + "\n")
    return number + 1


def listed(root: Path, split: str) -> list[tuple[str, str]]:
    return [tuple(line.split()) for line in (root / f"{split}.txt").read_text().splitlines()]


def val_with_truth(root: Path) -> tuple[str, str]:
    return next((f, n) for f, n in listed(root, "val") if (root / f / f"{n}_depth.npy").is_file())


def prepare_argv(raw: Path, out: Path, *extra: str) -> list[str]:
    return [
        "prepare-kitti",
        str(raw),
        str(out),
        "--height",
        "32",
        "--width",
        "104",
        "--image-format",
        "png",
        *extra,
    ]


def train_argv(prepared: Path, out_dir: Path, *extra: str) -> list[str]:
    return [
        "train",
        "--data",
        "kitti",
        "--data-dir",
        str(prepared),
        "--height",
        "32",
        "--width",
        "104",
        "--net-width",
        "0.125",
        "--stage1-steps",
        "1",
        "--stage2-steps",
        "0",
        "--batch-size",
        "2",
        "--out-dir",
        str(out_dir),
        "--no-progress",
        *extra,
    ]


def eigen_argv(checkpoint: Path, raw: Path, file_list: Path, out: Path) -> list[str]:
    return [
        "evaluate",
        str(checkpoint),
        "--data",
        "kitti-eigen",
        "--data-dir",
        str(raw),
        "--file-list",
        str(file_list),
        "--no-baseline",
        "--out",
        str(out),
    ]


def val_argv(checkpoint: Path, prepared: Path, out: Path) -> list[str]:
    return [
        "evaluate",
        str(checkpoint),
        "--data",
        "kitti-val",
        "--data-dir",
        str(prepared),
        "--no-baseline",
        "--out",
        str(out),
    ]


def nothing_left(out: Path) -> None:
    """No output folder and no hidden partial folder beside it."""
    assert not out.exists()
    assert not [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]
