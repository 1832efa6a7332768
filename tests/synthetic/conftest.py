"""Rendered sequences and written KITTI trees shared by the synthetic tests, each built once."""

import pytest
import torch

from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_kitti_raw

H, W = 64, 208
FAMILIES = ("street", "room")
SEEDS = (0, 1, 2)


@pytest.fixture(scope="session")
def float64_sequences():
    """``{(family, seed): 3 frames at 64 x 208 in float64}`` for seeds 0-2 of both families."""
    return {(f, s): render_sequence(f, s, 3, H, W, dtype=torch.float64) for f in FAMILIES for s in SEEDS}


@pytest.fixture(scope="session")
def float32_sequences():
    """The same sequences in float32 (the default dtype)."""
    return {(f, s): render_sequence(f, s, 3, H, W) for f in FAMILIES for s in SEEDS}


@pytest.fixture(scope="session")
def export_sequences():
    """Three 4-frame sequences at 32 x 104: street 0, room 1, street 2."""
    return [render_sequence(f, s, 4, 32, 104) for f, s in (("street", 0), ("room", 1), ("street", 2))]


@pytest.fixture(scope="session")
def kitti_tree(tmp_path_factory, export_sequences):
    """``(root, drives)``: the first two export sequences as drives 5 and 6, frame 1 held."""
    root = tmp_path_factory.mktemp("kitti")
    drives = write_kitti_raw(root, export_sequences[:2], hold_frames=[1], first_drive=5)
    return root, drives
