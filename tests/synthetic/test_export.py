import numpy as np
import pytest
import torch
from PIL import Image

from depthnormal.formats.kitti import (
    project_velodyne,
    read_calib_file,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
)
from depthnormal.synthetic.export import OXTS_FIELDS, sfmlearner_folder, write_kitti_raw, write_sfmlearner
from depthnormal.synthetic.render import render_sequence
from depthnormal.viz import to_uint8

H, W = 32, 104


@pytest.fixture(scope="module")
def sequences():
    return [render_sequence(f, s, 4, H, W) for f, s in (("street", 0), ("room", 1), ("street", 2))]


@pytest.mark.parametrize("image_format", ["png", "jpg"])
def test_sfmlearner_tree(tmp_path, sequences, image_format):
    lists = write_sfmlearner(tmp_path, sequences, image_format=image_format, val_fraction=0.34)
    folders = [sfmlearner_folder(s) for s in sequences]
    assert folders == ["street_0000000", "room_0000001", "street_0000002"]
    expected = {f"{f} {t:06d}" for f in folders for t in (1, 2)}
    train = (tmp_path / "train.txt").read_text().splitlines()
    val = (tmp_path / "val.txt").read_text().splitlines()
    assert train == lists["train"]
    assert val == lists["val"]
    assert set(train).isdisjoint(val)
    assert set(train) | set(val) == expected
    assert {line.split()[0] for line in val} == {folders[-1]}  # whole sequences, the last ones
    for seq, folder in zip(sequences, folders, strict=True):
        for t in (1, 2):
            strip = np.asarray(Image.open(tmp_path / folder / f"{t:06d}.{image_format}"))
            assert strip.shape == (H, 3 * W, 3)
            frames = np.concatenate([to_uint8(seq.images[i]) for i in (t - 1, t, t + 1)], axis=1)
            error = np.abs(strip.astype(float) - frames).mean()
            assert error == 0 if image_format == "png" else error < 4.0
            cam = (tmp_path / folder / f"{t:06d}_cam.txt").read_text().strip().split(",")
            assert len(cam) == 9
            assert torch.equal(torch.tensor([float(v) for v in cam]).view(3, 3), seq.intrinsics.double())
    assert not list(tmp_path.glob("*/000000.*"))
    assert not list(tmp_path.glob("*/000003.*"))


def test_sfmlearner_longer_snippets_and_checks(tmp_path, sequences):
    lists = write_sfmlearner(tmp_path, sequences[:1], sequence_length=3, val_fraction=0.5, image_format="png")
    assert lists["val"] == []  # one sequence stays in training
    seq5 = render_sequence("room", 3, 5, 8, 26)
    write_sfmlearner(tmp_path / "five", [seq5], sequence_length=5, image_format="png")
    assert np.asarray(Image.open(tmp_path / "five" / "room_0000003" / "000002.png")).shape == (8, 5 * 26, 3)
    with pytest.raises(ValueError, match="sequence_length"):
        write_sfmlearner(tmp_path, sequences, sequence_length=4)
    with pytest.raises(ValueError, match="fewer than sequence_length"):
        write_sfmlearner(tmp_path, sequences, sequence_length=5)
    with pytest.raises(ValueError, match="distinct"):
        write_sfmlearner(tmp_path, [sequences[0], sequences[0]])
    with pytest.raises(ValueError, match="image_format"):
        write_sfmlearner(tmp_path, sequences, image_format="bmp")


@pytest.fixture(scope="module")
def kitti_tree(tmp_path_factory, sequences):
    root = tmp_path_factory.mktemp("kitti")
    drives = write_kitti_raw(root, sequences[:2], hold_frames=[1], first_drive=5)
    return root, drives


def test_kitti_tree_layout(kitti_tree):
    root, drives = kitti_tree
    date = root / "2011_09_26"
    assert [d.path.name for d in drives] == ["2011_09_26_drive_0005_sync", "2011_09_26_drive_0006_sync"]
    for name in ("calib_cam_to_cam.txt", "calib_velo_to_cam.txt", "calib_imu_to_velo.txt"):
        assert (date / name).is_file()
    for drive in drives:
        assert drive.frames == (0, 1, 1, 2, 3)
        for sub, ext in (("image_02", "png"), ("velodyne_points", "bin"), ("oxts", "txt")):
            files = sorted((drive.path / sub / "data").iterdir())
            assert [f.name for f in files] == [f"{k:010d}.{ext}" for k in range(5)]
            stamps = (drive.path / sub / "timestamps.txt").read_text().splitlines()
            assert len(stamps) == 5
            assert stamps[0] == "2011-09-26 13:02:25.964389000"
            assert stamps[1] == "2011-09-26 13:02:26.064389000"
        assert (drive.path / "oxts" / "dataformat.txt").read_text().split() == list(OXTS_FIELDS)
        image = np.asarray(Image.open(drive.path / "image_02" / "data" / "0000000000.png"))
        assert image.shape == (H, W, 3)
        assert image.dtype == np.uint8


def test_kitti_calibration_parses_back(kitti_tree, sequences):
    root, _ = kitti_tree
    K = sequences[0].intrinsics.double().numpy()
    cam = read_calib_file(root / "2011_09_26" / "calib_cam_to_cam.txt")
    P = cam["P_rect_02"].reshape(3, 4)
    assert np.allclose(P[:, :3], K, rtol=1e-6, atol=1e-6)
    assert P[0, 3] == pytest.approx(K[0, 0] * 0.06, rel=1e-6)
    assert P[1, 3] == 0
    assert P[2, 3] == 0
    assert cam["S_rect_02"].tolist() == [W, H]
    assert np.allclose(cam["K_02"].reshape(3, 3), K, rtol=1e-6)
    R_rect = cam["R_rect_00"].reshape(3, 3)
    assert np.allclose(R_rect @ R_rect.T, np.eye(3), atol=1e-6)
    assert not np.allclose(R_rect, np.eye(3))
    velo = read_calib_file(root / "2011_09_26" / "calib_velo_to_cam.txt")
    R = velo["R"].reshape(3, 3)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-6)
    assert np.allclose(R @ [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], atol=0.02)  # Velodyne forward = camera z
    assert np.allclose(R @ [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], atol=0.02)  # Velodyne up = camera -y
    assert velo["T"].shape == (3,)
    calib = read_kitti_calibration(root / "2011_09_26")
    assert calib.image_size == (H, W)


def test_kitti_velodyne_round_trip_reproduces_the_rendered_depth(kitti_tree, sequences):
    root, drives = kitti_tree
    calib = read_kitti_calibration(root / "2011_09_26", camera=2)
    P = velodyne_to_image(calib)
    for drive, seq in zip(drives, sequences, strict=False):
        for k, t in enumerate(drive.frames):
            scan = read_velodyne(drive.path / "velodyne_points" / "data" / f"{k:010d}.bin")
            assert scan.dtype == np.float32
            assert scan.shape[1] == 4
            sparse = project_velodyne(scan, P, H, W)
            assert np.array_equal(sparse, project_velodyne(scan, calib))  # size from S_rect_02
            hit = sparse > 0
            assert int(hit.sum()) == drive.points_in_view[k]  # every sampled point lands, nothing else
            assert 0.01 < hit.mean() < 0.1  # a few percent of the pixels, like KITTI's scans
            truth = seq.depth[t, 0].double().numpy()
            assert np.all(np.abs(sparse[hit] - truth[hit]) / truth[hit] < 1e-4)
            # The scan also has points outside the view: behind the Velodyne and beyond the image.
            assert len(scan) > drive.points_in_view[k] + 100
            assert (scan[:, 0] < 0).sum() > 50
            rows = np.nonzero(hit.any(axis=1))[0]
            assert len(rows) >= H // 5  # scan lines spread over the image
            assert np.all((scan[:, 3] >= 0) & (scan[:, 3] <= 1))


def test_kitti_oxts_and_static_frames(kitti_tree, sequences):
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
    w2c = sequences[0].world_to_camera.double()
    step = (torch.linalg.inv(w2c[3])[:3, 3] - torch.linalg.inv(w2c[2])[:3, 3]).norm().item()
    assert vf[4] == pytest.approx(10 * step, rel=0.01)
    images = [np.asarray(Image.open(drive.path / "image_02" / "data" / f"{k:010d}.png")) for k in (1, 2, 3)]
    assert np.array_equal(images[0], images[1])
    assert not np.array_equal(images[1], images[2])
    lat = np.array([r[0] for r in rows])
    assert np.all(np.abs(lat - 49.0112) < 0.01)
    assert lat[4] > lat[0]


def test_kitti_writer_checks(tmp_path, sequences):
    with pytest.raises(ValueError, match="sequences"):
        write_kitti_raw(tmp_path, [])
    K = torch.tensor([[30.0, 0.0, 51.5], [0.0, 30.0, 15.5], [0.0, 0.0, 1.0]])
    other = render_sequence("street", 0, 2, H, W, intrinsics=K)
    with pytest.raises(ValueError, match="intrinsics"):
        write_kitti_raw(tmp_path, [sequences[0], other])
    with pytest.raises(ValueError, match="beam_spacing"):
        write_kitti_raw(tmp_path, sequences[:1], beam_spacing=0)
