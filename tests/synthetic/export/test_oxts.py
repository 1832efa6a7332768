import numpy as np
import pytest
import torch
from PIL import Image

from depthnormal.synthetic.export import OXTS_FIELDS


def test_kitti_oxts_and_static_frames(kitti_tree, export_sequences):
    _, drives = kitti_tree
    drive = drives[0]
    rows = [
        np.array(f.read_text().split(), dtype=float) for f in sorted((drive.path / "oxts" / "data").iterdir())
    ]
    assert all(len(r) == 30 for r in rows)
    vf = np.array([r[OXTS_FIELDS.index("vf")] for r in rows])
    assert OXTS_FIELDS.index("vf") == 8
    # Frame 2 repeats frame 1 (held): zero velocity; the others drive at about 1 m per frame at 10 Hz.
    assert vf[2] == 0.0
    assert np.all((vf[[0, 1, 3, 4]] > 5.0) & (vf[[0, 1, 3, 4]] < 15.0))
    w2c = export_sequences[0].world_to_camera.double()
    step = (torch.linalg.inv(w2c[3])[:3, 3] - torch.linalg.inv(w2c[2])[:3, 3]).norm().item()
    assert vf[4] == pytest.approx(10 * step, rel=0.01)
    images = [np.asarray(Image.open(drive.path / "image_02" / "data" / f"{k:010d}.png")) for k in (1, 2, 3)]
    assert np.array_equal(images[0], images[1])
    assert not np.array_equal(images[1], images[2])
    lat = np.array([r[0] for r in rows])
    assert np.all(np.abs(lat - 49.0112) < 0.01)
    assert lat[4] > lat[0]


def test_oxts_rows_of_a_straight_drive_north():
    from depthnormal.synthetic.export.oxts import _format_oxts, _oxts, _timestamps

    centers = np.stack([np.zeros(4), np.zeros(4), np.arange(4.0)], axis=1)  # 1 m per frame along +z
    R_wc = np.repeat(np.eye(3)[None], 4, axis=0)
    rows = _oxts(centers, R_wc, np.zeros((4, 3)))
    assert rows.shape == (4, 30)
    field = OXTS_FIELDS.index
    assert np.allclose(rows[:, field("vf")], 10.0)  # 10 Hz
    assert np.allclose(rows[:, field("vn")], 10.0)
    assert np.allclose(rows[:, [field("ve"), field("vl"), field("vu")]], 0.0)
    assert np.allclose(rows[:, field("yaw")], np.pi / 2)  # facing north, KITTI's yaw from east
    assert np.all(np.diff(rows[:, field("lat")]) > 0)
    assert np.allclose(rows[:, field("lon")], rows[0, field("lon")])
    values = _format_oxts(rows[0]).split()
    assert len(values) == 30
    assert values[-5:] == ["4", "10", "4", "4", "6"]  # navstat ... orimode as integers
    assert _timestamps(2).splitlines()[1] == "2011-09-26 13:02:26.064389000"
