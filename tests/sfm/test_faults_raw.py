"""Fault injection into the data files, part 2: the raw recordings and half-written output.

As in part 1 (``test_faults_data.py``): one broken file of a tiny KITTI tree per case,
named by the library's error and, through the command line, in one line with exit status 2.
A preparation that fails half-way leaves nothing a later run would trust.
"""

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from kitti_faults import (
    DATE,
    EIGEN_LINE,
    TEST_DRIVE,
    TRAIN_DRIVES,
    cli_error,
    corrupt_image,
    edit_line,
    eigen_argv,
    frame_path,
    listed,
    nothing_left,
    oxts_path,
    prepare_argv,
    scan_path,
    val_argv,
    val_with_truth,
)
from torch.utils.data import DataLoader

from depthnormal.formats import DataFileError
from depthnormal.formats.kitti import (
    format_calib_value,
    read_calib_file,
    read_kitti_calibration,
    read_oxts,
    read_velodyne,
)
from depthnormal.sfm.data import (
    KittiEigenTest,
    KittiPreparedEvaluation,
    prepare_kitti,
    projection_for_size,
    size_batches,
)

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
