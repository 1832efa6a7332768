"""Fault injection into the data files: every malformed input names its file, no traceback.

Each case copies a tiny KITTI raw tree (the ``raw_tree`` session fixture) or a tree prepared
from it into ``tmp_path``, breaks one file, and checks the library's error (its type, the
file and, where it applies, the line it names) and, where a command reads the file, the
command line: exit status 2, one line on stderr, no traceback. A preparation that fails
half-way leaves nothing a later run would trust.
"""

import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from depthnormal.formats import DataFileError
from depthnormal.formats.kitti import (
    format_calib_value,
    read_calib_file,
    read_kitti_calibration,
    read_oxts,
    read_velodyne,
)
from depthnormal.sfm.cli import main
from depthnormal.sfm.data import (
    KittiEigenTest,
    KittiPrepared,
    KittiPreparedEvaluation,
    build_datasets,
    prepare_kitti,
    projection_for_size,
    size_batches,
)

DATE = "2011_09_26"
TRAIN_DRIVES = ("2011_09_26_drive_0001_sync", "2011_09_26_drive_0003_sync")
TEST_DRIVE = "2011_09_26_drive_0002_sync"  # an Eigen test scene
EIGEN_LINE = f"{DATE}/{TEST_DRIVE}/image_02/data/0000000001.png"


# ---------------------------------------------------------------- helpers and fixtures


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


@pytest.fixture
def raw(raw_tree, tmp_path) -> Path:
    """A private copy of the KITTI raw tree (3 drives of 7 frames at 32 x 104, camera 2)."""
    return Path(shutil.copytree(raw_tree[0], tmp_path / "raw"))


@pytest.fixture(scope="module")
def prepared_tree(raw_tree, kitti_size, tmp_path_factory) -> Path:
    """The raw tree prepared once (PNG strips, half the snippets in val with ground truth)."""
    out = tmp_path_factory.mktemp("faults") / "prepared"
    prepare_kitti(
        raw_tree[0], out, height=kitti_size[0], width=kitti_size[1], val_fraction=0.5, image_format="png"
    )
    return out


@pytest.fixture
def prepared(prepared_tree, tmp_path) -> Path:
    """A private copy of the prepared tree."""
    return Path(shutil.copytree(prepared_tree, tmp_path / "prepared"))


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


@pytest.fixture(scope="module")
def checkpoint(stage1_run) -> Path:
    return Path(stage1_run.checkpoint)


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


# ---------------------------------------------------------------- the error type


def test_data_file_error_is_one_line_naming_the_file_and_survives_pickling_and_workers(prepared):
    err = DataFileError("a/cam.txt", "must hold 9 numbers", line=2)
    assert isinstance(err, ValueError)
    assert (str(err), err.path, err.line) == ("a/cam.txt, line 2: must hold 9 numbers", "a/cam.txt", 2)
    again = pickle.loads(pickle.dumps(err))
    assert (str(again), again.path, again.line, again.problem) == (str(err), "a/cam.txt", 2, err.problem)
    # A DataLoader worker re-raises with torch's traceback text as the message: one line stays.
    folder, frame = listed(prepared, "train")[0]
    strip = prepared / folder / f"{frame}.png"
    corrupt_image(strip, "truncated")
    data = KittiPrepared(prepared, "train")
    loader = DataLoader(
        data, batch_size=1, num_workers=1, sampler=[listed(prepared, "train").index((folder, frame))]
    )
    with pytest.raises(DataFileError) as caught:
        next(iter(loader))
    message = str(caught.value)
    assert message.startswith(f"{strip}: is a corrupt or truncated image (")
    assert "\n" not in message
    assert "Traceback" not in message


# ---------------------------------------------------------------- corrupt or truncated PNGs


@pytest.mark.parametrize("how", IMAGE_FAULTS)
def test_prepare_kitti_names_a_corrupt_raw_frame_and_leaves_nothing(raw, tmp_path, capsys, how):
    bad = frame_path(raw, TRAIN_DRIVES[1], 3)  # the second drive: the first is written by then
    corrupt_image(bad, how)
    out = tmp_path / "prepared"
    with pytest.raises(DataFileError, match=IMAGE_MESSAGE) as caught:
        prepare_kitti(raw, out, height=32, width=104)
    assert caught.value.path == str(bad)
    nothing_left(out)
    line = cli_error(capsys, prepare_argv(raw, out))
    assert line.startswith(f"depthnormal prepare-kitti: error: {bad}: ")
    nothing_left(out)


@pytest.mark.parametrize("how", IMAGE_FAULTS)
def test_training_names_a_corrupt_strip(prepared, tmp_path, capsys, how):
    for folder, frame in listed(prepared, "train"):
        corrupt_image(prepared / folder / f"{frame}.png", how)
    data = KittiPrepared(prepared, "train")
    with pytest.raises(DataFileError, match=IMAGE_MESSAGE) as caught:
        data[0]
    assert caught.value.path == str(data.strip_path(0))
    line = cli_error(capsys, train_argv(prepared, tmp_path / "run"))
    assert f"{prepared}/" in line
    assert ".png: " in line


def test_training_with_workers_names_a_corrupt_strip_in_one_line(prepared, tmp_path, capsys):
    for folder, frame in listed(prepared, "train"):
        corrupt_image(prepared / folder / f"{frame}.png", "garbage")
    line = cli_error(capsys, train_argv(prepared, tmp_path / "run", "--num-workers", "1"))
    assert line.endswith(".png: is not an image file (Pillow cannot identify it)")


@pytest.mark.parametrize("how", IMAGE_FAULTS)
def test_eigen_evaluation_names_a_corrupt_image(raw, checkpoint, tmp_path, capsys, how):
    bad = frame_path(raw, TEST_DRIVE, 1)
    corrupt_image(bad, how)
    test_set = KittiEigenTest(raw, [EIGEN_LINE])
    with pytest.raises(DataFileError, match=IMAGE_MESSAGE) as caught:
        test_set[0]
    assert caught.value.path == str(bad)
    file_list = tmp_path / "eigen.txt"
    file_list.write_text(EIGEN_LINE + "\n")
    line = cli_error(capsys, eigen_argv(checkpoint, raw, file_list, tmp_path / "eval"))
    assert f"error: {bad}: " in line


@pytest.mark.parametrize("how", ["truncated", "garbage"])
def test_validation_evaluation_names_a_corrupt_strip(prepared, checkpoint, tmp_path, capsys, how):
    for folder, frame in listed(prepared, "val"):
        corrupt_image(prepared / folder / f"{frame}.png", how)
    with pytest.raises(DataFileError, match=IMAGE_MESSAGE):
        KittiPreparedEvaluation(prepared, "val")[0]
    line = cli_error(capsys, val_argv(checkpoint, prepared, tmp_path / "eval"))
    assert f"{prepared}/" in line
    assert ".png: " in line


# ---------------------------------------------------------------- cam.txt


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("fx,0,cx,0,fy,cy,0,0,1", r"must hold 9 comma-separated numbers \(the intrinsics\), got 'fx,0,cx"),
        ("60,0,50,0,60,14,0,0", "must hold 9 comma-separated intrinsics, got 8 values"),
        ("0,0,0,0,0,0,0,0,0", r"the intrinsics is singular or mis-oriented: .* got fx=0, fy=0"),
        ("60,0,50,0,-60,14,0,0,1", "singular or mis-oriented"),
        ("60,0,50,0,60,14,0,0,0", "not a pinhole matrix"),
        ("60,0,50,0,60,nan,0,0,1", "NaN or inf"),
        ("", "got 0 values"),
    ],
)
def test_a_malformed_cam_txt_is_named_before_training(prepared, tmp_path, capsys, text, message):
    folder, frame = listed(prepared, "train")[-1]
    cam = prepared / folder / f"{frame}_cam.txt"
    cam.write_text(text)
    with pytest.raises(DataFileError, match=message) as caught:
        KittiPrepared(prepared, "train")
    assert caught.value.path == str(cam)
    line = cli_error(capsys, train_argv(prepared, tmp_path / "run"))
    assert f"error: {cam}: " in line
    assert not (tmp_path / "run" / "checkpoint.pt").exists()


def test_a_binary_cam_txt_is_not_text(prepared):
    folder, frame = listed(prepared, "train")[0]
    cam = prepared / folder / f"{frame}_cam.txt"
    cam.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(DataFileError, match=r"_cam\.txt: is not a text file"):
        KittiPrepared(prepared, "train")


def test_a_missing_cam_txt_names_the_list_line(prepared):
    folder, frame = listed(prepared, "train")[1]
    (prepared / folder / f"{frame}_cam.txt").unlink()
    with pytest.raises(FileNotFoundError, match=rf"train\.txt, line 2: .*{frame}_cam\.txt not found"):
        KittiPrepared(prepared, "train")


# ---------------------------------------------------------------- train.txt / val.txt lines


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("2011_09_26_drive_0001_sync_02", r"a line must be 'folder frame' \(2 fields\)"),
        ("2011_09_26_drive_0001_sync_02 0000000002 extra", r"a line must be 'folder frame' \(2 fields\)"),
        ("../elsewhere 0000000002", "must be names, not paths"),
        ("a/b 0000000002", "must be names, not paths"),
    ],
)
def test_a_malformed_split_line_is_named_with_its_line(prepared, tmp_path, capsys, line, message):
    listing = prepared / "train.txt"
    lines = listing.read_text().splitlines()
    lines.insert(2, line)
    listing.write_text("\n\n".join(lines[:2]) + "\n" + "\n".join(lines[2:]) + "\n")  # a blank line counts
    with pytest.raises(DataFileError, match=message) as caught:
        KittiPrepared(prepared, "train")
    assert (caught.value.path, caught.value.line) == (str(listing), 4)
    err = cli_error(capsys, train_argv(prepared, tmp_path / "run"))
    assert f"error: {listing}, line 4: " in err


def test_a_listed_snippet_without_a_strip_is_named_before_training(prepared, tmp_path, capsys):
    listing = prepared / "train.txt"
    listing.write_text(listing.read_text() + "2011_09_26_drive_0001_sync_02 0000000099\n")
    count = len(listing.read_text().splitlines())
    with pytest.raises(
        FileNotFoundError, match=rf"train\.txt, line {count}: no strip .*0000000099\.jpg or \.png"
    ):
        KittiPrepared(prepared, "train")
    assert f"line {count}: no strip" in cli_error(capsys, train_argv(prepared, tmp_path / "run"))


def test_a_malformed_val_list_is_an_error_not_a_run_without_validation(prepared, tmp_path):
    import dataclasses

    from depthnormal.sfm import QUICK

    config = dataclasses.replace(QUICK, data="kitti", data_dir=str(prepared), height=32, width=104)
    assert build_datasets(config)[1] is not None
    (prepared / "val.txt").write_text("one two three\n")
    with pytest.raises(DataFileError, match=r"val\.txt, line 1: a line must be 'folder frame'"):
        build_datasets(config)
    (prepared / "val.txt").write_text("")  # nothing to validate on: no validation set
    assert build_datasets(config)[1] is None


# ---------------------------------------------------------------- Eigen file list lines


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("garbage", "a line must be '<date>/<drive>/image_0N/data/<frame>.png' or '<date>/<drive> <frame> "),
        (f"{DATE}/{TEST_DRIVE}/image_02/0000000001.png", "a line must be"),
        (f"{DATE}/{TEST_DRIVE} first", "a line must be"),
        (f"{DATE}/{TEST_DRIVE} 1 x", "a line must be"),
        (f"{DATE} 0000000001", "a line must be"),
        (
            f"{DATE}/{TEST_DRIVE}/image_03/data/0000000001.png",
            r"names camera 3 \(image_03\), the set reads camera 2",
        ),
        (f"{DATE}/{TEST_DRIVE} 1 r", r"names side 'r' \(camera 3\), the set reads camera 2"),
    ],
)
def test_a_malformed_eigen_line_is_named_with_its_line(raw, checkpoint, tmp_path, capsys, line, message):
    file_list = tmp_path / "eigen.txt"
    file_list.write_text(f"{EIGEN_LINE}\n\n{line}\n")
    with pytest.raises(DataFileError, match=message) as caught:
        KittiEigenTest(raw, file_list)
    assert (caught.value.path, caught.value.line) == (str(file_list), 3)
    with pytest.raises(DataFileError, match=r"^the Eigen file list, line 1: "):
        KittiEigenTest(raw, [line])
    err = cli_error(capsys, eigen_argv(checkpoint, raw, file_list, tmp_path / "eval"))
    assert f"error: {file_list}, line 3: " in err


def test_eigen_lines_of_monodepth2_and_missing_files(raw, tmp_path):
    # monodepth2's list: frame numbers without the zeros, and the side.
    assert KittiEigenTest(raw, [f"{DATE}/{TEST_DRIVE} 1 l"]).entries == [(DATE, TEST_DRIVE, "0000000001")]
    with pytest.raises(FileNotFoundError, match=r"the Eigen file list, line 1: .*0000000042\.png not found"):
        KittiEigenTest(raw, [f"{DATE}/{TEST_DRIVE} 42"])
    scan_path(raw, TEST_DRIVE, 1).unlink()
    with pytest.raises(FileNotFoundError, match=r"line 1: .*velodyne_points/data/0000000001\.bin not found"):
        KittiEigenTest(raw, [EIGEN_LINE])


# ---------------------------------------------------------------- calibration files


CAM = "calib_cam_to_cam.txt"
VELO = "calib_velo_to_cam.txt"


@pytest.mark.parametrize(
    ("file", "key", "new", "message"),
    [
        (CAM, "P_rect_02", "P_rect_02: " + " ".join(["1.0"] * 11), "P_rect_02 must hold 12 numbers, got 11"),
        (
            CAM,
            "P_rect_02",
            "P_rect_02: 60 0 50 3 0 60 14 0 0 0 1 zero",
            "P_rect_02 must hold 12 numbers, got '60",
        ),
        (CAM, "P_rect_02", "P_rect_02: " + " ".join(["0"] * 12), "the intrinsics of P_rect_02 is singular"),
        (CAM, "P_rect_02", None, "has no P_rect_02 entry"),
        (CAM, "R_rect_00", None, "has no R_rect_00 entry"),
        (CAM, "S_rect_02", None, "has no S_rect_02 entry"),
        (
            CAM,
            "S_rect_02",
            "S_rect_02: 104 0",
            "S_rect_02 must be a positive whole width and height, got 104 0",
        ),
        (CAM, "R_rect_00", "R_rect_00: 1 0 0 0 1 0 0 0 inf", "R_rect_00 holds NaN or inf"),
        (VELO, "T", None, "has no T entry"),
        (VELO, "R", "R: 1 0 0 0 1 0", "R must hold 9 numbers, got 6"),
    ],
)
def test_a_malformed_calibration_is_named_with_its_line(
    raw, checkpoint, tmp_path, capsys, file, key, new, message
):
    path = raw / DATE / file
    number = edit_line(path, key, new)
    with pytest.raises(DataFileError, match=message) as caught:
        read_kitti_calibration(raw / DATE)
    assert caught.value.path == str(path)
    assert caught.value.line == (None if new is None else number)
    where = str(path) if new is None else f"{path}, line {number}"
    out = tmp_path / "prepared"
    assert f"error: {where}: " in cli_error(capsys, prepare_argv(raw, out))
    nothing_left(out)
    file_list = tmp_path / "eigen.txt"
    file_list.write_text(EIGEN_LINE + "\n")
    assert f"error: {where}: " in cli_error(capsys, eigen_argv(checkpoint, raw, file_list, tmp_path / "eval"))


def test_a_binary_or_missing_calibration_file(raw, capsys, tmp_path):
    (raw / DATE / VELO).write_bytes(b"\x89PNG\r\n\x1a\n\xff\xff")
    with pytest.raises(DataFileError, match=r"calib_velo_to_cam\.txt: is not a text file"):
        read_kitti_calibration(raw / DATE)
    with pytest.raises(DataFileError, match="is not a text file"):
        read_calib_file(raw / DATE / VELO)
    (raw / DATE / VELO).unlink()
    with pytest.raises(FileNotFoundError, match=r"calib_velo_to_cam\.txt"):
        read_kitti_calibration(raw / DATE)
    assert VELO in cli_error(capsys, prepare_argv(raw, tmp_path / "prepared"))


# ---------------------------------------------------------------- OXTS records


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("49.0 8.4 112.8 0 0 1.5 8.7 0.02\n", "an OXTS record holds 30 numbers, got 8"),
        ("49.0 8.4 112.8 " + "x " * 27 + "\n", "an OXTS record holds 30 numbers, got '49.0"),
        ("", "is empty"),
        (" ".join(["0"] * 8 + ["nan", "1"] + ["0"] * 20) + "\n", "the velocities vf, vl must be finite"),
    ],
)
def test_prepare_kitti_names_a_corrupt_oxts_record(raw, tmp_path, capsys, text, message):
    bad = oxts_path(raw, TRAIN_DRIVES[0], 4)
    bad.write_text(text)
    out = tmp_path / "prepared"
    with pytest.raises(DataFileError, match=message) as caught:
        prepare_kitti(raw, out, height=32, width=104)
    assert caught.value.path == str(bad)
    nothing_left(out)
    assert f"error: {bad}" in cli_error(capsys, prepare_argv(raw, out))
    nothing_left(out)


def test_prepare_kitti_names_a_missing_oxts_record(raw, tmp_path, capsys):
    missing = oxts_path(raw, TRAIN_DRIVES[0], 5)
    missing.unlink()
    out = tmp_path / "prepared"
    assert f"error: {missing} not found" in cli_error(capsys, prepare_argv(raw, out))
    nothing_left(out)
    # A drive without oxts records at all keeps every frame (no speed to judge by).
    for drive in TRAIN_DRIVES:
        shutil.rmtree(raw / DATE / drive / "oxts")
    assert prepare_kitti(raw, out, height=32, width=104).skipped_static == 0


def test_read_oxts_reads_the_30_values(raw):
    values = read_oxts(oxts_path(raw, TRAIN_DRIVES[0], 0))
    assert values.shape == (30,)
    assert np.isfinite(values).all()


# ---------------------------------------------------------------- Velodyne scans


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        ("truncated", r"is not a Velodyne scan: \d+ bytes is not a whole number of points"),
        ("nan", r"is not a Velodyne scan: 1 of \d+ points hold NaN or inf"),
    ],
)
def test_a_bad_velodyne_scan_is_named(raw, checkpoint, tmp_path, capsys, fault, message):
    scans = [scan_path(raw, d, f) for d in (*TRAIN_DRIVES, TEST_DRIVE) for f in range(7)]
    for path in scans:
        if fault == "truncated":
            path.write_bytes(path.read_bytes()[:-6])
        else:
            points = read_velodyne(path).copy()
            points[3, 1] = np.nan
            points.tofile(path)
    with pytest.raises(DataFileError, match=message) as caught:
        read_velodyne(scans[0])
    assert caught.value.path == str(scans[0])
    # prepare-kitti reads the scans of the validation snippets.
    out = tmp_path / "prepared"
    line = cli_error(capsys, prepare_argv(raw, out, "--val-fraction", "0.5"))
    assert ".bin: is not a Velodyne scan" in line
    nothing_left(out)
    file_list = tmp_path / "eigen.txt"
    file_list.write_text(EIGEN_LINE + "\n")
    line = cli_error(capsys, eigen_argv(checkpoint, raw, file_list, tmp_path / "eval"))
    assert f"error: {scan_path(raw, TEST_DRIVE, 1)}: is not a Velodyne scan" in line


def test_a_scan_with_no_point_in_view_is_named(raw, checkpoint, tmp_path, capsys):
    path = scan_path(raw, TEST_DRIVE, 1)
    behind = np.array([[-5.0, 0.0, 0.0, 0.5], [-8.0, 1.0, 0.0, 0.5]], dtype=np.float32)  # behind the car
    behind.tofile(path)
    with pytest.raises(DataFileError, match=r"no point of the scan \(2 points\) lands in the image"):
        KittiEigenTest(raw, [EIGEN_LINE])[0]
    file_list = tmp_path / "eigen.txt"
    file_list.write_text(EIGEN_LINE + "\n")
    assert f"error: {path}: no point" in cli_error(
        capsys, eigen_argv(checkpoint, raw, file_list, tmp_path / "e")
    )


# ---------------------------------------------------------------- ground-truth .npy


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (
            np.ones((16, 52), np.float32),
            r"ground-truth depth must have the image's shape \(32, 104\), got \(16, 52\)",
        ),
        (np.ones((1, 32, 104), np.float32), r"must have the image's shape \(32, 104\), got \(1, 32, 104\)"),
        (np.full((32, 104), np.nan, np.float32), "holds NaN or inf"),
        (np.full((32, 104), -1.0, np.float32), "holds negative values"),
        (np.zeros((32, 104), np.float32), "is 0 everywhere"),
        (np.full((32, 104), "a"), "must be real numbers, got dtype <U1"),
        (b"not numpy", "is not a NumPy .npy array"),
        (np.array([{"pickled": 1}], dtype=object), r"is not a NumPy \.npy array \(ValueError: .*pickle"),
    ],
)
def test_a_bad_ground_truth_npy_is_named(prepared, checkpoint, tmp_path, capsys, content, message):
    folder, frame = val_with_truth(prepared)
    path = prepared / folder / f"{frame}_depth.npy"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        np.save(path, content, allow_pickle=True)
    evaluation = KittiPreparedEvaluation(prepared, "val")
    index = [evaluation.snippets.items[i] for i in evaluation.indices].index((folder, frame))
    with pytest.raises(DataFileError, match=message) as caught:
        evaluation[index]
    assert caught.value.path == str(path)
    assert f"error: {path}: " in cli_error(capsys, val_argv(checkpoint, prepared, tmp_path / "eval"))


# ---------------------------------------------------------------- image sizes


def test_prepare_kitti_refuses_a_frame_of_another_size(raw, tmp_path, capsys):
    from PIL import Image

    # Frame 0, a source of the first snippet, at half size: today it gave every cam.txt of
    # the drive fx = 30.2 instead of 60.4.
    bad = frame_path(raw, TRAIN_DRIVES[0], 0)
    with Image.open(bad) as im:
        im.resize((52, 16)).save(bad)
    out = tmp_path / "prepared"
    message = rf"is 16x52 pixels \(HxW\), but S_rect_02 of .*{CAM} is 32x104"
    with pytest.raises(DataFileError, match=message) as caught:
        prepare_kitti(raw, out, height=32, width=104)
    assert caught.value.path == str(bad)
    nothing_left(out)
    assert f"error: {bad}: is 16x52 pixels" in cli_error(capsys, prepare_argv(raw, out))
    nothing_left(out)


def test_prepare_kitti_intrinsics_come_from_the_calibration_size(raw_tree, tmp_path):
    root, sequences, _ = raw_tree
    out = tmp_path / "prepared"
    prepare_kitti(root, out, height=16, width=52, image_format="png")
    fx = float(sequences[0].intrinsics[0, 0])
    for cam in out.glob("*/*_cam.txt"):
        values = [float(v) for v in cam.read_text().split(",")]
        assert values[0] == pytest.approx(fx / 2, rel=1e-5)


def test_eigen_evaluation_refuses_an_image_the_calibration_does_not_describe(
    raw, checkpoint, tmp_path, capsys
):
    from PIL import Image

    bad = frame_path(raw, TEST_DRIVE, 3)
    with Image.open(bad) as im:
        im.resize((52, 16)).save(bad)
    lines = [EIGEN_LINE, f"{DATE}/{TEST_DRIVE}/image_02/data/0000000003.png"]
    test_set = KittiEigenTest(raw, lines)
    with pytest.raises(DataFileError, match=r"is 16x52 pixels \(HxW\), but S_rect_02 .* is 32x104") as caught:
        test_set[1]
    assert caught.value.path == str(bad)
    with pytest.raises(DataFileError, match="is 16x52 pixels"):
        size_batches(test_set, 4)  # the header is enough
    file_list = tmp_path / "eigen.txt"
    file_list.write_text("\n".join(lines) + "\n")
    assert f"error: {bad}: is 16x52" in cli_error(
        capsys, eigen_argv(checkpoint, raw, file_list, tmp_path / "e")
    )


def test_an_evaluation_of_mixed_image_sizes_batches_each_size_apart(raw):
    from PIL import Image

    # A second date at half the size, as the Eigen split's five dates have five sizes.
    other = Path(shutil.copytree(raw / DATE, raw / "2011_09_28"))
    for image in (other / TEST_DRIVE / "image_02" / "data").glob("*.png"):
        with Image.open(image) as im:
            im.resize((52, 16)).save(image)
    P = read_calib_file(other / CAM)["P_rect_02"].reshape(3, 4)
    edit_line(other / CAM, "S_rect_02", "S_rect_02: 52 16")
    edit_line(
        other / CAM,
        "P_rect_02",
        "P_rect_02: " + format_calib_value(projection_for_size(P, (32, 104), (16, 52))),
    )
    lines = [
        EIGEN_LINE,
        f"2011_09_28/{TEST_DRIVE} 0000000001",
        f"{DATE}/{TEST_DRIVE} 0000000003",
        f"2011_09_28/{TEST_DRIVE} 0000000002",
        f"{DATE}/{TEST_DRIVE} 0000000004",
    ]
    test_set = KittiEigenTest(raw, lines)
    batches = size_batches(test_set, 2)
    assert batches == [[0, 2], [4], [1, 3]]
    loader = DataLoader(test_set, batch_sampler=batches)
    shapes = [tuple(batch["image"].shape) for batch in loader]
    assert shapes == [(2, 3, 32, 104), (1, 3, 32, 104), (2, 3, 16, 52)]
    with pytest.raises(RuntimeError, match="stack expects each tensor to be equal size"):
        list(DataLoader(test_set, batch_size=2))  # what plain batches of mixed sizes do
    # The evaluation batches by size: a predictor of constant depth scores every image.
    from depthnormal.sfm.evaluate import evaluate_predictor

    metrics = evaluate_predictor(lambda images, batch: torch.ones_like(images[:, :1]), test_set, batch_size=2)
    assert metrics["images"] == 5


def test_a_strip_that_is_not_whole_frames_is_named(prepared, checkpoint, tmp_path, capsys):
    from PIL import Image

    folder, frame = val_with_truth(prepared)
    strip = prepared / folder / f"{frame}.png"
    with Image.open(strip) as im:
        im.crop((0, 0, 311, 32)).save(strip)
    evaluation = KittiPreparedEvaluation(prepared, "val")
    with pytest.raises(DataFileError, match="strip width 311 is not a multiple of sequence_length 3"):
        size_batches(evaluation, 4)
    assert f"error: {strip}: strip width 311" in cli_error(
        capsys, val_argv(checkpoint, prepared, tmp_path / "e")
    )


# ---------------------------------------------------------------- no half-written output


def test_a_failed_preparation_leaves_an_existing_output_as_it_was(raw, tmp_path):
    out = tmp_path / "prepared"
    prepare_kitti(raw, out, height=32, width=104)
    before = {p.relative_to(out): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    corrupt_image(frame_path(raw, TRAIN_DRIVES[1], 4), "truncated")
    with pytest.raises(DataFileError):
        prepare_kitti(raw, out, height=16, width=52, overwrite=True)
    after = {p.relative_to(out): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    assert after == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_an_interrupted_preparation_leaves_nothing(raw, tmp_path, monkeypatch):
    import depthnormal.sfm.data.prepare as prepare_module

    calls = []
    real = prepare_module.save_image

    def save_then_interrupt(path, image):
        calls.append(path)
        if len(calls) == 3:
            raise KeyboardInterrupt
        real(path, image)

    monkeypatch.setattr(prepare_module, "save_image", save_then_interrupt)
    out = tmp_path / "prepared"
    with pytest.raises(KeyboardInterrupt):
        prepare_kitti(raw, out, height=32, width=104)
    nothing_left(out)


def test_a_folder_left_by_a_killed_preparation_is_removed_and_never_read(raw, tmp_path):
    out = tmp_path / "prepared"
    stale = tmp_path / ".prepared.partial-123-abcd"
    (stale / "x").mkdir(parents=True)
    (stale / "train.txt").write_text("x 0\n")
    prepare_kitti(raw, out, height=32, width=104)
    assert not stale.exists()
    assert (out / "train.txt").is_file()


def test_prepare_kitti_refuses_to_clobber(raw, tmp_path, capsys):
    out = tmp_path / "prepared"
    prepare_kitti(raw, out, height=32, width=104)
    first = (out / "train.txt").read_text()
    with pytest.raises(ValueError, match="exists and is not empty"):
        prepare_kitti(raw, out, height=16, width=52)
    assert "exists and is not empty" in cli_error(capsys, prepare_argv(raw, out))
    assert (out / "train.txt").read_text() == first
    summary = prepare_kitti(raw, out, height=16, width=52, overwrite=True)  # replaced whole
    assert summary.train + summary.val == len(listed(out, "train")) + len(listed(out, "val"))
    assert next(out.glob("*/*.jpg")).stat().st_size > 0
    (tmp_path / "empty").mkdir()
    prepare_kitti(raw, tmp_path / "empty", height=16, width=52)  # an empty folder is fine
    with pytest.raises(ValueError, match="holds the raw data"):
        prepare_kitti(raw, raw, height=16, width=52, overwrite=True)
    with pytest.raises(ValueError, match="holds the raw data"):
        prepare_kitti(raw, raw.parent, height=16, width=52, overwrite=True)
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert "is a file" in cli_error(capsys, prepare_argv(raw, a_file))
    assert "cannot write the output folder" in cli_error(capsys, prepare_argv(raw, a_file / "out"))
    assert a_file.read_text() == "x"
    assert frame_path(raw, TRAIN_DRIVES[0], 0).is_file()
