"""Fixtures of the pipeline tests: a tiny configuration, runs and a KITTI raw tree, each built once."""

import dataclasses
import shutil
from pathlib import Path

import pytest

from depthnormal.sfm import TrainConfig, train
from depthnormal.sfm.data import prepare_kitti
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_kitti_raw

TINY = TrainConfig(
    height=32,
    width=104,
    train_sequences=2,
    frames_per_sequence=6,
    val_sequences=1,
    net_width=0.125,
    stage1_steps=6,
    stage2_steps=4,
    val_every=0,
    preview_every=0,
    checkpoint_every=5,
)


# The command-line flags of TINY (the quick recipe otherwise, as TINY is TrainConfig's defaults otherwise).
TINY_FLAGS = (
    "--height", "32", "--width", "104", "--train-sequences", "2", "--frames-per-sequence", "6",
    "--val-sequences", "1", "--net-width", "0.125", "--stage1-steps", "6", "--stage2-steps", "4",
    "--val-every", "0", "--preview-every", "0", "--checkpoint-every", "5", "--no-progress",
)  # fmt: skip


@pytest.fixture(scope="session")
def tiny_flags():
    """The command-line flags of TINY, as a fresh list."""
    return list(TINY_FLAGS)


@pytest.fixture(scope="session")
def tiny_train():
    """``tiny_train(out_dir, *more)``: the argv of ``depthnormal train`` with TINY's settings."""

    def argv(out: Path, *more: str) -> list[str]:
        return ["train", *TINY_FLAGS, "--out-dir", str(out), *more]

    return argv


@pytest.fixture
def one_line_error(capsys):
    """``one_line_error()``: the single stderr line of a refused command (no traceback), checked."""

    def read() -> str:
        err = capsys.readouterr().err
        assert "Traceback" not in err, err
        assert len(err.splitlines()) == 1, err
        return err.strip()

    return read


@pytest.fixture(scope="session")
def tiny():
    """``tiny(folder, **changes)``: a configuration that trains in seconds, its run in ``folder/run``."""

    def make(folder: Path, **changes) -> TrainConfig:
        return dataclasses.replace(TINY, out_dir=str(Path(folder) / "run"), **changes)

    return make


@pytest.fixture(scope="session")
def stage1_run(tiny, tmp_path_factory):
    """The tiny configuration trained through stage 1 only (6 steps)."""
    return train(tiny(tmp_path_factory.mktemp("stage1"), stage2_steps=0), progress=False)


@pytest.fixture(scope="session")
def straight_run(tiny, tmp_path_factory):
    """The tiny configuration trained through both stages without interruption (6 + 4 steps)."""
    return train(tiny(tmp_path_factory.mktemp("straight")), progress=False)


@pytest.fixture(scope="session")
def kitti_size():
    """``(H, W)`` of the KITTI trees."""
    return 32, 104


@pytest.fixture(scope="session")
def raw_tree(tmp_path_factory, kitti_size):
    """Three KITTI raw drives: 0001 and 0003 for training, 0002 (an Eigen test scene) held out."""
    root = tmp_path_factory.mktemp("raw")
    sequences = [render_sequence("street", seed, 6, *kitti_size) for seed in (0, 1, 2)]
    drives = write_kitti_raw(root, sequences, first_drive=1, hold_frames=[2])
    return root, sequences, drives


# The data fault tests (test_faults_data.py, test_faults_raw.py).


@pytest.fixture
def raw(raw_tree, tmp_path) -> Path:
    """A private copy of the KITTI raw tree (3 drives of 7 frames at 32 x 104, camera 2)."""
    return Path(shutil.copytree(raw_tree[0], tmp_path / "raw"))


@pytest.fixture(scope="session")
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


@pytest.fixture(scope="session")
def checkpoint(stage1_run) -> Path:
    return Path(stage1_run.checkpoint)
