"""Fault injection into the data files, part 1: prepared trees, images and file lists.

Each case copies a tiny KITTI raw tree (the ``raw_tree`` session fixture) or a tree prepared
from it into ``tmp_path``, breaks one file, and checks the library's error (its type, the
file and, where it applies, the line it names) and, where a command reads the file, the
command line: exit status 2, one line on stderr, no traceback. Part 2
(``test_faults_raw.py``): calibration, OXTS, scans, ground truth, sizes, and no
half-written output.
"""

import pickle

import pytest
from kitti_faults import (
    DATE,
    EIGEN_LINE,
    IMAGE_FAULTS,
    IMAGE_MESSAGE,
    TEST_DRIVE,
    TRAIN_DRIVES,
    cli_error,
    corrupt_image,
    eigen_argv,
    frame_path,
    listed,
    nothing_left,
    prepare_argv,
    scan_path,
    train_argv,
    val_argv,
)
from torch.utils.data import DataLoader

from depthnormal.formats import DataFileError
from depthnormal.sfm.data import (
    KittiEigenTest,
    KittiPrepared,
    KittiPreparedEvaluation,
    build_datasets,
    prepare_kitti,
)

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
